// Entry points of the SIMD evaluation kernel: EvaluateDispatch (kernel.cc)
// picks the output mode; each mode's loops are compiled for every Highway
// target in their own file (kernel_check.cc, kernel_clamp.cc, kernel_any.cc),
// the small-call path for all three in kernel_small.cc.
#ifndef JOINTLIMITS_CORE_SRC_KERNEL_H_
#define JOINTLIMITS_CORE_SRC_KERNEL_H_

#include <atomic>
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

/// The most quaternions the small-call path takes (one vector of 4 lanes).
inline constexpr size_t kSmallQuats = 4;

/// A small-call kernel of one output mode on one target: `count` <=
/// kSmallQuats consecutive quaternions of `in`, quaternion i of joint
/// i mod joint_count, into `out` (its speed_excess_deg_s aside). Returns the
/// violating frames.
using SmallKernelFn = uint32_t (*)(const CompiledData& cd, const float* in,
                                   size_t count, Projection proj,
                                   const EvalOutput& out);

/// The small-call path's kernels of one target, by output mode (check,
/// clamp, any) and joint layout (0: per-lane joints, 1: one joint).
struct SmallKernels {
  SmallKernelFn fn[3][2];
};

/// Where the chosen target's small-call kernels are kept (null: none chosen
/// since start-up or ForgetChosenKernels).
inline std::atomic<const SmallKernels*>& ChosenSmallKernelsSlot() {
  static std::atomic<const SmallKernels*> chosen{nullptr};
  return chosen;
}

/// Chooses the best enabled target's small-call kernels (through Highway's
/// dispatch) and keeps them in the slot.
const SmallKernels& ChooseSmallKernels();

/// The small-call kernels of the best enabled target: one atomic load per
/// call once chosen, no dispatch through Highway's table.
inline const SmallKernels& ChosenSmallKernels() {
  const SmallKernels* k =
      ChosenSmallKernelsSlot().load(std::memory_order_acquire);
  return k != nullptr ? *k : ChooseSmallKernels();
}

/// Drops the choice: the enabled targets changed (SetSimdMode and friends).
void ForgetChosenKernels();

/// At most kSmallQuats quaternions, any output mode, on the chosen target.
/// Returns the violating frames.
inline uint32_t EvaluateSmallDispatch(const CompiledData& cd, const float* in,
                                      size_t count, Projection proj,
                                      const EvalOutput& out) {
  const int mode =
      out.swing_excess_deg != nullptr || out.twist_excess_deg != nullptr
          ? 2
          : static_cast<int>(out.clamped != nullptr);
  return ChosenSmallKernels().fn[mode][cd.joint_count == 1](cd, in, count, proj,
                                                            out);
}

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
