// Twist range checks of the reference, measured around the circle.
#include <algorithm>
#include <cmath>

#include "jointlimits/reference/reference.h"

namespace jointlimits::reference {
namespace {

/// Shorter way around the circle between angles a and b, in [0, 180].
double CircleDistanceDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d < 0.0) d += 360.0;
  return std::min(d, 360.0 - d);
}

}  // namespace

/// Valid iff min <= t <= max. t lives in (-180, 180], so t = 180 is
/// the angle -180 and lies in a range starting at -180.
bool TwistInside(const TwistRange& range, double t_deg) {
  if (range.min_deg <= t_deg && t_deg <= range.max_deg) return true;
  return t_deg == 180.0 && range.min_deg == -180.0;
}

/// For t outside [min, max] the nearest point of the arc [min, max] is one of
/// its ends; the shorter way to the farther end would cross the nearer one,
/// so the excess is min(dist(t, min), dist(t, max)) around the circle.
double TwistExcessDeg(const TwistRange& range, double t_deg) {
  if (TwistInside(range, t_deg)) return 0.0;
  return std::min(CircleDistanceDeg(t_deg, range.min_deg),
                  CircleDistanceDeg(t_deg, range.max_deg));
}

double TwistDistanceDeg(const TwistRange& range, double t_deg) {
  const double to_ends = std::min(CircleDistanceDeg(t_deg, range.min_deg),
                                  CircleDistanceDeg(t_deg, range.max_deg));
  return TwistInside(range, t_deg) ? -to_ends : to_ends;
}

double ClampTwistDeg(const TwistRange& range, double t_deg) {
  if (TwistInside(range, t_deg)) return t_deg;
  const double to_min = CircleDistanceDeg(t_deg, range.min_deg);
  const double to_max = CircleDistanceDeg(t_deg, range.max_deg);
  if (to_min < to_max) return range.min_deg;
  if (to_max < to_min) return range.max_deg;
  return t_deg < range.min_deg ? range.min_deg : range.max_deg;  // plain clamp
}

}  // namespace jointlimits::reference
