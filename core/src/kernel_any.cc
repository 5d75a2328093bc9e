// The evaluation kernel for calls that ask for any outputs, the excess angles
// among them, compiled by Highway for every x86-64 target and dispatched at run
// time (kernel.cc picks the mode).
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernel_any.cc"
// foreach_target.h first, then highway.h, then the rest (not sorted).
// clang-format off
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"
// clang-format on
#include "kernel.h"
#include "kernel_loops-inl.h"

HWY_BEFORE_NAMESPACE();
namespace jointlimits::internal {
namespace HWY_NAMESPACE {

void EvaluateAnyKernel(const CompiledData& cd, const float* in, size_t count,
                       Projection proj, const KernelOutputs& out) {
  EvaluateMode<kAny>(cd, in, count, proj, out);
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace jointlimits::internal {

HWY_EXPORT(EvaluateAnyKernel);

void EvaluateAny(const CompiledData& cd, const float* in, size_t count,
                 Projection proj, const KernelOutputs& out) {
  HWY_DYNAMIC_DISPATCH(EvaluateAnyKernel)(cd, in, count, proj, out);
}

}  // namespace jointlimits::internal
#endif  // HWY_ONCE
