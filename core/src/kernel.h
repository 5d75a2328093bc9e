// Entry points of the SIMD evaluation kernel: EvaluateDispatch (kernel.cc)
// picks the output mode; each mode's loops are compiled for every Highway
// target in their own file (kernel_check.cc, kernel_clamp.cc, kernel_any.cc).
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

/// Where a kernel writes (EvalOutput's arrays): `status` always; the others
/// when not null.
struct KernelOutputs {
  uint8_t* status;
  float* swing_excess;
  float* twist_excess;
  float* clamped;
};

/// One output mode each, dispatched to the best enabled target: status only;
/// status and the clamped rotation; any outputs (the excess angles among
/// them).
void EvaluateCheck(const CompiledData& cd, const float* in, size_t count,
                   Projection proj, const KernelOutputs& out);
void EvaluateClamp(const CompiledData& cd, const float* in, size_t count,
                   Projection proj, const KernelOutputs& out);
void EvaluateAny(const CompiledData& cd, const float* in, size_t count,
                 Projection proj, const KernelOutputs& out);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_KERNEL_H_
