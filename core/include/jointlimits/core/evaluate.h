// Inputs and outputs of batch evaluation, and the per-quaternion status byte.
#ifndef JOINTLIMITS_CORE_EVALUATE_H_
#define JOINTLIMITS_CORE_EVALUATE_H_

#include <cstddef>
#include <cstdint>

namespace jointlimits {

struct SpeedInput;  // speed.h

/// Status byte, one per (frame, joint).
inline constexpr uint8_t kStatusSwingOutside = 1u << 0;  ///< psi > f(alpha)
inline constexpr uint8_t kStatusTwistOutside = 1u << 1;  ///< t outside range
/// |norm - 1| > kNormTolerance: the input was renormalized before evaluation.
inline constexpr uint8_t kStatusRenormalized = 1u << 2;
/// Non-finite component or norm < kMinNorm: the clamped output is the rest
/// pose P C^-1 and no excess is reported (both 0).
inline constexpr uint8_t kStatusInvalidInput = 1u << 3;
/// The joint turned faster than its max_speed_deg_s since the subject's
/// previous frame (the speed rule, speed.h).
inline constexpr uint8_t kStatusTooFast = 1u << 4;
inline constexpr uint8_t kStatusOutside =
    kStatusSwingOutside | kStatusTwistOutside;

inline constexpr float kNormTolerance = 1e-3f;
inline constexpr float kMinNorm = 1e-6f;

/// How an outside rotation is pulled back to the limit.
enum class Projection : uint8_t {
  /// The paper's step 4: keep the azimuth alpha, set psi = f(alpha); the twist
  /// goes to the end of its range nearest around the circle.
  kRadial = 0,
  /// The swing direction a' moves to the geodesically closest point of the
  /// allowed region; then the twist is clamped as in kRadial.
  kNearest = 1,
};

/// A batch: frame_count x joint_count quaternions, interleaved (x, y, z, w),
/// joints in the limit set's order.
struct EvalInput {
  const float* rotations = nullptr;
  size_t frame_count = 0;
  Projection projection = Projection::kRadial;
  /// The speed rule's timestamps and the subject's history (speed.h);
  /// nullptr: no speed rule (bit 4 stays clear).
  const SpeedInput* speed = nullptr;
};

/// Where results go. `status` is required (frame_count x joint_count bytes);
/// the others are optional (nullptr: not computed). Excess arrays hold
/// frame_count x joint_count floats in degrees (0 when inside); `clamped`
/// holds frame_count x joint_count x 4 floats, (x, y, z, w). `clamped` may
/// alias the input rotations exactly (in-place clamp). `speed_excess_deg_s`
/// holds frame_count x joint_count floats, degrees per second above the
/// joint's max_speed_deg_s (0 when within it, without a verdict, or without
/// the speed rule).
struct EvalOutput {
  uint8_t* status = nullptr;
  float* swing_excess_deg = nullptr;
  float* twist_excess_deg = nullptr;
  float* clamped = nullptr;
  float* speed_excess_deg_s = nullptr;
};

}  // namespace jointlimits

#endif  // JOINTLIMITS_CORE_EVALUATE_H_
