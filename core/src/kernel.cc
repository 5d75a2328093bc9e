// The evaluation kernel's entry point: picks the small-call path
// (kernel_small.cc) or the output mode, whose loops are compiled separately
// (kernel_check.cc, kernel_clamp.cc, kernel_any.cc) for every Highway target
// and dispatched at run time.
#include "kernel.h"

namespace jointlimits::internal {

void EvaluateDispatch(const CompiledData& cd, const float* in, size_t count,
                      Projection proj, uint8_t* status, float* swing_excess,
                      float* twist_excess, float* clamped) {
  if (count <= kSmallQuats) {
    EvaluateSmallDispatch(cd, in, count, proj,
                          {status, swing_excess, twist_excess, clamped});
    return;
  }
  const KernelOutputs out{status, swing_excess, twist_excess, clamped};
  if (swing_excess != nullptr || twist_excess != nullptr) {
    EvaluateAny(cd, in, count, proj, out);
  } else if (clamped != nullptr) {
    EvaluateClamp(cd, in, count, proj, out);
  } else {
    EvaluateCheck(cd, in, count, proj, out);
  }
}

}  // namespace jointlimits::internal
