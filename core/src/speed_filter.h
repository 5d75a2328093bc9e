// The speed rule's SIMD filter (speed_filter.cc): which joints of one frame
// may have turned too fast since the frame before.
#ifndef JOINTLIMITS_CORE_SRC_SPEED_FILTER_H_
#define JOINTLIMITS_CORE_SRC_SPEED_FILTER_H_

#include <cstddef>
#include <cstdint>

namespace jointlimits::internal {

/// `prev` and `cur`: joint_count quaternions (x, y, z, w) each, of any norm;
/// `lo`: joint_count thresholds. Writes to `out` the indices j, ascending,
/// for which w_j > lo_j |p_j|^2 |f_j|^2 in float32, with
/// w = sum_{i<k} (p_i f_k - p_k f_i)^2 = |p|^2 |f|^2 - <p, f>^2, or for which
/// |p_j|^2 |f_j|^2 is not within [1e-20, 1e30] (non-finite, huge or tiny
/// inputs, which only double precision can judge). Returns how many. Runs on
/// the best enabled SIMD target (SetSimdMode / ForceSimdTarget choose).
size_t SpeedCandidates(const float* prev, const float* cur, const float* lo,
                       size_t joint_count, uint16_t* out);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_SPEED_FILTER_H_
