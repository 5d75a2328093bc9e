// Small double-precision vector and quaternion helpers for the reference.
//
/// Written from the textbook definitions (Liu & Prakash, section 2.1), with no
/// SIMD and no GLM, so that the reference shares nothing with the fast path.
/// Quaternions are stored (x, y, z, w), scalar last, as on the wire.
#ifndef JOINTLIMITS_REFERENCE_QUAT_H_
#define JOINTLIMITS_REFERENCE_QUAT_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace jointlimits::reference {

inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;

struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

inline Vec3 operator+(const Vec3& a, const Vec3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline Vec3 operator-(const Vec3& a, const Vec3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline Vec3 operator*(double s, const Vec3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline double Dot(const Vec3& a, const Vec3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
inline Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Norm(const Vec3& a) { return std::sqrt(Dot(a, a)); }
inline Vec3 Normalized(const Vec3& a) { return (1.0 / Norm(a)) * a; }

/// Angle between two unit directions in degrees, atan2(|a x b|, a . b): exact
/// to rounding for tiny and for near-180 angles, unlike acos(a . b).
inline double AngleBetweenDeg(const Vec3& a, const Vec3& b) {
  return std::atan2(Norm(Cross(a, b)), Dot(a, b)) * kDegPerRad;
}

/// The unit direction with polar angle `polar_deg` from +z and azimuth
/// `azimuth_deg` from +x toward +y.
inline Vec3 DirectionFromPolar(double polar_deg, double azimuth_deg) {
  const double p = polar_deg * kRadPerDeg;
  const double a = azimuth_deg * kRadPerDeg;
  return {std::sin(p) * std::cos(a), std::sin(p) * std::sin(a), std::cos(p)};
}

/// Polar angle of a direction from +z, in [0, 180] degrees.
inline double PolarDeg(const Vec3& d) {
  return std::atan2(std::hypot(d.x, d.y), d.z) * kDegPerRad;
}

struct Quat {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  double w = 1.0;
};

inline Quat FromXyzw(const std::array<double, 4>& q) {
  return {q[0], q[1], q[2], q[3]};
}
inline std::array<double, 4> ToXyzw(const Quat& q) {
  return {q.x, q.y, q.z, q.w};
}

/// Hamilton product (paper eq. 1): (w1 w2 - v1.v2, w1 v2 + w2 v1 + v1 x v2).
inline Quat Multiply(const Quat& a, const Quat& b) {
  return {a.w * b.x + b.w * a.x + (a.y * b.z - a.z * b.y),
          a.w * b.y + b.w * a.y + (a.z * b.x - a.x * b.z),
          a.w * b.z + b.w * a.z + (a.x * b.y - a.y * b.x),
          a.w * b.w - (a.x * b.x + a.y * b.y + a.z * b.z)};
}

/// The inverse of a unit quaternion: (-v, w).
inline Quat Conjugate(const Quat& q) { return {-q.x, -q.y, -q.z, q.w}; }
inline Quat Negated(const Quat& q) { return {-q.x, -q.y, -q.z, -q.w}; }
inline double Dot(const Quat& a, const Quat& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
}

/// Euclidean norm, scaled by the largest |component| first so that neither
/// 1e300 nor denormal components overflow or lose all precision.
inline double RobustNorm(const Quat& q) {
  const double m =
      std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z), std::abs(q.w)});
  if (m == 0.0 || !std::isfinite(m)) return m;
  const double x = q.x / m, y = q.y / m, z = q.z / m, w = q.w / m;
  return m * std::sqrt(x * x + y * y + z * z + w * w);
}

/// q / |q| (robust scaling as RobustNorm); q must be finite and non-zero.
inline Quat Normalized(const Quat& q) {
  const double m =
      std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z), std::abs(q.w)});
  Quat s{q.x / m, q.y / m, q.z / m, q.w / m};
  const double n = std::sqrt(Dot(s, s));
  return {s.x / n, s.y / n, s.z / n, s.w / n};
}

/// Rotation by `angle_deg` about the unit `axis`: (axis sin(theta/2),
/// cos(theta/2)) (paper section 2.1).
inline Quat FromAxisAngleDeg(const Vec3& axis, double angle_deg) {
  const double h = 0.5 * angle_deg * kRadPerDeg;
  const double s = std::sin(h);
  return {axis.x * s, axis.y * s, axis.z * s, std::cos(h)};
}

/// R_q(v) = q (0, v) q^-1 (paper eq. 2), for a unit q.
inline Vec3 Rotate(const Quat& q, const Vec3& v) {
  const Quat p = Multiply(Multiply(q, Quat{v.x, v.y, v.z, 0.0}), Conjugate(q));
  return {p.x, p.y, p.z};
}

/// Angle of the rotation taking unit a to unit b, 2 acos(|a . b|). With
/// theta = acos(|a . b|) the angle between a and s b on S^3 (s the sign of
/// a . b), |a - s b| = 2 sin(theta/2) and |a + s b| = 2 cos(theta/2), so it is
/// 4 atan2(|a - s b|, |a + s b|), which keeps tiny angles precise. In
/// degrees, in [0, 180].
inline double RotationAngleDeg(const Quat& a, const Quat& b) {
  const double s = Dot(a, b) < 0.0 ? -1.0 : 1.0;
  const Quat d{a.x - s * b.x, a.y - s * b.y, a.z - s * b.z, a.w - s * b.w};
  const Quat p{a.x + s * b.x, a.y + s * b.y, a.z + s * b.z, a.w + s * b.w};
  return 4.0 * std::atan2(std::sqrt(Dot(d, d)), std::sqrt(Dot(p, p))) *
         kDegPerRad;
}

}  // namespace jointlimits::reference

#endif  // JOINTLIMITS_REFERENCE_QUAT_H_
