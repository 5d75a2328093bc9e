#include "speed_rule.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "jointlimits/core/limit_spec.h"
#include "jointlimits/core/speed.h"
#include "kernel.h"
#include "speed_filter.h"

namespace jointlimits {

absl::Status CheckFrameTimes(const int64_t* t, size_t count, size_t frame_count,
                             const SpeedHistory* history) {
  if (count != frame_count) {
    return absl::InvalidArgumentError(absl::StrCat("frame_time_us: got ", count,
                                                   " timestamps, want one per "
                                                   "frame (frame_count ",
                                                   frame_count, ")"));
  }
  if (count == 0) return absl::OkStatus();
  if (history != nullptr && history->has_frame && t[0] <= history->time_us) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame_time_us: frame 0 (", t[0],
                     " us) is not after the subject's last frame (",
                     history->time_us, " us); timestamps must increase"));
  }
  for (size_t f = 1; f < count; ++f) {
    if (t[f] <= t[f - 1]) {
      return absl::InvalidArgumentError(absl::StrCat(
          "frame_time_us: frame ", f, " (", t[f], " us) is not after frame ",
          f - 1, " (", t[f - 1], " us); timestamps must increase"));
    }
  }
  return absl::OkStatus();
}

namespace internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
/// A threshold no turn reaches: sin^2 of a half angle is at most 1.
constexpr double kNever = 4.0;

/// Per joint, for one frame gap: the float32 filter's threshold `lo` (a
/// little below s2, by more than the filter's rounding) and
/// s2 = sin^2(theta_max / 2), theta_max = max_speed_deg_s x dt.
struct Thresholds {
  uint64_t dt_us = 0;  ///< 0: not computed yet
  float lo[kMaxJointsPerSet];
  double s2[kMaxJointsPerSet];
};

void ComputeThresholds(const CompiledData& cd, uint64_t dt_us, Thresholds* th) {
  th->dt_us = dt_us;
  const double seconds = static_cast<double>(dt_us) * 1e-6;
  for (size_t j = 0; j < cd.joint_count; ++j) {
    const double max_deg = cd.max_speed_deg_s[j] * seconds;
    if (!(max_deg > 0.0) || max_deg >= 180.0) {
      th->lo[j] = static_cast<float>(kNever);
      th->s2[j] = kNever;
      continue;
    }
    const double s = std::sin(0.5 * max_deg * kDegToRad);
    const double s2 = s * s;
    // The filter's w carries an absolute error of about 1.5e-7 sqrt(w) +
    // 4e-7 w (relative to |p|^2 |f|^2), its threshold product 4e-7 s2:
    // the margin is several times both, so no turn above theta_max is missed.
    th->lo[j] =
        static_cast<float>(std::max(0.0, s2 * (1.0 - 4e-6) - 1e-6 * s - 1e-13));
    th->s2[j] = s2;
  }
}

/// The turn from p to f in double precision (products of float32 values
/// are exact in double): <p, f>, the Lagrange sum w, and both squared norms.
struct Turn {
  double dot, w, np, nf;
};

Turn Measure(const float* p32, const float* f32) {
  const double p[4] = {p32[0], p32[1], p32[2], p32[3]};
  const double f[4] = {f32[0], f32[1], f32[2], f32[3]};
  Turn t{0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < 4; ++i) {
    t.dot += p[i] * f[i];
    t.np += p[i] * p[i];
    t.nf += f[i] * f[i];
    for (int k = i + 1; k < 4; ++k) {
      const double det = p[i] * f[k] - p[k] * f[i];
      t.w += det * det;
    }
  }
  return t;
}

/// The rotation `allowed` radians from unit-izable p toward f along the
/// shortest arc: (sin(a/2) n, cos(a/2)) p^, n the axis of f^ p^-1 (f^ on
/// p's side), in f's hemisphere. Needs a turn larger than `allowed` (so n is
/// defined) and allowed < pi.
void TurnToward(const float* p32, const float* f32, const Turn& t, double s2,
                float* out) {
  const double ip = 1.0 / std::sqrt(t.np);
  const double sign = t.dot < 0.0 ? -1.0 : 1.0;
  const double jf = sign / std::sqrt(t.nf);
  const double a[4] = {p32[0] * ip, p32[1] * ip, p32[2] * ip, p32[3] * ip};
  const double b[4] = {f32[0] * jf, f32[1] * jf, f32[2] * jf, f32[3] * jf};
  // delta = b conj(a): its vector part is the axis times sin(theta / 2).
  const double dx = a[3] * b[0] - b[3] * a[0] - (b[1] * a[2] - b[2] * a[1]);
  const double dy = a[3] * b[1] - b[3] * a[1] - (b[2] * a[0] - b[0] * a[2]);
  const double dz = a[3] * b[2] - b[3] * a[2] - (b[0] * a[1] - b[1] * a[0]);
  const double dn = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double s = std::sqrt(s2), c = std::sqrt(std::max(0.0, 1.0 - s2));
  const double k = dn > 0.0 ? s / dn : 0.0;
  const double ux = k * dx, uy = k * dy, uz = k * dz;
  // r = (u, c) a, the Hamilton product.
  double r[4] = {c * a[0] + a[3] * ux + (uy * a[2] - uz * a[1]),
                 c * a[1] + a[3] * uy + (uz * a[0] - ux * a[2]),
                 c * a[2] + a[3] * uz + (ux * a[1] - uy * a[0]),
                 c * a[3] - (ux * a[0] + uy * a[1] + uz * a[2])};
  const double side =
      r[0] * f32[0] + r[1] * f32[1] + r[2] * f32[2] + r[3] * f32[3];
  const double flip = side < 0.0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) out[i] = static_cast<float>(flip * r[i]);
}

}  // namespace

