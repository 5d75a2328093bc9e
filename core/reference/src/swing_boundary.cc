// Swing boundary geometry of the reference: f(alpha), inside tests,
// distances and nearest points, for polygons, ellipses and no limit.
#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <variant>
#include <vector>

#include "jointlimits/reference/reference.h"

namespace jointlimits::reference {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// a mod 360, in [0, 360).
double Wrap360(double a) {
  double r = std::fmod(a, 360.0);
  if (r < 0.0) r += 360.0;
  return r >= 360.0 ? 0.0 : r;
}

Vec3 Meridian(double alpha_deg) {
  const double a = alpha_deg * kRadPerDeg;
  return {std::cos(a), std::sin(a), 0.0};
}

std::vector<Vec3> VertexDirections(const SwingPolygon& p) {
  std::vector<Vec3> v;
  v.reserve(p.vertices.size());
  for (const KeyOrientation& k : p.vertices) {
    v.push_back(DirectionFromPolar(k.polar_deg, k.azimuth_deg));
  }
  return v;
}

/// Polar angle where the great circle through unit a and b meets the
/// half-meridian at alpha. The meridian plane through +z and m = (cos alpha,
/// sin alpha, 0) has normal n_m = z x m; the edge plane has n_e = a x b; they
/// meet along d = n_e x n_m, taken with d . m > 0 (the half at alpha). d is
/// never +-z because the edge circle misses the poles (azimuth gap < 180).
double EdgeMeridianPolarDeg(const Vec3& a, const Vec3& b, double alpha_deg) {
  const Vec3 m = Meridian(alpha_deg);
  const Vec3 n_m = Cross(Vec3{0.0, 0.0, 1.0}, m);
  Vec3 d = Cross(Cross(a, b), n_m);
  if (Dot(d, m) < 0.0) d = -1.0 * d;
  return std::atan2(Dot(d, m), d.z) * kDegPerRad;
}

/// f(alpha) for a polygon: the edge i -> i+1 whose azimuth sector
/// [az_i, az_i + gap_i] (counter-clockwise, gap_i < 180) holds alpha is the
/// one the half-meridian crosses: a minor arc of a great circle that misses
/// the poles has monotonic azimuth, and it spans exactly its gap.
double PolygonBoundaryDeg(const SwingPolygon& p, double alpha_deg) {
  const std::vector<Vec3> v = VertexDirections(p);
  const size_t n = v.size();
  for (size_t i = 0; i < n; ++i) {
    const size_t j = (i + 1) % n;
    const double gap =
        Wrap360(p.vertices[j].azimuth_deg - p.vertices[i].azimuth_deg);
    const double into = Wrap360(alpha_deg - p.vertices[i].azimuth_deg);
    if (into <= gap) return EdgeMeridianPolarDeg(v[i], v[j], alpha_deg);
  }
  // Rounding put alpha a hair past every sector end: it sits on a vertex.
  size_t best = 0;
  double best_gap = kInf;
  for (size_t i = 0; i < n; ++i) {
    const double d = Wrap360(alpha_deg - p.vertices[i].azimuth_deg);
    const double g = std::min(d, 360.0 - d);
    if (g < best_gap) best_gap = g, best = i;
  }
  return p.vertices[best].polar_deg;
}

/// The ellipse: f(alpha) = a b / sqrt((b cos alpha)^2 + (a sin alpha)^2).
double EllipseBoundaryDeg(const SwingEllipse& e, double alpha_deg) {
  const double a = e.half_angle_x_deg, b = e.half_angle_y_deg;
  const double c = std::cos(alpha_deg * kRadPerDeg);
  const double s = std::sin(alpha_deg * kRadPerDeg);
  return a * b / std::hypot(b * c, a * s);
}

struct Closest {
  double distance_deg = kInf;
  Vec3 point;
};

/// The foot of d on the great circle of the minor arc a -> b, if it lies
/// on the arc: then it is the closest point of the whole circle to d.
bool FootOnArc(const Vec3& a, const Vec3& b, const Vec3& d, Vec3* foot) {
  const Vec3 n = Normalized(Cross(a, b));
  const Vec3 p = d - Dot(d, n) * n;
  if (Norm(p) < 1e-300) return false;  // d is a pole of the circle
  *foot = Normalized(p);
  return Dot(Cross(a, *foot), n) >= 0.0 && Dot(Cross(*foot, b), n) >= 0.0;
}

/// The closest boundary point of a polygon: the best foot that lies on its
/// arc, or a vertex. A vertex shared by an arc whose foot lies on it is
/// never strictly closest (that foot is the arc's closest point), so a vertex
/// competes only when the feet of both its arcs miss them; this keeps the
/// choice exact where the distance is flat along the boundary near a vertex.
Closest ClosestOnPolygon(const SwingPolygon& p, const Vec3& d) {
  const std::vector<Vec3> v = VertexDirections(p);
  const size_t n = v.size();
  std::vector<bool> foot_on_arc(n);
  Closest best;
  for (size_t i = 0; i < n; ++i) {
    Vec3 foot;
    foot_on_arc[i] = FootOnArc(v[i], v[(i + 1) % n], d, &foot);
    const double dist = AngleBetweenDeg(d, foot);
    if (foot_on_arc[i] && dist < best.distance_deg) {
      best.distance_deg = dist;
      best.point = foot;
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (foot_on_arc[i] || foot_on_arc[(i + n - 1) % n]) continue;
    const double dist = AngleBetweenDeg(d, v[i]);
    if (dist < best.distance_deg) best.distance_deg = dist, best.point = v[i];
  }
  return best;
}

Vec3 EllipsePoint(const SwingEllipse& e, double alpha_deg) {
  return DirectionFromPolar(EllipseBoundaryDeg(e, alpha_deg), alpha_deg);
}

/// d . b'(alpha), b(alpha) = (sin F cos alpha, sin F sin alpha, cos F) the
/// boundary point, F = f(alpha) in radians; with A, B the half angles in
/// radians, F' = -A B (A^2 - B^2) sin cos / ((B cos)^2 + (A sin)^2)^(3/2).
/// It vanishes where the distance from d to the curve is stationary.
double EllipseSlope(const SwingEllipse& e, const Vec3& d, double alpha_deg) {
  const double A = e.half_angle_x_deg * kRadPerDeg;
  const double B = e.half_angle_y_deg * kRadPerDeg;
  const double c = std::cos(alpha_deg * kRadPerDeg);
  const double s = std::sin(alpha_deg * kRadPerDeg);
  const double q = (B * c) * (B * c) + (A * s) * (A * s);
  const double F = A * B / std::sqrt(q);
  const double dF = -A * B * (A * A - B * B) * s * c / (q * std::sqrt(q));
  const Vec3 db{dF * std::cos(F) * c - std::sin(F) * s,
                dF * std::cos(F) * s + std::sin(F) * c, -dF * std::sin(F)};
  return Dot(d, db);
}

/// The ellipse boundary is the curve alpha -> (f(alpha), alpha). Its closest
/// point to d: a dense scan of alpha, then a golden-section refinement of
/// every local minimum of the scan in its bracket, best one kept, then a
/// bisection on the sign of d . b'(alpha) (a well-conditioned root, unlike
/// the flat minimum of the distance itself).
Closest ClosestOnEllipse(const SwingEllipse& e, const Vec3& d) {
  constexpr int kSamples = 360;
  constexpr double kStep = 360.0 / kSamples;
  std::vector<double> dist(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    dist[i] = AngleBetweenDeg(d, EllipsePoint(e, i * kStep));
  }
  auto at = [&](double alpha) {
    return AngleBetweenDeg(d, EllipsePoint(e, alpha));
  };
  Closest best;
  for (int i = 0; i < kSamples; ++i) {
    const double prev = dist[(i + kSamples - 1) % kSamples];
    const double next = dist[(i + 1) % kSamples];
    if (dist[i] > prev || dist[i] > next) continue;
    const double inv_phi = (std::sqrt(5.0) - 1.0) / 2.0;
    double lo = (i - 1) * kStep, hi = (i + 1) * kStep;
    double x1 = hi - inv_phi * (hi - lo), x2 = lo + inv_phi * (hi - lo);
    double f1 = at(x1), f2 = at(x2);
    while (hi - lo > 1e-12) {
      if (f1 <= f2) {
        hi = x2, x2 = x1, f2 = f1;
        x1 = hi - inv_phi * (hi - lo), f1 = at(x1);
      } else {
        lo = x1, x1 = x2, f1 = f2;
        x2 = lo + inv_phi * (hi - lo), f2 = at(x2);
      }
    }
    double alpha = 0.5 * (lo + hi);
    // Distance decreasing means d . b increasing: slope > 0 below the root.
    double b_lo = alpha - 1e-4, b_hi = alpha + 1e-4;
    if (EllipseSlope(e, d, b_lo) > 0.0 && EllipseSlope(e, d, b_hi) < 0.0) {
      for (int k = 0; k < 80; ++k) {
        const double mid = 0.5 * (b_lo + b_hi);
        (EllipseSlope(e, d, mid) > 0.0 ? b_lo : b_hi) = mid;
      }
      alpha = 0.5 * (b_lo + b_hi);
    }
    const double value = at(alpha);
    if (value < best.distance_deg) {
      best.distance_deg = value;
      best.point = EllipsePoint(e, alpha);
    }
  }
  return best;
}

Closest ClosestOnBoundary(const SwingLimit& swing, const Vec3& d) {
  if (const auto* p = std::get_if<SwingPolygon>(&swing)) {
    return ClosestOnPolygon(*p, d);
  }
  if (const auto* e = std::get_if<SwingEllipse>(&swing)) {
    return ClosestOnEllipse(*e, d);
  }
  return Closest{kInf, d};
}

}  // namespace

double BoundaryPolarDeg(const SwingLimit& swing, double alpha_deg) {
  if (const auto* p = std::get_if<SwingPolygon>(&swing)) {
    return PolygonBoundaryDeg(*p, alpha_deg);
  }
  if (const auto* e = std::get_if<SwingEllipse>(&swing)) {
    return EllipseBoundaryDeg(*e, alpha_deg);
  }
  return 180.0;
}

bool SwingInside(const SwingLimit& swing, const Vec3& d) {
  const double psi = PolarDeg(d);
  if (psi == 0.0) return true;
  return psi <= BoundaryPolarDeg(swing, std::atan2(d.y, d.x) * kDegPerRad);
}

double DistanceToBoundaryDeg(const SwingLimit& swing, const Vec3& d) {
  return ClosestOnBoundary(swing, d).distance_deg;
}

Vec3 NearestBoundaryPoint(const SwingLimit& swing, const Vec3& d) {
  return ClosestOnBoundary(swing, d).point;
}

}  // namespace jointlimits::reference
