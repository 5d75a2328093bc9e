// BVH motion capture files: the hierarchy, and every frame's local joint
// rotations as unit quaternions.
//
/// A BVH file (Biovision Hierarchy) has two sections. HIERARCHY: a tree of
/// ROOT and JOINT blocks, each with an OFFSET (its origin in its parent's
/// frame) and CHANNELS (3 or 6 of Xposition Yposition Zposition Xrotation
/// Yrotation Zrotation, in any order per joint), and End Site blocks that
/// only carry an OFFSET. MOTION: `Frames: N`, `Frame Time: SECONDS`, then N
/// lines of one value per channel, joints in the order the hierarchy lists
/// them, angles in degrees.
///
/// A joint's local rotation (in its parent's frame) is the product of its
/// rotation channels in the order the file lists them: for `Zrotation
/// Yrotation Xrotation`, R = Rz Ry Rx applied to column vectors, i.e. the
/// quaternion qz * qy * qx (Hamilton product). It is composed in double
/// precision and stored as float32 (x, y, z, w). Position channels are kept
/// apart, as float32 (x, y, z) in the file's units.
#ifndef JOINTLIMITS_MOTION_BVH_H_
#define JOINTLIMITS_MOTION_BVH_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace jointlimits::motion {

enum class Channel : uint8_t {
  kXposition,
  kYposition,
  kZposition,
  kXrotation,
  kYrotation,
  kZrotation,
};

/// The channel's name as BVH spells it, e.g. "Zrotation".
absl::string_view ChannelName(Channel channel);

using Vec3d = std::array<double, 3>;

struct BvhJoint {
  std::string name;
  /// Index of the parent in BvhClip::joints; -1 for a ROOT.
  int parent = -1;
  std::vector<int> children;
  /// The joint's origin in its parent's frame (for a root: in the world).
  Vec3d offset{};
  /// Offsets of its End Site blocks (usually none or one).
  std::vector<Vec3d> end_sites;
  /// In the order the file lists them.
  std::vector<Channel> channels;
  /// Index of the joint's first value in a frame's line.
  size_t first_value = 0;
  /// Index among the joints with rotation channels (BvhClip::rotation_joints),
  /// or -1 when the joint has none.
  int rotation_slot = -1;
  /// Index among the joints with position channels, or -1.
  int position_slot = -1;
  /// 1-based line of its ROOT or JOINT keyword.
  int line = 0;
};

/// Caps on what a file may ask for; exceeding one is an error naming it.
struct BvhLimits {
  size_t max_file_bytes = size_t{256} << 20;
  size_t max_joints = 1024;
  size_t max_frames = 1'000'000;
};

struct BvhClip {
  /// The path (or name) the clip was read from, as errors and reports name it.
  std::string source;
  /// Every ROOT and JOINT in file order (a parent always before its children).
  std::vector<BvhJoint> joints;
  /// Joints with rotation channels, in file order: slot -> joint index.
  std::vector<int> rotation_joints;
  /// Joints with position channels, in file order: slot -> joint index.
  std::vector<int> position_joints;
  size_t channel_count = 0;  ///< values per frame
  size_t frame_count = 0;
  double frame_time_s = 0.0;  ///< `Frame Time`, seconds per frame (> 0)
  /// frame_count x rotation_joints.size() x 4 floats, (x, y, z, w): frame f,
  /// slot s at (f * rotation_joints.size() + s) * 4. The layout the core's
  /// EvalInput takes when a limit set lists the same joints in this order.
  std::vector<float> rotations;
  /// frame_count x position_joints.size() x 3 floats, (x, y, z).
  std::vector<float> positions;

  /// Index in `joints` of the joint named `name`, or -1.
  int FindJoint(absl::string_view name) const;
  /// The local rotation (x, y, z, w) of rotation slot `slot` in `frame`.
  std::span<const float, 4> Rotation(size_t frame, size_t slot) const {
    return std::span<const float, 4>(
        rotations.data() + (frame * rotation_joints.size() + slot) * 4, 4);
  }
};

/// Parses the text of a BVH file. `source` names the file in errors, which
/// are INVALID_ARGUMENT `SOURCE:LINE: problem` (truncated files, a Frames
/// count that does not match the data, wrong numbers of values on a line,
/// non-numeric or non-finite values, unknown channel names, duplicate joint
/// names, a missing MOTION section, unbalanced braces) or RESOURCE_EXHAUSTED
/// naming the limit exceeded.
absl::StatusOr<BvhClip> ParseBvh(absl::string_view text,
                                 absl::string_view source,
                                 const BvhLimits& limits = {});

/// Reads and parses a BVH file: NOT_FOUND when it cannot be opened,
/// RESOURCE_EXHAUSTED when it is larger than limits.max_file_bytes (checked
/// before reading it), otherwise as ParseBvh.
absl::StatusOr<BvhClip> ReadBvhFile(const std::string& path,
                                    const BvhLimits& limits = {});

/// The local rotations of the joints named `joints`, in that order, for every
/// frame: frame_count x joints.size() x 4 floats (x, y, z, w), the layout of
/// the core's EvalInput for a limit set listing those joints. A name the clip
/// lacks, or whose joint has no rotation channels, is filled with the
/// identity and listed in `*absent` (when given).
std::vector<float> RotationsForJoints(const BvhClip& clip,
                                      std::span<const std::string> joints,
                                      std::vector<std::string>* absent);

}  // namespace jointlimits::motion

#endif  // JOINTLIMITS_MOTION_BVH_H_
