// BvhClip's look-ups, and the rotations of a clip in a limit set's joint
// order.
#include <string>
#include <vector>

#include "absl/strings/string_view.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::motion {

absl::string_view ChannelName(Channel channel) {
  switch (channel) {
    case Channel::kXposition:
      return "Xposition";
    case Channel::kYposition:
      return "Yposition";
    case Channel::kZposition:
      return "Zposition";
    case Channel::kXrotation:
      return "Xrotation";
    case Channel::kYrotation:
      return "Yrotation";
    case Channel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

int BvhClip::FindJoint(absl::string_view name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<float> RotationsForJoints(const BvhClip& clip,
                                      std::span<const std::string> joints,
                                      std::vector<std::string>* absent) {
  std::vector<int> slots(joints.size(), -1);
  for (size_t j = 0; j < joints.size(); ++j) {
    const int index = clip.FindJoint(joints[j]);
    if (index >= 0) slots[j] = clip.joints[index].rotation_slot;
    if (slots[j] < 0 && absent != nullptr) absent->push_back(joints[j]);
  }
  std::vector<float> out(clip.frame_count * joints.size() * 4);
  for (size_t f = 0; f < clip.frame_count; ++f) {
    float* row = out.data() + f * joints.size() * 4;
    for (size_t j = 0; j < joints.size(); ++j) {
      float* q = row + j * 4;
      if (slots[j] < 0) {
        q[0] = q[1] = q[2] = 0.0f;
        q[3] = 1.0f;
        continue;
      }
      const std::span<const float, 4> r = clip.Rotation(f, slots[j]);
      for (int k = 0; k < 4; ++k) q[k] = r[k];
    }
  }
  return out;
}

}  // namespace jointlimits::motion
