// The speed rule: how fast each joint of one subject turns from frame to
// frame, against the joint's max_speed_deg_s.
//
/// The speed of joint j at frame f is the angle of the rotation from the
/// subject's previous result rotation q_p of j (the clamped rotation when the
/// batch clamps, else the input) to this frame's input q_f,
/// theta = 2 acos(|<q_p, q_f>|) for unit quaternions, divided by the time
/// between the two frames. It is too fast when theta > max_speed_deg_s * dt.
/// There is no verdict for a subject's first frame, for a frame more than
/// max_gap_us after the one before, or when either rotation is invalid input
/// (kStatusInvalidInput). With a clamp, a joint that is too fast is turned
/// from q_p toward q_f by the largest allowed angle, theta_max =
/// max_speed_deg_s * dt, along the shortest arc (slerp), and that rotation is
/// then clamped into the joint's swing and twist limits.
///
/// How it is computed (speed_filter.cc, speed_rule.cc): with
/// w = |q_p|^2 |q_f|^2 - <q_p, q_f>^2 = sum_{i<k} (p_i f_k - p_k f_i)^2
/// (Lagrange's identity, which keeps its precision for small turns, where
/// 1 - <q_p, q_f>^2 cancels), a turn exceeds theta_max iff
/// w > sin^2(theta_max / 2) |q_p|^2 |q_f|^2. A SIMD filter in float32 first
/// passes every turn that may: |q_f -+ q_p|^2 >= |q_p| |q_f|
/// sin^2(theta / 2) on both sides, and the sum of squared differences keeps
/// its precision for small turns too; its threshold allows for the norms
/// (within 1e-3 of unit) and its rounding. It takes a batch's joints a SIMD
/// group at a time through the frames, each frame's group of joints kept
/// in registers for the next; sin^2(theta_max / 2) per joint is computed
/// once per distinct frame gap and set, not per quaternion. The few joints
/// that pass (and any input not within 1e-3 of unit length) are decided in
/// double precision, and only for those too fast are the angle,
/// 2 atan2(sqrt(w), |<q_p, q_f>|), and the turned rotation,
/// (sin(theta_max/2) n, cos(theta_max/2)) q_p with n the axis of
/// q_f q_p^-1, computed. No trigonometric call per quaternion.
///
/// With a clamp, the previous rotation is the clamped result: a joint held
/// outside its swing or twist limits reads, every frame, as turning from its
/// clamped rotation to the input, and is too fast while that distance
/// exceeds theta_max.
#ifndef JOINTLIMITS_CORE_SPEED_H_
#define JOINTLIMITS_CORE_SPEED_H_

#include <cstddef>
#include <cstdint>

#include "absl/status/status.h"

namespace jointlimits {

/// One subject's history, in memory its owner provides and keeps between
/// batches: the result rotation of each joint at the subject's last frame,
/// and that frame's time.
struct SpeedHistory {
  /// joint_count x 4 floats (x, y, z, w), any norm: the last frame's result
  /// rotation of each joint (clamped when that batch clamped, else its input).
  float* rotations = nullptr;
  /// joint_count bytes: that frame's status bytes (the rule reads
  /// kStatusInvalidInput and kStatusRenormalized of them).
  uint8_t* status = nullptr;
  /// The last frame's time, microseconds; meaningful when has_frame.
  int64_t time_us = 0;
  /// False until the subject's first frame (then the next frame has no
  /// verdict).
  bool has_frame = false;
};

/// The speed rule's inputs for one batch (EvalInput::speed).
struct SpeedInput {
  /// frame_count timestamps, microseconds, strictly increasing and after
  /// history->time_us (CheckFrameTimes says whether they are).
  const int64_t* frame_time_us = nullptr;
  /// Read for the first frame, then set to the batch's last frame. Required.
  SpeedHistory* history = nullptr;
  /// A frame more than this after the one before gets no verdict.
  int64_t max_gap_us = 250000;
};

/// OK when `count` timestamps `t` fit a batch of `frame_count` frames: one
/// per frame, each later than the one before, the first later than
/// `history`'s last frame (when it has one). Otherwise INVALID_ARGUMENT
/// naming the field and the frame, e.g. `frame_time_us: frame 3 (1000 us) is
/// not after frame 2 (1000 us); timestamps must increase`.
absl::Status CheckFrameTimes(const int64_t* t, size_t count, size_t frame_count,
                             const SpeedHistory* history);

}  // namespace jointlimits

#endif  // JOINTLIMITS_CORE_SPEED_H_
