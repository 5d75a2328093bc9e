#include "speed_rule.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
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
/// The filter's allowance for norms (1e-3 from unit, and their rounding):
/// below (1 - 1.01e-3)^2 = 0.99798.
constexpr double kNormLeeway = 0.997;
/// A threshold no turn reaches: sin^2 of a half angle is at most 1, and the
/// filter's measure at most about 2.
constexpr double kNever = 4.0;

/// Per joint, for one frame gap: s2 = sin^2(theta_max / 2), theta_max =
/// max_speed_deg_s x dt (kNever: no limit, or a limit no turn reaches), and
/// the float32 filter's threshold lo, a little below s2.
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
    // The filter tests min(a, 4.009 - a) > lo, a = |f - p|^2 in float32,
    // for quaternions within 1e-3 of unit length (the others are decided
    // exactly): a turn above theta_max has |f -+ p|^2 > s2 |p| |f| >=
    // s2 (1 - 1.01e-3)^2 on both sides, and the float32 a is within 6u of a
    // (u = 2^-24: four exact or once-rounded differences, their squares
    // summed by fused multiply-adds), so lo = 0.997 s2, rounded down, misses
    // no turn above theta_max. Below 1e-30 (a limit of about 1e-13 degrees
    // per frame), a's underflow would matter: every turn is a candidate.
    float lo = static_cast<float>(kNormLeeway * s2);
    if (static_cast<double>(lo) > kNormLeeway * s2) {
      lo = std::nextafter(lo, 0.0f);
    }
    th->lo[j] = s2 < 1e-30 ? -1.0f : lo;
    th->s2[j] = s2;
  }
}

/// The thresholds of one limit set for one frame gap, remembered per thread
/// across calls: computing them takes a sine per joint, which would cost
/// more than the rule itself for the small batches of a stream; a stream at
/// a fixed rate needs two gaps per set (timestamps rounded to microseconds
/// alternate between them). Four sets or gaps at a time, the oldest
/// replaced.
class ThresholdCache {
 public:
  /// `keep`: thresholds still in use, not to be replaced.
  const Thresholds& For(const CompiledData& cd, uint64_t dt_us,
                        const Thresholds* keep = nullptr) {
    for (Slot& s : slots_) {
      if (s.serial == cd.serial && s.t.dt_us == dt_us) return s.t;
    }
    if (&slots_[next_].t == keep) next_ = (next_ + 1) % kSlots;
    Slot& s = slots_[next_];
    next_ = (next_ + 1) % kSlots;
    s.serial = cd.serial;
    ComputeThresholds(cd, dt_us, &s.t);
    return s.t;
  }

 private:
  static constexpr size_t kSlots = 4;
  struct Slot {
    uint64_t serial = 0;
    Thresholds t;
  };
  Slot slots_[kSlots];
  size_t next_ = 0;
};

