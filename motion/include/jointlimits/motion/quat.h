// Double-precision rotation helpers of the motion tools, on GLM.
//
/// GLM's quaternion constructor takes (w, x, y, z) while every file and wire
/// format of this project is (x, y, z, w): FromXyzw and ToXyzw are the only
/// places the motion and fit libraries convert between the two.
#ifndef JOINTLIMITS_MOTION_QUAT_H_
#define JOINTLIMITS_MOTION_QUAT_H_

#include <array>
#include <cmath>
#include <numbers>

#include "glm/gtc/quaternion.hpp"
#include "glm/vec3.hpp"

namespace jointlimits::motion {

inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;

/// A quaternion from components in wire order (x, y, z, w).
inline glm::dquat FromXyzw(double x, double y, double z, double w) {
  return glm::dquat(w, x, y, z);
}
template <typename T>
glm::dquat FromXyzw(const std::array<T, 4>& q) {
  return FromXyzw(q[0], q[1], q[2], q[3]);
}
/// Components in wire order (x, y, z, w).
inline std::array<double, 4> ToXyzw(const glm::dquat& q) {
  return {q.x, q.y, q.z, q.w};
}

/// Rotation by `angle_rad` about the unit axis e_axis (0: x, 1: y, 2: z):
/// (sin(angle/2) e_axis, cos(angle/2)).
inline glm::dquat AxisRotation(int axis, double angle_rad) {
  const double h = 0.5 * angle_rad;
  std::array<double, 4> xyzw = {0.0, 0.0, 0.0, std::cos(h)};
  xyzw[axis] = std::sin(h);
  return FromXyzw(xyzw);
}

/// The direct rotation (the smallest angle, axis a x b) taking unit `a` to
/// unit `b`; for b = -a, the half turn about an axis perpendicular to a.
glm::dquat DirectRotation(const glm::dvec3& a, const glm::dvec3& b);

/// Angle between unit directions in radians, atan2(|a x b|, a . b): precise
/// for tiny and for near-pi angles, unlike acos(a . b).
inline double AngleBetween(const glm::dvec3& a, const glm::dvec3& b) {
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

/// Angle in radians of the rotation taking q to r (q and -q are one
/// rotation): 4 atan2(|q - s r|, |q + s r|), s the sign of q . r (the
/// angle on S^3 between q and s r is half the rotation angle).
double RotationAngle(const glm::dquat& q, const glm::dquat& r);

}  // namespace jointlimits::motion

#endif  // JOINTLIMITS_MOTION_QUAT_H_
