#include "motion_workload.h"

#include <utility>

#include "absl/status/status.h"
#include "jointlimits/fit/fit.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::bench {

absl::StatusOr<MotionWorkload> LoadMotionWorkload(size_t min_quats) {
  const std::string dir = MocapDir();
  std::vector<motion::BvhClip> all, train;
  for (const char* name :
       {"002_01", "002_02", "002_03", "006_01", "006_02", "006_03"}) {
    absl::StatusOr<motion::BvhClip> clip =
        motion::ReadBvhFile(dir + "/" + name + ".bvh");
    if (!clip.ok()) return clip.status();
    all.push_back(*std::move(clip));
  }
  for (size_t k : {0, 1, 3}) train.push_back(all[k]);
  fit::FitOptions options;
  options.name = "mocap_walks";
  absl::StatusOr<fit::FitResult> fitted = fit::FitLimitSet(train, options);
  if (!fitted.ok()) return fitted.status();
  MotionWorkload w;
  w.limits = std::move(fitted->limit_set);
  std::vector<std::string> names;
  for (const JointLimitSpec& j : w.limits.joints) names.push_back(j.joint);
  std::vector<float> once;
  for (const motion::BvhClip& clip : all) {
    const std::vector<float> r =
        motion::RotationsForJoints(clip, names, nullptr);
    once.insert(once.end(), r.begin(), r.end());
    w.clip_frames += clip.frame_count;
  }
  const size_t per_frame = 4 * names.size();
  while (w.rotations.size() < 4 * min_quats) {
    w.rotations.insert(w.rotations.end(), once.begin(), once.end());
  }
  w.frames = w.rotations.size() / per_frame;
  return w;
}

}  // namespace jointlimits::bench
