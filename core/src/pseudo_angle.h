// The cheap, monotonic stand-in for atan2 that indexes the sector tables.
#ifndef JOINTLIMITS_CORE_SRC_PSEUDO_ANGLE_H_
#define JOINTLIMITS_CORE_SRC_PSEUDO_ANGLE_H_

#include <cmath>

namespace jointlimits::internal {

/// The "diamond angle" of the direction (x, y): with p = y / (|x| + |y|),
///   P = p        for x >= 0, y >= 0   (in [0, 1])
///   P = 2 - p    for x <  0           (in (1, 3))
///   P = 4 + p    for x >= 0, y <  0   (in [3, 4))
/// It increases with the azimuth atan2(y, x) from 0 to 360 degrees, and costs
/// one division. The kernel computes the same expression in SIMD lanes
/// (kernel-inl.h); the compiler uses this one to build the bins.
inline double PseudoAngle(double x, double y) {
  const double den = std::abs(x) + std::abs(y);
  if (den == 0.0) return 0.0;
  const double p = y / den;
  if (x < 0.0) return 2.0 - p;
  return y >= 0.0 ? p : 4.0 + p;
}

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_PSEUDO_ANGLE_H_
