// The speed rule's SIMD filter (speed_filter.cc): which joints of a run of
// frames may have turned too fast since the frames before them.
#ifndef JOINTLIMITS_CORE_SRC_SPEED_FILTER_H_
#define JOINTLIMITS_CORE_SRC_SPEED_FILTER_H_

#include <cstddef>
#include <cstdint>

namespace jointlimits::internal {

/// `frames`: frame_count frames of joint_count quaternions (x, y, z, w), of
/// any norm. Frame k's previous rotations are `prev_frames` + 4 joint_count k
/// when prev_frames is given (frame_count frames of them), else the frame
/// before it in `frames`, and `first_prev` (joint_count quaternions) for
/// frame 0. `lo`: joint_count thresholds.
///
/// Writes to `out` (room for frame_count x joint_count) the indices
/// k joint_count + j, ascending, for which min(a, 4.009 - a) > lo_j in
/// float32, a = |f - p|^2 (p the previous rotation, f frame k's): for
/// quaternions within 1e-3 of unit length, every turn whose
/// sin^2(theta / 2) exceeds lo_j / 0.998 (speed_rule.cc chooses lo_j); those
/// farther (status bit kStatusRenormalized) the caller decides without the
/// filter. Returns how many. Runs on the best enabled SIMD target
/// (SetSimdMode / ForceSimdTarget).
size_t SpeedCandidates(const float* first_prev, const float* prev_frames,
                       const float* frames, size_t frame_count,
                       size_t joint_count, const float* c, uint32_t* out);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_SPEED_FILTER_H_
