// The rules a limit set must satisfy before it is compiled.
#ifndef JOINTLIMITS_CORE_SRC_VALIDATE_H_
#define JOINTLIMITS_CORE_SRC_VALIDATE_H_

#include "absl/status/status.h"
#include "jointlimits/core/limit_spec.h"

namespace jointlimits::internal {

/// INVALID_ARGUMENT naming the joint, the field and the problem, e.g.
/// `joint "l_shoulder": vertex 3: azimuth gap to vertex 4 is 190 deg, must be
/// in (0, 180)`.
absl::Status ValidateJoint(const JointLimitSpec& joint);

/// Non-empty, at most kMaxJointsPerSet joints, unique non-empty names, and
/// every joint valid.
absl::Status ValidateSet(const LimitSetSpec& spec);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_VALIDATE_H_
