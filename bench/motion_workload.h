// Real motion for the kernel's benchmarks: the clips in data/mocap/, read
// by jointlimits_motion, and a limit set fitted to some of them by
// jointlimits_fit, so that most rotations are inside, as avatar validation
// sees them.
#ifndef JOINTLIMITS_BENCH_MOTION_WORKLOAD_H_
#define JOINTLIMITS_BENCH_MOTION_WORKLOAD_H_

#include <cstddef>
#include <cstdlib>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "jointlimits/core/limit_spec.h"

namespace jointlimits::bench {

struct MotionWorkload {
  /// Fitted (12 key orientations, 5-degree margin, every sample held) to
  /// the walks 002_01, 002_02 and 006_01: the run and the basketball clips
  /// are motion it has not seen.
  LimitSetSpec limits;
  /// Every frame of the six clips, the set's joints in its order, repeated
  /// until `frames` x joints fills about `min_quats` quaternions (the same
  /// memory as the uniform batches, so that memcpy moves the same bytes).
  std::vector<float> rotations;
  size_t frames = 0;
  size_t clip_frames = 0;  ///< frames of the six clips before repeating
};

/// Where the clips are: $JOINTLIMITS_MOCAP_DIR, or the repository's
/// data/mocap (the build's source tree).
inline std::string MocapDir() {
  const char* env = std::getenv("JOINTLIMITS_MOCAP_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  return JOINTLIMITS_SOURCE_DIR "/data/mocap";
}

/// Reads the clips and fits the limits (a few seconds).
absl::StatusOr<MotionWorkload> LoadMotionWorkload(size_t min_quats);

}  // namespace jointlimits::bench

#endif  // JOINTLIMITS_BENCH_MOTION_WORKLOAD_H_
