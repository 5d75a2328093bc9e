#include "fit_test_support.h"

#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/reference/reference.h"

namespace jointlimits::fit::testing {

motion::BvhClip MakeClip(const std::string& source,
                         const std::vector<JointDef>& joints, size_t frames,
                         double frame_time_s) {
  motion::BvhClip clip;
  clip.source = source;
  clip.frame_count = frames;
  clip.frame_time_s = frame_time_s;
  for (size_t i = 0; i < joints.size(); ++i) {
    const JointDef& d = joints[i];
    motion::BvhJoint j;
    j.name = d.name;
    j.parent = d.parent;
    j.offset = d.offset;
    j.end_sites = d.end_sites;
    j.first_value = clip.channel_count;
    if (d.parent < 0) {
      j.channels = {motion::Channel::kXposition, motion::Channel::kYposition,
                    motion::Channel::kZposition};
      j.position_slot = static_cast<int>(clip.position_joints.size());
      clip.position_joints.push_back(static_cast<int>(i));
    }
    if (d.rotates) {
      j.channels.insert(j.channels.end(), {motion::Channel::kZrotation,
                                           motion::Channel::kYrotation,
                                           motion::Channel::kXrotation});
      j.rotation_slot = static_cast<int>(clip.rotation_joints.size());
      clip.rotation_joints.push_back(static_cast<int>(i));
    } else if (d.parent >= 0) {
      j.channels = {motion::Channel::kXposition, motion::Channel::kYposition,
                    motion::Channel::kZposition};
      j.position_slot = static_cast<int>(clip.position_joints.size());
      clip.position_joints.push_back(static_cast<int>(i));
    }
    clip.channel_count += j.channels.size();
    if (d.parent >= 0) clip.joints[d.parent].children.push_back(i);
    clip.joints.push_back(j);
  }
  clip.rotations.assign(frames * clip.rotation_joints.size() * 4, 0.0f);
  for (size_t k = 3; k < clip.rotations.size(); k += 4) clip.rotations[k] = 1;
  clip.positions.assign(frames * clip.position_joints.size() * 3, 0.0f);
  return clip;
}

void SetRotation(motion::BvhClip* clip, const std::string& joint, size_t frame,
                 const ref::Quat& q) {
  const int index = clip->FindJoint(joint);
  ASSERT_GE(index, 0) << joint;
  const int slot = clip->joints[index].rotation_slot;
  ASSERT_GE(slot, 0) << joint;
  float* out = clip->rotations.data() +
               (frame * clip->rotation_joints.size() + slot) * 4;
  out[0] = static_cast<float>(q.x);
  out[1] = static_cast<float>(q.y);
  out[2] = static_cast<float>(q.z);
  out[3] = static_cast<float>(q.w);
}

motion::BvhClip ArmClip(const std::string& source, const ref::Vec3& bone,
                        const std::vector<ref::Quat>& arm_rotations) {
  const ref::Vec3 b = 30.0 * ref::Normalized(bone);
  motion::BvhClip clip =
      MakeClip(source,
               {{"root", -1, {0, 100, 0}},
                {"shoulder", 0, {10, 40, 0}},
                {"arm", 1, {15, 0, 0}},
                {"hand", 2, {b.x, b.y, b.z}, true, {{0, 8, 0}}}},
               arm_rotations.size());
  for (size_t f = 0; f < arm_rotations.size(); ++f) {
    SetRotation(&clip, "arm", f, arm_rotations[f]);
  }
  return clip;
}

std::vector<ref::Quat> SampleInside(const JointLimitSpec& limit, size_t count,
                                    double band_deg, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double max_polar = 0.0;
  if (const auto* p = std::get_if<SwingPolygon>(&limit.swing)) {
    for (const KeyOrientation& v : p->vertices) {
      max_polar = std::max(max_polar, v.polar_deg);
    }
  }
  const TwistRange twist = limit.twist.value_or(TwistRange{});
  std::vector<ref::Quat> out;
  out.reserve(count);
  while (out.size() < count) {
    double psi = 0, alpha = 0;
    if (out.size() % 2 == 0) {
      // Uniform over the region: uniform on the cap, rejected outside.
      const double c =
          1.0 - unit(rng) * (1.0 - std::cos(max_polar * ref::kRadPerDeg));
      psi = std::acos(c) * ref::kDegPerRad;
      alpha = 360.0 * unit(rng) - 180.0;
      if (psi > ref::BoundaryPolarDeg(limit.swing, alpha)) continue;
    } else {
      alpha = 360.0 * unit(rng) - 180.0;
      psi = ref::BoundaryPolarDeg(limit.swing, alpha) - band_deg * unit(rng);
    }
    double t = 0;
    switch (out.size() % 4) {
      case 0:
      case 1:
        t = twist.min_deg + (twist.max_deg - twist.min_deg) * unit(rng);
        break;
      case 2:
        t = twist.min_deg + band_deg * unit(rng);
        break;
      default:
        t = twist.max_deg - band_deg * unit(rng);
        break;
    }
    const ref::Quat q_c = ref::Multiply(ref::SwingFromPolar(psi, alpha),
                                        ref::FromAxisAngleDeg({0, 0, 1}, t));
    out.push_back(ref::JointRotation(limit, q_c));
  }
  return out;
}

std::vector<uint8_t> Statuses(const LimitSetSpec& set, const std::string& joint,
                              const std::vector<ref::Quat>& rotations) {
  auto compiled = CompiledLimitSet::Compile(set);
  EXPECT_TRUE(compiled.ok()) << compiled.status();
  if (!compiled.ok()) return {};
  const size_t jc = set.joints.size();
  size_t column = jc;
  for (size_t j = 0; j < jc; ++j) {
    if (set.joints[j].joint == joint) column = j;
  }
  EXPECT_LT(column, jc) << joint;
  std::vector<float> in(rotations.size() * jc * 4, 0.0f);
  for (size_t f = 0; f < rotations.size(); ++f) {
    for (size_t j = 0; j < jc; ++j) in[(f * jc + j) * 4 + 3] = 1.0f;
    float* q = in.data() + (f * jc + column) * 4;
    q[0] = static_cast<float>(rotations[f].x);
    q[1] = static_cast<float>(rotations[f].y);
    q[2] = static_cast<float>(rotations[f].z);
    q[3] = static_cast<float>(rotations[f].w);
  }
  std::vector<uint8_t> status(rotations.size() * jc);
  EvalInput input;
  input.rotations = in.data();
  input.frame_count = rotations.size();
  EvalOutput output;
  output.status = status.data();
  (*compiled)->Evaluate(input, output);
  std::vector<uint8_t> out;
  for (size_t f = 0; f < rotations.size(); ++f) {
    out.push_back(status[f * jc + column]);
  }
  return out;
}

std::vector<uint8_t> ClipStatuses(const LimitSetSpec& set,
                                  const motion::BvhClip& clip) {
  auto compiled = CompiledLimitSet::Compile(set);
  EXPECT_TRUE(compiled.ok()) << compiled.status();
  if (!compiled.ok()) return {};
  const std::vector<float> rotations =
      motion::RotationsForJoints(clip, (*compiled)->joint_names(), nullptr);
  std::vector<uint8_t> status(clip.frame_count * set.joints.size());
  EvalInput input;
  input.rotations = rotations.data();
  input.frame_count = clip.frame_count;
  EvalOutput output;
  output.status = status.data();
  (*compiled)->Evaluate(input, output);
  return status;
}

motion::BvhClip SliceClip(const motion::BvhClip& clip, size_t first,
                          size_t count) {
  motion::BvhClip out = clip;
  out.source = absl::StrCat(clip.source, "[", first, ":", first + count, "]");
  out.frame_count = count;
  const size_t r = clip.rotation_joints.size() * 4;
  const size_t p = clip.position_joints.size() * 3;
  out.rotations.assign(clip.rotations.begin() + first * r,
                       clip.rotations.begin() + (first + count) * r);
  out.positions.assign(clip.positions.begin() + first * p,
                       clip.positions.begin() + (first + count) * p);
  return out;
}

std::string MocapPath(const std::string& file) {
  return absl::StrCat(JOINTLIMITS_TEST_SOURCE_DIR, "/data/mocap/", file);
}

}  // namespace jointlimits::fit::testing
