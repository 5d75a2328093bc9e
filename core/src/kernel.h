// Entry point of the SIMD evaluation kernel (kernel.cc).
#ifndef JOINTLIMITS_CORE_SRC_KERNEL_H_
#define JOINTLIMITS_CORE_SRC_KERNEL_H_

#include <cstddef>
#include <cstdint>

#include "compiled_data.h"
#include "jointlimits/core/evaluate.h"

namespace jointlimits::internal {

/// Evaluates `count` consecutive quaternions (x, y, z, w) of `in`, quaternion
/// i belonging to joint i mod joint_count, on the best enabled target.
/// `status` is required; the other outputs may be null.
void EvaluateDispatch(const CompiledData& cd, const float* in, size_t count,
                      Projection proj, uint8_t* status, float* swing_excess,
                      float* twist_excess, float* clamped);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_KERNEL_H_
