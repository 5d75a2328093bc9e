// DirectRotation and RotationAngle (motion/quat.h).
#include "jointlimits/motion/quat.h"

#include <cmath>

#include "glm/glm.hpp"

namespace jointlimits::motion {

glm::dquat DirectRotation(const glm::dvec3& a, const glm::dvec3& b) {
  // The half-way quaternion: (a x b, 1 + a . b) normalized is the rotation
  // by angle(a, b) about a x b (paper eq. 11 with k = a . b).
  const double k = glm::dot(a, b);
  const glm::dvec3 axis = glm::cross(a, b);
  if (k < -1.0 + 1e-12 && glm::length(axis) < 1e-6) {
    // Opposite directions: a half turn about the axis of a's smallest
    // component crossed with a, which is perpendicular to a.
    glm::dvec3 e(0.0);
    const glm::dvec3 m = glm::abs(a);
    e[m.x <= m.y && m.x <= m.z ? 0 : (m.y <= m.z ? 1 : 2)] = 1.0;
    const glm::dvec3 u = glm::normalize(glm::cross(a, e));
    return FromXyzw(u.x, u.y, u.z, 0.0);
  }
  return glm::normalize(FromXyzw(axis.x, axis.y, axis.z, 1.0 + k));
}

double RotationAngle(const glm::dquat& q, const glm::dquat& r) {
  const double s = glm::dot(q, r) < 0.0 ? -1.0 : 1.0;
  const glm::dquat d = q - s * r;
  const glm::dquat p = q + s * r;
  return 4.0 * std::atan2(std::sqrt(glm::dot(d, d)), std::sqrt(glm::dot(p, p)));
}

}  // namespace jointlimits::motion
