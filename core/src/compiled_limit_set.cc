#include "jointlimits/core/compiled_limit_set.h"

#include <atomic>
#include <cstdlib>
#include <cstring>

#include "absl/base/attributes.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "compile.h"
#include "compiled_data.h"
#include "hwy/targets.h"
#include "jointlimits/core/speed.h"
#include "kernel.h"
#include "speed_rule.h"
#include "validate.h"

namespace jointlimits {

CompiledLimitSet::CompiledLimitSet() = default;
CompiledLimitSet::~CompiledLimitSet() = default;

absl::StatusOr<std::shared_ptr<const CompiledLimitSet>>
CompiledLimitSet::Compile(const LimitSetSpec& spec) {
  if (absl::Status s = internal::ValidateSet(spec); !s.ok()) return s;
  std::shared_ptr<CompiledLimitSet> set(new CompiledLimitSet());
  set->name_ = spec.name;
  for (const JointLimitSpec& j : spec.joints) {
    set->joint_names_.push_back(j.joint);
  }
  set->spec_ = spec;
  set->data_ = internal::BuildTables(spec);
  for (const JointLimitSpec& j : spec.joints) {
    set->data_->max_speed_deg_s.push_back(j.max_speed_deg_s);
    if (j.max_speed_deg_s > 0.0) set->data_->any_speed_limit = true;
  }
  static std::atomic<uint64_t> serials{0};
  set->data_->serial = ++serials;
  return std::shared_ptr<const CompiledLimitSet>(std::move(set));
}

namespace {

/// Any other call: the kernel on the whole batch, the speed rule, then the
/// violating frames.
ABSL_ATTRIBUTE_NOINLINE uint32_t EvaluateBatch(const internal::CompiledData& cd,
                                               const EvalInput& in,
                                               const EvalOutput& out,
                                               size_t count) {
  const size_t J = cd.joint_count;
  const bool speed = in.speed != nullptr &&
                     in.speed->frame_time_us != nullptr &&
                     in.speed->history != nullptr;
  // The speed rule checks each frame's input against the previous frame's
  // result: an in-place clamp would overwrite inputs it has yet to check, so
  // then it clamps frame by frame itself.
  const bool clamp_each_frame =
      speed && out.clamped != nullptr && out.clamped == in.rotations;
  internal::EvaluateDispatch(cd, in.rotations, count, in.projection, out.status,
                             out.swing_excess_deg, out.twist_excess_deg,
                             clamp_each_frame ? nullptr : out.clamped);
  if (speed) {
    internal::ApplySpeedRule(cd, in, out, clamp_each_frame);
  } else if (out.speed_excess_deg_s != nullptr) {
    std::memset(out.speed_excess_deg_s, 0, count * sizeof(float));
  }
  uint32_t violating = 0;
  if (J == 1) {
    for (size_t f = 0; f < count; ++f) {
      violating += (out.status[f] & kStatusOutside) != 0;
    }
    return violating;
  }
  // A frame violates when any of its J status bytes has an outside bit: with
  // J >= 8, OR the frame's bytes 8 at a time (the last word overlapping the
  // one before; OR does not mind), then test every byte of the result.
  constexpr uint64_t kOutsideBytes = 0x0101010101010101ull * kStatusOutside;
  for (size_t f = 0; f < in.frame_count; ++f) {
    const uint8_t* st = out.status + f * J;
    uint64_t any = 0;
    if (J >= 8) {
      uint64_t w;
      for (size_t j = 0; j + 8 <= J; j += 8) {
        std::memcpy(&w, st + j, 8);
        any |= w;
      }
      std::memcpy(&w, st + J - 8, 8);
      any |= w;
    } else {
      for (size_t j = 0; j < J; ++j) any |= st[j];
    }
    violating += (any & kOutsideBytes) != 0;
  }
  return violating;
}

}  // namespace

uint32_t CompiledLimitSet::Evaluate(const EvalInput& in,
                                    const EvalOutput& out) const noexcept {
  const size_t count = in.frame_count * joint_count();
  if (count == 0 || in.rotations == nullptr || out.status == nullptr) return 0;
  if (count <= internal::kSmallQuats && in.speed == nullptr &&
      out.speed_excess_deg_s == nullptr) {
    // A call per joint, as engines and IK solvers make: the small-call
    // kernel directly.
    return internal::EvaluateSmallDispatch(*data_, in.rotations, count,
                                           in.projection, out);
  }
  return EvaluateBatch(*data_, in, out, count);
}

namespace {

int64_t& ForcedTarget() {
  static int64_t forced = 0;
  return forced;
}

void ApplyTargets() {
  const int64_t forced = ForcedTarget();
  hwy::SetSupportedTargetsForTest(forced);
  internal::ForgetChosenKernels();
}

/// A cap name and the Highway target it stops at (0: none). On x86 a lower
/// target bit is a better target, so the cap disables every bit below its
/// own; "scalar" stops at EMU128, which disables every x86 target and leaves
/// the portable one (HWY_SCALAR or HWY_EMU128, whichever is built).
struct Cap {
  const char* name;
  int64_t target;
};
constexpr Cap kCaps[] = {
    {"best", 0},
    {"avx512", HWY_AVX3},
    {"avx3", HWY_AVX3},
    {"avx2", HWY_AVX2},
    {"sse4", HWY_SSE4},
    {"ssse3", HWY_SSSE3},
    {"scalar", HWY_EMU128},
};

const Cap*& CurrentCap() {
  static const Cap* cap = &kCaps[0];
  return cap;
}

absl::Status& EnvironmentStatus() {
  static absl::Status* status = new absl::Status();
  return *status;
}

struct EnvInit {
  EnvInit() {
    const char* v = std::getenv("JOINTLIMITS_FORCE_SCALAR");
    if (v != nullptr && v[0] != '\0' && std::strcmp(v, "0") != 0) {
      SetSimdMode(SimdMode::kScalar);
    }
    const char* cap = std::getenv("JOINTLIMITS_SIMD");
    if (cap != nullptr && cap[0] != '\0') {
      if (absl::Status s = SetSimdCap(cap); !s.ok()) {
        EnvironmentStatus() = absl::InvalidArgumentError(
            absl::StrCat("JOINTLIMITS_SIMD=", cap, ": ", s.message()));
      }
    }
  }
};
const EnvInit env_init;

}  // namespace

absl::Status SetSimdCap(absl::string_view cap) {
  for (const Cap& c : kCaps) {
    if (absl::EqualsIgnoreCase(cap, c.name)) {
      CurrentCap() = &c;
      hwy::DisableTargets(c.target == 0 ? 0 : c.target - 1);
      ApplyTargets();
      return absl::OkStatus();
    }
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown SIMD target \"", absl::CHexEscape(cap),
                   "\": must be one of ", absl::StrJoin(SimdCapNames(), ", ")));
}

