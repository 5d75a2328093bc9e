// The one place where wire messages become core types.
#ifndef JOINTLIMITS_WIRE_CONVERT_H_
#define JOINTLIMITS_WIRE_CONVERT_H_

#include "absl/status/statusor.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/limit_spec.h"
#include "jointlimits/v1/jointlimits.pb.h"

namespace jointlimits::wire {

/// The single wire-order quaternion helper: proto Quat (x, y, z, w) to core
/// WireQuat, same order, scalar last.
WireQuat ToWireQuat(const v1::Quat& q);

/// A JointLimit's frame field: unset means the identity.
WireQuat FrameOrIdentity(bool has_frame, const v1::Quat& frame);

/// Converts a LimitSet to the core's spec, field by field, without validating
/// anything (CompiledLimitSet::Compile does): an unset frame is the identity,
/// an unset swing is unlimited, an unset twist is unlimited.
LimitSetSpec ToLimitSetSpec(const v1::LimitSet& set);

/// The other way, for the tools that make limit sets (fit): the wire message
/// of a spec, field by field; frames always set (both hold (x, y, z, w)),
/// SwingNone and an absent twist left unset.
v1::LimitSet FromLimitSetSpec(const LimitSetSpec& spec);

/// The core's projection for a wire value; INVALID_ARGUMENT naming the field
/// `projection` for a value the enum does not define.
absl::StatusOr<Projection> ToProjection(int projection);

}  // namespace jointlimits::wire

#endif  // JOINTLIMITS_WIRE_CONVERT_H_
