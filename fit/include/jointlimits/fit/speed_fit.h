// Speed limits fitted to motion capture: each joint's max_speed_deg_s from
// the angular speeds observed frame to frame.
#ifndef JOINTLIMITS_FIT_SPEED_FIT_H_
#define JOINTLIMITS_FIT_SPEED_FIT_H_

#include <cstddef>
#include <vector>

#include "jointlimits/fit/joint_motion.h"

namespace jointlimits::fit {

/// The slowest limit a fit gives (degrees per second): a joint that hardly
/// moved in the clips still gets one (0 would mean no limit), and it is far
/// above the turn float32 rounding alone shows (~1e-3 deg/s at 60 Hz).
inline constexpr double kMinFittedSpeedDegS = 10.0;

/// The angular speed of a joint between consecutive frames of each clip, as
/// the speed rule measures it: the angle of the rotation from one local
/// rotation to the next, 2 acos(|<q_i, q_i+1>|) (the same in any constraint
/// frame, q_c = P^-1 q C), over the clip's frame time; degrees per second,
/// in clip and frame order.
std::vector<double> ObservedSpeeds(const JointMotion& motion);

struct SpeedFit {
  /// The fitted limit: quantile x (1 + margin), at least
  /// kMinFittedSpeedDegS.
  double max_speed_deg_s = 0.0;
  /// The `coverage` quantile of the observed speeds (the nearest rank: the
  /// smallest speed that at least that fraction of them does not exceed).
  double quantile_deg_s = 0.0;
  double observed_max_deg_s = 0.0;
  /// Frame pairs measured.
  size_t pairs = 0;
};

/// The speed limit of a joint: the `coverage` quantile of its observed
/// speeds, in (0, 1], times (1 + margin), margin >= 0.
SpeedFit FitSpeed(const JointMotion& motion, double coverage, double margin);

}  // namespace jointlimits::fit

#endif  // JOINTLIMITS_FIT_SPEED_FIT_H_
