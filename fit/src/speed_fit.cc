#include "jointlimits/fit/speed_fit.h"

#include <algorithm>
#include <cmath>

#include "jointlimits/motion/quat.h"

namespace jointlimits::fit {

std::vector<double> ObservedSpeeds(const JointMotion& motion) {
  std::vector<double> out;
  for (const ClipRun& run : motion.runs) {
    if (!(run.frame_time_s > 0.0)) continue;
    for (size_t i = 1; i < run.count; ++i) {
      const size_t a = run.first + i - 1, b = run.first + i;
      const double deg =
          motion::RotationAngle(motion.rotations[a], motion.rotations[b]) *
          motion::kDegPerRad;
      out.push_back(deg / run.frame_time_s);
    }
  }
  return out;
}

SpeedFit FitSpeed(const JointMotion& motion, double coverage, double margin) {
  std::vector<double> speeds = ObservedSpeeds(motion);
  SpeedFit fit;
  fit.pairs = speeds.size();
  if (!speeds.empty()) {
    std::sort(speeds.begin(), speeds.end());
    const double rank =
        std::ceil(coverage * static_cast<double>(speeds.size()));
    const size_t k = static_cast<size_t>(
        std::clamp(rank, 1.0, static_cast<double>(speeds.size())));
    fit.quantile_deg_s = speeds[k - 1];
    fit.observed_max_deg_s = speeds.back();
  }
  fit.max_speed_deg_s =
      std::max(kMinFittedSpeedDegS, fit.quantile_deg_s * (1.0 + margin));
  return fit;
}

}  // namespace jointlimits::fit