void ApplySpeedRule(const CompiledData& cd, const EvalInput& in,
                    const EvalOutput& out, bool clamp_each_frame) {
  const SpeedInput& sp = *in.speed;
  SpeedHistory& h = *sp.history;
  const size_t J = cd.joint_count;
  const size_t F = in.frame_count;
  if (F == 0 || J == 0) return;
  const bool clamp = out.clamped != nullptr;
  const uint64_t max_gap =
      sp.max_gap_us > 0 ? static_cast<uint64_t>(sp.max_gap_us) : 0;
  const bool rule = cd.any_speed_limit;

  // Two gaps' thresholds: frames of a stream at a fixed rate whose
  // timestamps are rounded to microseconds alternate between two gaps.
  Thresholds cache[2];
  size_t next_slot = 0;
  uint16_t cand[kMaxJointsPerSet];
  float scratch_in[4 * kMaxJointsPerSet];
  float scratch_out[4 * kMaxJointsPerSet];
  float frame_copy[4 * kMaxJointsPerSet];
  uint8_t scratch_status[kMaxJointsPerSet];

  bool has_prev = h.has_frame;
  int64_t prev_time = h.time_us;
  for (size_t f = 0; f < F; ++f) {
    const float* cur = in.rotations + 4 * J * f;
    if (clamp_each_frame) {
      // The output overwrites this frame's input: check a copy.
      std::memcpy(frame_copy, cur, 4 * J * sizeof(float));
      std::memcpy(scratch_in, cur, 4 * J * sizeof(float));
      cur = frame_copy;
    }
    uint8_t* status = out.status + J * f;
    float* excess =
        out.speed_excess_deg_s ? out.speed_excess_deg_s + J * f : nullptr;
    if (excess != nullptr) std::memset(excess, 0, J * sizeof(float));
    const int64_t now = sp.frame_time_us[f];
    const uint64_t dt =
        static_cast<uint64_t>(now) - static_cast<uint64_t>(prev_time);
    const bool verdict = rule && has_prev && now > prev_time && dt <= max_gap;
    size_t turned = 0;  // too-fast joints turned back, listed in cand
    if (verdict) {
      const float* prev =
          f == 0 ? h.rotations
                 : (clamp ? out.clamped : in.rotations) + 4 * J * (f - 1);
      Thresholds* th = nullptr;
      for (Thresholds& c : cache) {
        if (c.dt_us == dt) th = &c;
      }
      if (th == nullptr) {
        th = &cache[next_slot];
        next_slot ^= 1;
        ComputeThresholds(cd, dt, th);
      }
      const size_t n = SpeedCandidates(prev, cur, th->lo, J, cand);
      for (size_t i = 0; i < n; ++i) {
        const size_t j = cand[i];
        const bool prev_invalid =
            f == 0 ? h.invalid[j] != 0
                   : (out.status[J * (f - 1) + j] & kStatusInvalidInput) != 0;
        if (prev_invalid || (status[j] & kStatusInvalidInput) != 0) continue;
        const Turn t = Measure(prev + 4 * j, cur + 4 * j);
        if (!(t.w > th->s2[j] * t.np * t.nf)) continue;
        status[j] |= kStatusTooFast;
        if (excess != nullptr) {
          const double theta_deg =
              2.0 * std::atan2(std::sqrt(t.w), std::abs(t.dot)) / kDegToRad;
          const double speed = theta_deg / (static_cast<double>(dt) * 1e-6);
          excess[j] =
              static_cast<float>(std::max(0.0, speed - cd.max_speed_deg_s[j]));
        }
        if (clamp) {
          if (!clamp_each_frame && turned == 0) {
            std::memcpy(scratch_in, cur, 4 * J * sizeof(float));
          }
          TurnToward(prev + 4 * j, cur + 4 * j, t, th->s2[j],
                     scratch_in + 4 * j);
          cand[turned++] = static_cast<uint16_t>(j);  // i >= turned: no clash
        }
      }
    }
    if (clamp_each_frame) {
      EvaluateDispatch(cd, scratch_in, J, in.projection, scratch_status,
                       nullptr, nullptr, out.clamped + 4 * J * f);
    } else if (turned > 0) {
      // Clamp the frame again into the limits, keep the turned joints'.
      EvaluateDispatch(cd, scratch_in, J, in.projection, scratch_status,
                       nullptr, nullptr, scratch_out);
      for (size_t i = 0; i < turned; ++i) {
        const size_t j = cand[i];
        std::memcpy(out.clamped + 4 * (J * f + j), scratch_out + 4 * j,
                    4 * sizeof(float));
      }
    }
    for (size_t i = 0; i < turned; ++i) {
      // In the input's hemisphere, as every clamped rotation.
      float* q = out.clamped + 4 * (J * f + cand[i]);
      const float* c = cur + 4 * cand[i];
      if (q[0] * c[0] + q[1] * c[1] + q[2] * c[2] + q[3] * c[3] < 0.0f) {
        for (int k = 0; k < 4; ++k) q[k] = -q[k];
      }
    }
    has_prev = true;
    prev_time = now;
  }

  const size_t last = F - 1;
  const float* src = (clamp ? out.clamped : in.rotations) + 4 * J * last;
  std::memcpy(h.rotations, src, 4 * J * sizeof(float));
  for (size_t j = 0; j < J; ++j) {
    h.invalid[j] = (out.status[J * last + j] & kStatusInvalidInput) ? 1 : 0;
  }
  h.time_us = sp.frame_time_us[last];
  h.has_frame = true;
}

}  // namespace internal
}  // namespace jointlimits
