// The speed rule over one batch (speed_rule.cc), run after the kernel.
#ifndef JOINTLIMITS_CORE_SRC_SPEED_RULE_H_
#define JOINTLIMITS_CORE_SRC_SPEED_RULE_H_

#include "compiled_data.h"
#include "jointlimits/core/evaluate.h"

namespace jointlimits::internal {

/// Applies the speed rule (jointlimits/core/speed.h) to the batch `in`,
/// frame by frame in order, and sets in.speed->history to its last frame.
/// `in.speed` must be set and its timestamps valid (CheckFrameTimes).
///
/// Expects the kernel to have written out.status (and the swing and twist
/// excess) for every frame, and, unless `clamp_each_frame`, out.clamped; then
/// only the clamped rotations of joints that are too fast are evaluated again
/// (turned toward the input by the allowed angle, then clamped into the
/// limits). With `clamp_each_frame` (the output aliases the input, so the
/// kernel could not clamp ahead without overwriting inputs still to be
/// checked), every frame is clamped here after its check. Adds
/// kStatusTooFast and writes out.speed_excess_deg_s (all of it) when given.
void ApplySpeedRule(const CompiledData& cd, const EvalInput& in,
                    const EvalOutput& out, bool clamp_each_frame);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_SPEED_RULE_H_
