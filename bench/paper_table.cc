#include "paper_table.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "jointlimits/core/compiled_limit_set.h"

namespace jointlimits::bench {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

}  // namespace

double ExactBoundaryPolarDeg(const SwingLimit& swing, double alpha_deg) {
  if (const auto* e = std::get_if<SwingEllipse>(&swing)) {
    const double a = e->half_angle_x_deg, b = e->half_angle_y_deg;
    const double c = std::cos(alpha_deg * kDeg), s = std::sin(alpha_deg * kDeg);
    return a * b / std::sqrt((b * c) * (b * c) + (a * s) * (a * s));
  }
  const auto* p = std::get_if<SwingPolygon>(&swing);
  if (p == nullptr) return 180.0;
  const size_t n = p->vertices.size();
  auto wrap = [](double a) {
    a = std::fmod(a, 360.0);
    return a < 0 ? a + 360.0 : a;
  };
  const double al = wrap(alpha_deg);
  for (size_t i = 0; i < n; ++i) {
    const KeyOrientation& v0 = p->vertices[i];
    const KeyOrientation& v1 = p->vertices[(i + 1) % n];
    const double a0 = wrap(v0.azimuth_deg);
    const double gap = wrap(v1.azimuth_deg - v0.azimuth_deg);
    const double off = wrap(al - a0);
    if (off > gap) continue;
    // Edge plane normal n = v0 x v1; meridian direction h = (cos al, sin al).
    auto dir = [](const KeyOrientation& k) {
      const double t = k.polar_deg * kDeg, a = k.azimuth_deg * kDeg;
      return std::array<double, 3>{std::sin(t) * std::cos(a),
                                   std::sin(t) * std::sin(a), std::cos(t)};
    };
    const auto u = dir(v0), w = dir(v1);
    const double nx = u[1] * w[2] - u[2] * w[1], ny = u[2] * w[0] - u[0] * w[2],
                 nz = u[0] * w[1] - u[1] * w[0];
    const double hx = std::cos(al * kDeg), hy = std::sin(al * kDeg);
    // Point (sin f h, cos f) with n . point = 0: tan f = -nz / (n_xy . h).
    return std::atan2(nz, -(nx * hx + ny * hy)) / kDeg;
  }
  return 180.0;
}

absl::StatusOr<PaperTable> PaperTable::Build(const JointLimitSpec& joint,
                                             int bins) {
  // The product's validation: the same limits as the exact path accepts.
  LimitSetSpec one;
  one.name = "paper_table";
  one.joints.push_back(joint);
  if (auto set = CompiledLimitSet::Compile(one); !set.ok()) return set.status();
  if (bins < 4) return absl::InvalidArgumentError("bins: must be >= 4");
  PaperTable t;
  t.swing_ = joint.swing;
  t.g_.resize(bins + 1);
  for (int i = 0; i <= bins; ++i) {
    const double phi = 360.0 * i / bins;
    t.g_[i] = static_cast<float>(
        std::cos(ExactBoundaryPolarDeg(joint.swing, phi - 90.0) * kDeg));
  }
  t.g_[bins] = t.g_[0];
  if (joint.twist.has_value()) {
    t.has_twist_ = true;
    t.twist_min_rad_ = static_cast<float>(joint.twist->min_deg * kDeg);
    t.twist_max_rad_ = static_cast<float>(joint.twist->max_deg * kDeg);
  }
  return t;
}

double PaperTable::BoundaryPolarDeg(double alpha_deg) const {
  const int n = bins();
  double phi = std::fmod(alpha_deg + 90.0, 360.0);
  if (phi < 0) phi += 360.0;
  const double x = phi / 360.0 * n;
  const int i = std::min(static_cast<int>(x), n - 1);
  const double fr = x - i;
  const double g = g_[i] + (g_[i + 1] - g_[i]) * fr;
  return std::acos(std::clamp(g, -1.0, 1.0)) / kDeg;
}

double PaperTable::MaxBoundaryErrorDeg(int samples) const {
  double worst = 0.0;
  for (int k = 0; k < samples; ++k) {
    const double al = 360.0 * (k + 0.5) / samples;
    worst = std::max(worst, std::abs(BoundaryPolarDeg(al) -
                                     ExactBoundaryPolarDeg(swing_, al)));
  }
  return worst;
}

void PaperTable::Evaluate(const float* in, size_t count, uint8_t* status,
                          float* clamped) const {
  const int n = bins();
  const float to_bin = static_cast<float>(n / (2.0 * kPi));
  for (size_t i = 0; i < count; ++i) {
    float x = in[4 * i], y = in[4 * i + 1], z = in[4 * i + 2],
          w = in[4 * i + 3];
    const float inv = 1.0f / std::sqrt(x * x + y * y + z * z + w * w);
    x *= inv, y *= inv, z *= inv, w *= inv;
    if (w < 0) x = -x, y = -y, z = -z, w = -w;
    // Step 1: standardize. Twist (0, 0, z, w)/s, swing = q twist^-1.
    const float s = std::sqrt(z * z + w * w);
    const float tz = s > 0 ? z / s : 0.0f, tw = s > 0 ? w / s : 1.0f;
    const float sx = tw * x - tz * y, sy = tw * y + tz * x;
    const float k = 1.0f - 2.0f * (x * x + y * y);
    // Step 2: phi, the angle of the swing axis u, and g(phi).
    float phi = std::atan2(sy, sx);
    if (phi < 0) phi += static_cast<float>(2.0 * kPi);
    const float xb = phi * to_bin;
    const int b = std::min(static_cast<int>(xb), n - 1);
    const float g = g_[b] + (g_[b + 1] - g_[b]) * (xb - b);
    // Step 3: k >= g(phi).
    const bool swing_out = k < g;
    float t = 2.0f * std::atan2(tz, tw);
    bool twist_out = false;
    float t2 = t;
    if (has_twist_ && (t < twist_min_rad_ || t > twist_max_rad_)) {
      twist_out = true;
      auto circ = [](float a, float b) {
        float d = std::fmod(std::abs(a - b), static_cast<float>(2.0 * kPi));
        return std::min(d, static_cast<float>(2.0 * kPi) - d);
      };
      t2 = circ(t, twist_min_rad_) < circ(t, twist_max_rad_) ? twist_min_rad_
                                                             : twist_max_rad_;
    }
    status[i] = (swing_out ? 1 : 0) | (twist_out ? 2 : 0);
    if (clamped == nullptr) continue;
    // Step 4: k = g(phi), q_s = (sqrt((1+g)/2), u sqrt((1-g)/2)).
    float qsx = sx, qsy = sy, qsw = s;
    if (swing_out) {
      const float ul = std::sqrt(sx * sx + sy * sy);
      const float sh = std::sqrt((1.0f - g) / 2.0f) / (ul > 0 ? ul : 1.0f);
      qsx = sx * sh, qsy = sy * sh, qsw = std::sqrt((1.0f + g) / 2.0f);
    }
    const float tz2 = twist_out ? std::sin(t2 / 2) : tz;
    const float tw2 = twist_out ? std::cos(t2 / 2) : tw;
    float* o = clamped + 4 * i;
    o[0] = qsx * tw2 + qsy * tz2;
    o[1] = qsy * tw2 - qsx * tz2;
    o[2] = qsw * tz2;
    o[3] = qsw * tw2;
  }
}

}  // namespace jointlimits::bench
