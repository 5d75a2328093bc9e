// A validated, compiled, immutable limit set: compile once, evaluate often.
#ifndef JOINTLIMITS_CORE_COMPILED_LIMIT_SET_H_
#define JOINTLIMITS_CORE_COMPILED_LIMIT_SET_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/limit_spec.h"

namespace jointlimits {

namespace internal {
struct CompiledData;  // core/src/compiled_data.h
}  // namespace internal

/// Immutable and thread-safe once built; Evaluate never allocates, locks,
/// logs, calls trigonometric functions or fails.
class CompiledLimitSet {
 public:
  /// Validates every field of `spec` and precomputes the evaluation tables.
  /// Errors are INVALID_ARGUMENT naming the joint, the field and the problem,
  /// e.g. `joint "l_shoulder": vertex 3: azimuth gap to vertex 4 is 190 deg,
  /// must be < 180` (vertices are numbered from 0).
  static absl::StatusOr<std::shared_ptr<const CompiledLimitSet>> Compile(
      const LimitSetSpec& spec);

  ~CompiledLimitSet();
  CompiledLimitSet(const CompiledLimitSet&) = delete;
  CompiledLimitSet& operator=(const CompiledLimitSet&) = delete;

  const std::string& name() const { return name_; }
  size_t joint_count() const { return joint_names_.size(); }
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  /// The spec it was compiled from (already validated).
  const LimitSetSpec& spec() const { return spec_; }

  /// Evaluates `in.frame_count` frames of joint_count() quaternions. Returns
  /// the number of frames with any joint outside (swing or twist).
  uint32_t Evaluate(const EvalInput& in, const EvalOutput& out) const noexcept;

  const internal::CompiledData& data() const { return *data_; }

 private:
  CompiledLimitSet();
  std::string name_;
  std::vector<std::string> joint_names_;
  LimitSetSpec spec_;
  std::unique_ptr<internal::CompiledData> data_;
};

/// Which instruction set Evaluate uses. The default picks the best the CPU
/// supports at run time (AVX-512, AVX2, SSE4, ...); kScalar forces the
/// portable one-lane-at-a-time path (also chosen when the environment variable
/// JOINTLIMITS_FORCE_SCALAR is set to a non-empty value other than "0").
enum class SimdMode { kBest, kScalar };
void SetSimdMode(SimdMode mode);

/// Caps the instruction set: from then on Evaluate uses the best target that
/// this CPU supports, this binary has and is not above `cap`, one of
/// SimdCapNames() (case-insensitive): "avx512" (or "avx3", Highway's name),
/// "avx2", "sse4", "ssse3", "scalar" (the portable one-lane path), or "best"
/// (no cap). An unknown name is INVALID_ARGUMENT listing the names, and the
/// cap stays as it was. The cap holds under SetSimdMode and ForceSimdTarget,
/// and AvailableSimdTargets() lists only targets at or below it, so a capped
/// process behaves as on a CPU without the targets above. The environment
/// variable JOINTLIMITS_SIMD sets it at start-up (SimdEnvironmentStatus()
/// says whether its value was known). Call it before evaluating, as
/// SetSimdMode.
absl::Status SetSimdCap(absl::string_view cap);
/// The current cap, lowercase, as SimdCapNames() spells it ("best": none).
const char* SimdCap();
/// The names SetSimdCap takes, from no cap down to scalar.
const std::vector<std::string>& SimdCapNames();
/// OK when JOINTLIMITS_SIMD is unset, empty or was applied at start-up;
/// INVALID_ARGUMENT naming the variable and its value when it is unknown
/// (then no cap applies).
absl::Status SimdEnvironmentStatus();

/// Name of the instruction set Evaluate currently uses, e.g. "AVX3", "EMU128".
const char* ActiveSimdTarget();

/// Every instruction set compiled into this binary and supported by this CPU,
/// as Highway target bits, best first; for tests that run each path.
std::vector<int64_t> AvailableSimdTargets();
/// Every instruction set compiled into this binary, whether this CPU has it
/// (and the cap allows it) or not, best first: the same list on every
/// machine, for tests whose names must not depend on it.
std::vector<int64_t> CompiledSimdTargets();
/// Restricts Evaluate to one target from AvailableSimdTargets() (0: undo).
void ForceSimdTarget(int64_t target);
const char* SimdTargetName(int64_t target);

}  // namespace jointlimits

#endif  // JOINTLIMITS_CORE_COMPILED_LIMIT_SET_H_
