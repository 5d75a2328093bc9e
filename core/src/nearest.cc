#include "nearest.h"

#include <cmath>
#include <numbers>

namespace jointlimits::internal {
namespace {

struct V3 {
  double x, y, z;
};
double Dot(const V3& a, const V3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
V3 Cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
V3 Unit(const V3& v) {
  const double n = std::sqrt(Dot(v, v));
  return {v.x / n, v.y / n, v.z / n};
}

V3 NearestOnPolygon(const PolygonGeometry& g, const V3& a) {
  const size_t n = g.vx.size();
  double best_dot = -2.0;
  V3 best{0, 0, 1};
  for (size_t i = 0; i < n; ++i) {
    const V3 v{g.vx[i], g.vy[i], g.vz[i]};
    const double dv = Dot(a, v);
    if (dv > best_dot) best_dot = dv, best = v;
    const size_t k = (i + 1) % n;
    const V3 w{g.vx[k], g.vy[k], g.vz[k]};
    const V3 nr{g.nx[i], g.ny[i], g.nz[i]};
    const double an = Dot(a, nr);
    const V3 pr{a.x - an * nr.x, a.y - an * nr.y, a.z - an * nr.z};
    if (Dot(pr, pr) < 1e-24) continue;
    const V3 pu = Unit(pr);
    // Inside the minor arc v -> w: on the positive side of both end planes.
    if (Dot(Cross(v, pu), nr) >= 0.0 && Dot(Cross(pu, w), nr) >= 0.0) {
      const double dp = Dot(a, pu);
      if (dp > best_dot) best_dot = dp, best = pu;
    }
  }
  return best;
}

V3 EllipsePoint(double a, double b, double beta) {
  const double u = a * std::cos(beta), v = b * std::sin(beta);
  const double r = std::sqrt(u * u + v * v);
  const double sr = std::sin(r) / r;
  return {sr * u, sr * v, std::cos(r)};
}

V3 NearestOnEllipse(double a, double b, const V3& p) {
  constexpr int kSamples = 256;
  constexpr double kTau = 2.0 * std::numbers::pi;
  double best_beta = 0.0, best_dot = -2.0;
  for (int k = 0; k < kSamples; ++k) {
    const double beta = kTau * k / kSamples;
    const double dp = Dot(p, EllipsePoint(a, b, beta));
    if (dp > best_dot) best_dot = dp, best_beta = beta;
  }
  // Golden-section search for the maximum of a . B(beta) around the sample.
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double lo = best_beta - kTau / kSamples, hi = best_beta + kTau / kSamples;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = Dot(p, EllipsePoint(a, b, x1)),
         f2 = Dot(p, EllipsePoint(a, b, x2));
  for (int it = 0; it < 60; ++it) {
    if (f1 < f2) {
      lo = x1, x1 = x2, f1 = f2, x2 = lo + g * (hi - lo);
      f2 = Dot(p, EllipsePoint(a, b, x2));
    } else {
      hi = x2, x2 = x1, f2 = f1, x1 = hi - g * (hi - lo);
      f1 = Dot(p, EllipsePoint(a, b, x1));
    }
  }
  return EllipsePoint(a, b, 0.5 * (lo + hi));
}

}  // namespace

void NearestAllowedDirection(const CompiledData& cd, int32_t j,
                             const float a[3], float c[3]) {
  const V3 av{a[0], a[1], a[2]};
  if (Dot(av, av) < 1e-30) return;
  const V3 au = Unit(av);
  V3 best;
  switch (cd.joints.swing_kind[j]) {
    case kSwingPolygon:
      best = NearestOnPolygon(cd.polygons[j], au);
      break;
    case kSwingEllipse:
      best = NearestOnEllipse(cd.ellipse_a[j], cd.ellipse_b[j], au);
      break;
    default:
      return;
  }
  c[0] = static_cast<float>(best.x), c[1] = static_cast<float>(best.y),
  c[2] = static_cast<float>(best.z);
}

}  // namespace jointlimits::internal
