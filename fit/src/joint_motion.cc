// GatherJointMotion: joints matched across clips by name, their samples and
// bone directions (fit/joint_motion.h).
#include "jointlimits/fit/joint_motion.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "glm/glm.hpp"
#include "jointlimits/motion/quat.h"

namespace jointlimits::fit {
namespace {

using motion::BvhClip;
using motion::BvhJoint;

struct Bone {
  glm::dvec3 direction{0.0, 0.0, 1.0};
  BoneSource source = BoneSource::kNone;
};

glm::dvec3 ToVec(const motion::Vec3d& v) { return {v[0], v[1], v[2]}; }

/// Every joint's bone direction in one clip. An OFFSET counts as zero when
/// shorter than 1e-4 of the clip's longest (share and twist bones sit at
/// their parent's origin, give or take export noise).
std::vector<Bone> BoneDirections(const BvhClip& clip) {
  double scale = 0.0;
  for (const BvhJoint& j : clip.joints) {
    scale = std::max(scale, glm::length(ToVec(j.offset)));
    for (const motion::Vec3d& e : j.end_sites) {
      scale = std::max(scale, glm::length(ToVec(e)));
    }
  }
  const double zero = 1e-4 * scale;
  std::vector<Bone> bones(clip.joints.size());
  for (size_t i = 0; i < clip.joints.size(); ++i) {
    const BvhJoint& j = clip.joints[i];
    glm::dvec3 sum(0.0);
    int count = 0;
    auto add = [&](const glm::dvec3& v) {
      if (glm::length(v) > zero) {
        sum += v;
        ++count;
      }
    };
    for (int c : j.children) add(ToVec(clip.joints[c].offset));
    for (const motion::Vec3d& e : j.end_sites) add(ToVec(e));
    if (count > 0 && glm::length(sum) > zero) {
      bones[i] = {glm::normalize(sum),
                  count == 1 ? BoneSource::kChild : BoneSource::kChildren};
    } else if (j.parent >= 0) {
      // Parents come first in file order: already computed.
      bones[i] = {bones[j.parent].direction, BoneSource::kParent};
    }
  }
  return bones;
}

std::string ParentName(const BvhClip& clip, int joint) {
  const int p = clip.joints[joint].parent;
  return p < 0 ? std::string() : clip.joints[p].name;
}

std::string Describe(const std::string& parent) {
  return parent.empty() ? std::string("none (a root)")
                        : absl::StrCat("\"", parent, "\"");
}

}  // namespace

const char* BoneSourceName(BoneSource source) {
  switch (source) {
    case BoneSource::kChild:
      return "child";
    case BoneSource::kChildren:
      return "children";
    case BoneSource::kParent:
      return "parent";
    case BoneSource::kNone:
      return "none";
  }
  return "?";
}

absl::StatusOr<std::vector<JointMotion>> GatherJointMotion(
    std::span<const BvhClip> clips, std::span<const std::string> selected,
    std::vector<SkippedJoint>* skipped) {
  // Every name in order of first appearance.
  std::vector<std::string> names;
  absl::flat_hash_set<std::string> seen;
  absl::flat_hash_set<std::string> roots;
  absl::flat_hash_map<std::string, size_t> root_clip;
  for (size_t c = 0; c < clips.size(); ++c) {
    for (const BvhJoint& j : clips[c].joints) {
      if (seen.insert(j.name).second) names.push_back(j.name);
      if (j.parent < 0 && roots.insert(j.name).second) root_clip[j.name] = c;
    }
  }
  std::vector<std::vector<Bone>> bones;
  for (const BvhClip& clip : clips) bones.push_back(BoneDirections(clip));

  auto gather = [&](const std::string& name) -> absl::StatusOr<JointMotion> {
    JointMotion m;
    m.joint = name;
    bool first = true;
    size_t parent_clip = 0;
    glm::dvec3 bone_sum(0.0);
    std::vector<glm::dvec3> clip_bones;
    for (size_t c = 0; c < clips.size(); ++c) {
      const BvhClip& clip = clips[c];
      const int index = clip.FindJoint(name);
      if (index < 0) continue;
      const std::string parent = ParentName(clip, index);
      if (first) {
        m.parent = parent;
        parent_clip = c;
        first = false;
      } else if (parent != m.parent) {
        return absl::InvalidArgumentError(absl::StrCat(
            "joint \"", name, "\": its parent is ", Describe(m.parent), " in ",
            clips[parent_clip].source, " but ", Describe(parent), " in ",
            clip.source,
            " (its local rotations mean different things; fit those clips "
            "apart)"));
      }
      const int slot = clip.joints[index].rotation_slot;
      if (slot < 0) continue;
      const Bone& bone = bones[c][index];
      if (m.runs.empty()) m.bone_source = bone.source;
      bone_sum += bone.direction;
      clip_bones.push_back(bone.direction);
      ClipRun run{c, m.rotations.size(), clip.frame_count, clip.frame_time_s};
      m.runs.push_back(run);
      for (size_t f = 0; f < clip.frame_count; ++f) {
        const std::span<const float, 4> q = clip.Rotation(f, slot);
        const glm::dquat r =
            motion::FromXyzw(static_cast<double>(q[0]), q[1], q[2], q[3]);
        const double norm = glm::length(r);
        if (!std::isfinite(norm) || norm < 1e-6) {
          return absl::InvalidArgumentError(
              absl::StrCat(clip.source, ": joint \"", name, "\", frame ", f,
                           ": the rotation is not finite or has no length"));
        }
        m.rotations.push_back(r / norm);
        m.motion_range_rad = std::max(
            m.motion_range_rad,
            motion::RotationAngle(m.rotations[run.first], m.rotations.back()));
      }
    }
    if (!clip_bones.empty()) {
      m.bone = glm::length(bone_sum) > 1e-9 ? glm::normalize(bone_sum)
                                            : clip_bones.front();
      for (const glm::dvec3& b : clip_bones) {
        m.bone_spread_rad =
            std::max(m.bone_spread_rad, motion::AngleBetween(b, m.bone));
      }
    }
    return m;
  };

  std::vector<JointMotion> out;
  if (!selected.empty()) {
    absl::flat_hash_set<std::string> taken;
    for (const std::string& name : selected) {
      if (!taken.insert(name).second) {
        return absl::InvalidArgumentError(
            absl::StrCat("joint \"", name, "\" is selected twice"));
      }
      if (!seen.contains(name)) {
        return absl::InvalidArgumentError(
            absl::StrCat("joint \"", name, "\" is in none of the clips"));
      }
      absl::StatusOr<JointMotion> m = gather(name);
      if (!m.ok()) return m.status();
      if (m->runs.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "joint \"", name, "\" has no rotation channels in any clip"));
      }
      out.push_back(*std::move(m));
    }
    return out;
  }
  for (const std::string& name : names) {
    auto skip = [&](std::string reason) {
      if (skipped != nullptr) skipped->push_back({name, std::move(reason)});
    };
    if (roots.contains(name)) {
      skip(absl::StrCat("a root of ", clips[root_clip[name]].source,
                        " (its rotation is the body's orientation in the "
                        "world, not a joint's)"));
      continue;
    }
    absl::StatusOr<JointMotion> m = gather(name);
    if (!m.ok()) return m.status();
    if (m->runs.empty()) {
      skip("no rotation channels");
      continue;
    }
    if (m->motion_range_rad * motion::kDegPerRad <= kStillDeg) {
      skip(absl::StrCat("does not move (every sample within ", kStillDeg,
                        " degrees of its clip's first)"));
      continue;
    }
    out.push_back(*std::move(m));
  }
  return out;
}

}  // namespace jointlimits::fit