ThresholdCache& ThreadThresholds() {
  thread_local ThresholdCache cache;
  return cache;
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

namespace {

/// The OR of n bytes: 32 at a time in a vector (GCC's vector extension,
/// two SSE2 registers at least), then 8, then 1.
uint8_t OrBytes(const uint8_t* p, size_t n) {
  using U64x4 = uint64_t __attribute__((vector_size(32)));
  U64x4 acc = {0, 0, 0, 0};
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    U64x4 w;
    std::memcpy(&w, p + i, 32);
    acc |= w;
  }
  uint64_t any = (acc[0] | acc[1]) | (acc[2] | acc[3]);
  for (; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    any |= w;
  }
  for (; i < n; ++i) any |= p[i];
  any |= any >> 32;
  any |= any >> 16;
  any |= any >> 8;
  return static_cast<uint8_t>(any);
}

/// One batch of the rule (ApplySpeedRule's state).
class SpeedPass {
 public:
  SpeedPass(const CompiledData& cd, const EvalInput& in, const EvalOutput& out)
      : cd_(cd),
        in_(in),
        out_(out),
        sp_(*in.speed),
        h_(*in.speed->history),
        J_(cd.joint_count),
        clamp_(out.clamped != nullptr),
        max_gap_(sp_.max_gap_us > 0 ? static_cast<uint64_t>(sp_.max_gap_us)
                                    : 0),
        cache_(ThreadThresholds()) {}

  /// The gap before frame f when it gets a verdict; 0 when it does not.
  uint64_t VerdictGap(size_t f) const {
    const bool has_prev = f > 0 || h_.has_frame;
    if (!has_prev) return 0;
    const int64_t before = f > 0 ? sp_.frame_time_us[f - 1] : h_.time_us;
    const int64_t now = sp_.frame_time_us[f];
    if (now <= before) return 0;
    const uint64_t dt =
        static_cast<uint64_t>(now) - static_cast<uint64_t>(before);
    return dt <= max_gap_ ? dt : 0;
  }

  /// Frame f's previous result rotations and whether joint j's was invalid.
  const float* Prev(size_t f) const {
    return f == 0 ? h_.rotations
                  : (clamp_ ? out_.clamped : in_.rotations) + 4 * J_ * (f - 1);
  }
  bool PrevInvalid(size_t f, size_t j) const {
    return f == 0 ? (h_.status[j] & kStatusInvalidInput) != 0
                  : (out_.status[J_ * (f - 1) + j] & kStatusInvalidInput) != 0;
  }

  /// The status bits of joint j's previous rotation at frame f that the
  /// rule reads (a clamped rotation is unit and valid unless its input was
  /// invalid: that bit is read from its own frame's status).
  uint8_t PrevStatus(size_t f, size_t j) const {
    if (f == 0) return h_.status[j];
    const uint8_t s = out_.status[J_ * (f - 1) + j];
    return clamp_ ? (s & kStatusInvalidInput) : s;
  }
  /// Whether frame f has a joint whose input or previous rotation is not
  /// unit (kStatusRenormalized): the float32 filter's bound does not hold
  /// for it.
  bool HasNonUnit(size_t f) const {
    uint8_t any = OrBytes(out_.status + J_ * f, J_);
    if (f == 0) {
      any |= OrBytes(h_.status, J_);
    } else if (!clamp_) {
      any |= OrBytes(out_.status + J_ * (f - 1), J_);
    }
    return (any & kStatusRenormalized) != 0;
  }
  /// Decides the joints of frame f whose input or previous rotation is not
  /// unit.
  void DecideNonUnit(size_t f, uint64_t dt, const Thresholds& th,
                     const float* cur, float* turned_in) {
    const uint8_t* st = out_.status + J_ * f;
    for (size_t j = 0; j < J_; ++j) {
      if ((st[j] | PrevStatus(f, j)) & kStatusRenormalized) {
        Decide(f, j, dt, th, cur, turned_in);
      }
    }
  }

  /// Decides joint j of frame f (a filter candidate, or turned back at the
  /// frame before) exactly; when too fast, marks it and, with a clamp, puts
  /// its turned rotation into `turned_in` (a copy of the frame's inputs made
  /// on the first) and lists it in turned_. `cur` is the frame's inputs.
  void Decide(size_t f, size_t j, uint64_t dt, const Thresholds& th,
              const float* cur, float* turned_in) {
    uint8_t* status = out_.status + J_ * f;
    if (PrevInvalid(f, j) || (status[j] & kStatusInvalidInput) != 0) return;
    if (status[j] & kStatusTooFast) return;  // listed twice
    const float* prev = Prev(f);
    const Turn t = Measure(prev + 4 * j, cur + 4 * j);
    if (!(t.w > th.s2[j] * t.np * t.nf)) return;
    status[j] |= kStatusTooFast;
    if (out_.speed_excess_deg_s != nullptr) {
      const double theta_deg =
          2.0 * std::atan2(std::sqrt(t.w), std::abs(t.dot)) / kDegToRad;
      const double speed = theta_deg / (static_cast<double>(dt) * 1e-6);
      out_.speed_excess_deg_s[J_ * f + j] =
          static_cast<float>(std::max(0.0, speed - cd_.max_speed_deg_s[j]));
    }
    if (clamp_) {
      if (turned_count_ == 0) {
        std::memcpy(turned_in, cur, 4 * J_ * sizeof(float));
      }
      TurnToward(prev + 4 * j, cur + 4 * j, t, th.s2[j], turned_in + 4 * j);
      turned_[turned_count_++] = static_cast<uint16_t>(j);
    }
  }

  /// With a clamp: clamps the frame's turned rotations into the limits and
  /// puts them (in the input's hemisphere) where the kernel's clamp of the
  /// input was, or, `each_frame`, writes the whole frame's clamp.
  void ClampFrame(size_t f, const float* cur, const float* turned_in,
                  bool each_frame) {
    float* dst = out_.clamped + 4 * J_ * f;
    if (each_frame) {
      EvaluateDispatch(cd_, turned_count_ > 0 ? turned_in : cur, J_,
                       in_.projection, scratch_status_, nullptr, nullptr, dst);
    } else if (turned_count_ > 0) {
      EvaluateDispatch(cd_, turned_in, J_, in_.projection, scratch_status_,
                       nullptr, nullptr, scratch_out_);
      for (size_t i = 0; i < turned_count_; ++i) {
        const size_t j = turned_[i];
        std::memcpy(dst + 4 * j, scratch_out_ + 4 * j, 4 * sizeof(float));
      }
    }
    for (size_t i = 0; i < turned_count_; ++i) {
      float* q = dst + 4 * turned_[i];
      const float* c = cur + 4 * turned_[i];
      if (q[0] * c[0] + q[1] * c[1] + q[2] * c[2] + q[3] * c[3] < 0.0f) {
        for (int k = 0; k < 4; ++k) q[k] = -q[k];
      }
    }
  }

  /// The general order: frame after frame, the filter over each frame
  /// against the final result of the one before. For the in-place clamp,
  /// whose output overwrites inputs still to be checked: each frame is copied
  /// before its clamp is written.
  void RunFrameByFrame(bool each_frame) {
    for (size_t f = 0; f < in_.frame_count; ++f) {
      const float* cur = in_.rotations + 4 * J_ * f;
      if (each_frame) {
        std::memcpy(frame_copy_, cur, 4 * J_ * sizeof(float));
        cur = frame_copy_;
      }
      turned_count_ = 0;
      const uint64_t dt = VerdictGap(f);
      if (dt != 0) {
        const Thresholds& th = cache_.For(cd_, dt);
        const size_t n =
            SpeedCandidates(Prev(f), nullptr, cur, 1, J_, th.lo, cand_);
        for (size_t i = 0; i < n; ++i) {
          Decide(f, cand_[i], dt, th, cur, turned_in_);
        }
        if (HasNonUnit(f)) DecideNonUnit(f, dt, th, cur, turned_in_);
      }
      if (clamp_) ClampFrame(f, cur, turned_in_, each_frame);
    }
  }

  /// The fast order (the kernel has clamped every frame into out.clamped, or
  /// there is no clamp): the filter over the whole batch in chunks of
  /// frames, each frame against the history or the frame before (without a
  /// clamp, the inputs; with one, the kernel's clamped rotations); only
  /// frames with a candidate are visited, and a joint turned back at frame f
  /// is decided again at frame f + 1, whose previous result it changed.
  void RunBatch() {
    const size_t F = in_.frame_count;
    // The filter's thresholds for the shortest gap in the batch: a longer
    // gap allows more, so nothing too fast is missed.
    // (Timestamps increase; a gap that does not wraps around as unsigned
    // and so exceeds max_gap_, like a gap that is too long.)
    const int64_t* t = sp_.frame_time_us;
    uint64_t shortest = VerdictGap(0);
    if (shortest == 0) shortest = UINT64_MAX;
    for (size_t f = 1; f < F; ++f) {
      const uint64_t dt =
          static_cast<uint64_t>(t[f]) - static_cast<uint64_t>(t[f - 1]);
      if (dt - 1 < max_gap_) shortest = std::min(shortest, dt);
    }
    if (shortest == UINT64_MAX) return;  // no frame gets a verdict
    const Thresholds& filter = cache_.For(cd_, shortest);
    size_t carry_count = 0;  // joints turned at the frame before
    auto visit = [&](size_t f, const uint32_t* cand, size_t n, size_t base) {
      const uint64_t dt = VerdictGap(f);
      const float* cur = in_.rotations + 4 * J_ * f;
      turned_count_ = 0;
      if (dt != 0) {
        const Thresholds& th = cache_.For(cd_, dt, &filter);
        for (size_t i = 0; i < carry_count; ++i) {
          Decide(f, carry_[i], dt, th, cur, turned_in_);
        }
        for (size_t i = 0; i < n; ++i) {
          Decide(f, cand[i] - base, dt, th, cur, turned_in_);
        }
        if (HasNonUnit(f)) DecideNonUnit(f, dt, th, cur, turned_in_);
      }
      if (clamp_) ClampFrame(f, cur, turned_in_, false);
      carry_count = turned_count_;
      std::memcpy(carry_, turned_, turned_count_ * sizeof(uint16_t));
    };
    // With a clamp, frame 0's previous rotations (the history) are not
    // where the others' are (the clamped frames): on its own.
    size_t f0 = 0;
    if (clamp_) {
      const size_t n = SpeedCandidates(h_.rotations, nullptr, in_.rotations, 1,
                                       J_, filter.lo, cand_);
      if (n > 0 || HasNonUnit(0)) visit(0, cand_, n, 0);
      f0 = 1;
    }
    const size_t chunk = std::max<size_t>(1, kChunkQuats / J_);
    for (; f0 < F; f0 += chunk) {
      const size_t frames = std::min(chunk, F - f0);
      const float* cur = in_.rotations + 4 * J_ * f0;
      const size_t n =
          clamp_ ? SpeedCandidates(nullptr, out_.clamped + 4 * J_ * (f0 - 1),
                                   cur, frames, J_, filter.lo, cand_)
                 : SpeedCandidates(Prev(f0), nullptr, cur, frames, J_,
                                   filter.lo, cand_);
      // Non-unit inputs (rare) make their frames visited.
      uint8_t chunk_bits = OrBytes(out_.status + J_ * f0, frames * J_);
      if (f0 == 0) {
        chunk_bits |= OrBytes(h_.status, J_);
      } else if (!clamp_) {
        chunk_bits |= OrBytes(out_.status + J_ * (f0 - 1), J_);
      }
      const bool non_unit = (chunk_bits & kStatusRenormalized) != 0;
      if (n == 0 && carry_count == 0 && !non_unit) continue;
      size_t ci = 0;
      for (size_t f = f0; f < f0 + frames; ++f) {
        const size_t end_index = (f - f0 + 1) * J_;
        size_t cj = ci;
        while (cj < n && cand_[cj] < end_index) ++cj;
        if (cj > ci || carry_count > 0 || (non_unit && HasNonUnit(f))) {
          visit(f, cand_ + ci, cj - ci, (f - f0) * J_);
        }
        ci = cj;
        if (ci == n && carry_count == 0 && !non_unit) break;
      }
    }
  }

  void UpdateHistory() {
    const size_t last = in_.frame_count - 1;
    const float* src = (clamp_ ? out_.clamped : in_.rotations) + 4 * J_ * last;
    std::memcpy(h_.rotations, src, 4 * J_ * sizeof(float));
    std::memcpy(h_.status, out_.status + J_ * last, J_);
    h_.time_us = sp_.frame_time_us[last];
    h_.has_frame = true;
  }

 private:
  /// Quaternions per filter call in RunBatch (its candidate buffer's size).
  static constexpr size_t kChunkQuats = 1024;

  const CompiledData& cd_;
  const EvalInput& in_;
  const EvalOutput& out_;
  const SpeedInput& sp_;
  SpeedHistory& h_;
  const size_t J_;
  const bool clamp_;
  const uint64_t max_gap_;
  ThresholdCache& cache_;
  uint32_t cand_[std::max(kChunkQuats, kMaxJointsPerSet)];
  uint16_t turned_[kMaxJointsPerSet];
  size_t turned_count_ = 0;
  uint16_t carry_[kMaxJointsPerSet];
  float turned_in_[4 * kMaxJointsPerSet];
  float frame_copy_[4 * kMaxJointsPerSet];
  float scratch_out_[4 * kMaxJointsPerSet];
  uint8_t scratch_status_[kMaxJointsPerSet];
};

}  // namespace

void ApplySpeedRule(const CompiledData& cd, const EvalInput& in,
                    const EvalOutput& out, bool clamp_each_frame) {
  const size_t J = cd.joint_count;
  const size_t F = in.frame_count;
  if (F == 0 || J == 0) return;
  if (out.speed_excess_deg_s != nullptr) {
    std::memset(out.speed_excess_deg_s, 0, F * J * sizeof(float));
  }
  SpeedPass pass(cd, in, out);
  if (clamp_each_frame) {
    pass.RunFrameByFrame(/*each_frame=*/true);
  } else if (cd.any_speed_limit) {
    pass.RunBatch();
  }
  pass.UpdateHistory();
}

}  // namespace internal
}  // namespace jointlimits
