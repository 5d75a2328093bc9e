// Where observed directions and angles are centred: the smallest cap
// holding a set of directions, the shortest arc holding a fraction of angles.
#ifndef JOINTLIMITS_FIT_SPHERE_STATS_H_
#define JOINTLIMITS_FIT_SPHERE_STATS_H_

#include <span>

#include "glm/vec3.hpp"

namespace jointlimits::fit {

/// The centre of the smallest spherical cap holding every unit direction:
/// the unit c maximizing min_i c . d_i. For directions in an open
/// hemisphere, c = p / |p| with p the point of their convex hull nearest the
/// origin (the dual of the min-max problem), found by Gilbert's algorithm
/// (a few hundred exact line searches; deterministic). When the hull holds
/// the origin (the directions reach around more than a hemisphere) there is
/// no such cap, and the normalized mean is returned instead; for an empty
/// set or a zero mean, +z.
glm::dvec3 SmallestCapCentre(std::span<const glm::dvec3> directions);

/// The shortest arc of the circle holding at least ceil(coverage * n) of the
/// angles (radians, any range), found over the sorted angles in O(n log n).
struct Arc {
  double centre_rad = 0.0;  ///< in (-pi, pi]
  double width_rad = 0.0;   ///< in [0, 2 pi)
  size_t held = 0;
};
Arc ShortestArc(std::span<const double> angles_rad, double coverage);

}  // namespace jointlimits::fit

#endif  // JOINTLIMITS_FIT_SPHERE_STATS_H_
