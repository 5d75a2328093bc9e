// The small-call path of the evaluation kernel (kernel_small-inl.h), every
// output mode, compiled by Highway for every x86-64 target; the choice of
// target is made once and kept (ChosenSmallKernels), not per call.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "kernel_small.cc"
// foreach_target.h first, then highway.h, then the rest (not sorted).
// clang-format off
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"
// clang-format on
#include "kernel.h"
#include "kernel_small-inl.h"

HWY_BEFORE_NAMESPACE();
namespace jointlimits::internal {
namespace HWY_NAMESPACE {

const SmallKernels* SmallKernelsOfTarget() {
  static constexpr SmallKernels kKernels = {{
      {&EvaluateSmall<false, kCheckOnly>, &EvaluateSmall<true, kCheckOnly>},
      {&EvaluateSmall<false, kClampOnly>, &EvaluateSmall<true, kClampOnly>},
      {&EvaluateSmall<false, kAny>, &EvaluateSmall<true, kAny>},
  }};
  return &kKernels;
}

}  // namespace HWY_NAMESPACE
}  // namespace jointlimits::internal
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace jointlimits::internal {

HWY_EXPORT(SmallKernelsOfTarget);

const SmallKernels& ChooseSmallKernels() {
  const SmallKernels* k = HWY_DYNAMIC_DISPATCH(SmallKernelsOfTarget)();
  ChosenSmallKernelsSlot().store(k, std::memory_order_release);
  return *k;
}

void ForgetChosenKernels() {
  ChosenSmallKernelsSlot().store(nullptr, std::memory_order_release);
}

}  // namespace jointlimits::internal
#endif  // HWY_ONCE