const char* SimdCap() { return CurrentCap()->name; }

const std::vector<std::string>& SimdCapNames() {
  static const std::vector<std::string>* names = [] {
    auto* v = new std::vector<std::string>();
    for (const Cap& c : kCaps) v->push_back(c.name);
    return v;
  }();
  return *names;
}

absl::Status SimdEnvironmentStatus() { return EnvironmentStatus(); }

void SetSimdMode(SimdMode mode) {
  // The portable one-lane target: HWY_SCALAR or HWY_EMU128, whichever is built.
  ForcedTarget() = mode == SimdMode::kScalar ? (HWY_SCALAR | HWY_EMU128) : 0;
  ApplyTargets();
}

void ForceSimdTarget(int64_t target) {
  ForcedTarget() = target;
  ApplyTargets();
}

std::vector<int64_t> AvailableSimdTargets() {
  std::vector<int64_t> out;
  const int64_t saved = ForcedTarget();
  hwy::SetSupportedTargetsForTest(0);
  for (int64_t t : hwy::SupportedAndGeneratedTargets()) out.push_back(t);
  hwy::SetSupportedTargetsForTest(saved);
  return out;
}

std::vector<int64_t> CompiledSimdTargets() {
  std::vector<int64_t> out;
  // The best target has the lowest bit on x86.
  for (int64_t targets = HWY_TARGETS; targets != 0; targets &= targets - 1) {
    out.push_back(targets & -targets);
  }
  return out;
}

const char* SimdTargetName(int64_t target) { return hwy::TargetName(target); }

const char* ActiveSimdTarget() {
  const int64_t forced = ForcedTarget();
  const int64_t supported =
      hwy::SupportedTargets() & HWY_TARGETS & (forced != 0 ? forced : ~0LL);
  // The best target has the lowest bit on x86.
  return hwy::TargetName(supported & -supported);
}

}  // namespace jointlimits
