// The motion of each joint across clips, matched by name: which joints a fit
// takes, their samples in clip and frame order, and their bone directions.
#ifndef JOINTLIMITS_FIT_JOINT_MOTION_H_
#define JOINTLIMITS_FIT_JOINT_MOTION_H_

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "glm/gtc/quaternion.hpp"
#include "glm/vec3.hpp"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::fit {

/// How a joint's bone direction (the +z of its child frame) was found, in
/// its own frame (at the zero pose the same axes as its parent's):
enum class BoneSource {
  kChild,     ///< the OFFSET of its one child joint or End Site
  kChildren,  ///< the sum of its children's non-zero OFFSETs
  kParent,    ///< no child with a non-zero offset (a leaf, a twist or share
              ///< bone): it continues its parent's bone direction
  kNone,      ///< a root without one: its +z
};
const char* BoneSourceName(BoneSource source);

/// One clip's stretch of a joint's samples: frames 0..count-1 of clip
/// `clip` are samples [first, first + count).
struct ClipRun {
  size_t clip = 0;
  size_t first = 0;
  size_t count = 0;
  double frame_time_s = 0.0;
};

struct JointMotion {
  std::string joint;
  std::string parent;  ///< "" for a root
  /// Local rotations (in the parent's frame), every clip's frames in order.
  std::vector<glm::dquat> rotations;
  std::vector<ClipRun> runs;
  /// The unit bone direction in the joint's frame: the mean of the clips'
  /// (each normalized, one vote per clip), so that every clip is evaluated
  /// about one axis; `bone_spread_rad` is the largest angle between a
  /// clip's direction and it (clips of different people differ slightly).
  glm::dvec3 bone{0.0, 0.0, 1.0};
  BoneSource bone_source = BoneSource::kNone;
  double bone_spread_rad = 0.0;
  /// The largest rotation angle between a sample and the first sample of
  /// its clip (radians).
  double motion_range_rad = 0.0;
};

struct SkippedJoint {
  std::string joint;
  std::string reason;
};

/// A joint moves when a sample differs from its clip's first by more than
/// this.
inline constexpr double kStillDeg = 0.05;

/// The joints to fit and their motion. With `selected` empty, every joint
/// with rotation channels that moves and is not a root of any clip, in
/// order of first appearance (first clip's file order, then joints new in
/// later clips); the others go to `skipped` with the reason. With names,
/// exactly those, in that order: INVALID_ARGUMENT for a name no clip has
/// with rotation channels. A selected joint whose parent differs between
/// clips is INVALID_ARGUMENT naming the joint, both parents and both clips.
absl::StatusOr<std::vector<JointMotion>> GatherJointMotion(
    std::span<const motion::BvhClip> clips,
    std::span<const std::string> selected, std::vector<SkippedJoint>* skipped);

}  // namespace jointlimits::fit

#endif  // JOINTLIMITS_FIT_JOINT_MOTION_H_
