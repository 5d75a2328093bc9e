// Which joints a fit takes, their bone directions and the errors for clips
// that disagree (GatherJointMotion), on clips built in memory.
#include "jointlimits/fit/joint_motion.h"

#include <string>
#include <vector>

#include "fit_test_support.h"
#include "glm/glm.hpp"
#include "gtest/gtest.h"
#include "jointlimits/fit/fit.h"

namespace jointlimits::fit {
namespace {

using testing::MakeClip;
using testing::SetRotation;
namespace ref = ::jointlimits::reference;

const JointMotion* Find(const std::vector<JointMotion>& ms,
                        const std::string& name) {
  for (const JointMotion& m : ms) {
    if (m.joint == name) return &m;
  }
  return nullptr;
}

// root -> hips -> {thigh -> shin (End Site), twist (zero offset, leaf),
// spine -> {l_arm, r_arm} (End Sites)}; every non-root joint turns a
// little in frame 1, `still` never.
motion::BvhClip Body(const std::string& source, double shin_x = 0.0) {
  motion::BvhClip clip =
      MakeClip(source,
               {{"root", -1, {0, 0, 0}},
                {"hips", 0, {0, 100, 0}},
                {"thigh", 1, {10, -5, 0}},
                {"shin", 2, {shin_x, -45, 0}, true, {{0, -40, 0}}},
                {"twist", 2, {0, 0, 0}, true, {{0, 0, 0}}},
                {"spine", 1, {0, 20, 0}},
                {"l_arm", 5, {15, 10, 0}, true, {{30, 0, 0}}},
                {"r_arm", 5, {-15, 10, 0}, true, {{-30, 0, 0}}},
                {"still", 5, {0, 30, 0}, true, {{0, 10, 0}}},
                {"fixed", 5, {0, 0, 5}, false, {}}},
               2);
  for (const char* j :
       {"hips", "thigh", "shin", "twist", "spine", "l_arm", "r_arm"}) {
    SetRotation(&clip, j, 1, ref::FromAxisAngleDeg({1, 0, 0}, 5.0));
  }
  return clip;
}

TEST(JointMotionTest, DefaultSelectionAndReasons) {
  const std::vector<motion::BvhClip> clips = {Body("a.bvh")};
  std::vector<SkippedJoint> skipped;
  auto ms = GatherJointMotion(clips, {}, &skipped);
  ASSERT_TRUE(ms.ok()) << ms.status();
  std::vector<std::string> names;
  for (const JointMotion& m : *ms) names.push_back(m.joint);
  EXPECT_EQ(names, (std::vector<std::string>{"hips", "thigh", "shin", "twist",
                                             "spine", "l_arm", "r_arm"}));
  ASSERT_EQ(skipped.size(), 3u);
  EXPECT_EQ(skipped[0].joint, "root");
  EXPECT_NE(skipped[0].reason.find("a root of a.bvh"), std::string::npos);
  EXPECT_EQ(skipped[1].joint, "still");
  EXPECT_NE(skipped[1].reason.find("does not move"), std::string::npos);
  EXPECT_EQ(skipped[2].joint, "fixed");
  EXPECT_EQ(skipped[2].reason, "no rotation channels");
  const JointMotion* hips = Find(*ms, "hips");
  EXPECT_EQ(hips->parent, "root");
  EXPECT_EQ(hips->rotations.size(), 2u);
  ASSERT_EQ(hips->runs.size(), 1u);
  EXPECT_NEAR(hips->motion_range_rad * 180 / 3.14159265358979, 5.0, 1e-4);
}

TEST(JointMotionTest, BoneDirections) {
  const std::vector<motion::BvhClip> clips = {Body("a.bvh")};
  auto ms = GatherJointMotion(clips, {}, nullptr);
  ASSERT_TRUE(ms.ok()) << ms.status();
  auto bone = [&](const std::string& j) { return Find(*ms, j)->bone; };
  auto source = [&](const std::string& j) { return Find(*ms, j)->bone_source; };
  // One child: its offset.
  EXPECT_EQ(source("shin"), BoneSource::kChild);  // the End Site
  EXPECT_NEAR(bone("shin").y, -1.0, 1e-12);
  // Two children, thigh has shin and the zero-offset twist: only shin
  // counts.
  EXPECT_EQ(source("thigh"), BoneSource::kChild);
  EXPECT_NEAR(bone("thigh").y, -1.0, 1e-12);
  // Several: the sum of their offsets (spine: the arms cancel sideways and
  // add up with "still").
  EXPECT_EQ(source("spine"), BoneSource::kChildren);
  const glm::dvec3 sum = glm::normalize(glm::dvec3(0, 10 + 10 + 30, 5));
  EXPECT_NEAR(glm::length(bone("spine") - sum), 0.0, 1e-12);
  // A zero offset and a zero End Site: the parent's bone continues.
  EXPECT_EQ(source("twist"), BoneSource::kParent);
  EXPECT_NEAR(glm::length(bone("twist") - bone("thigh")), 0.0, 1e-12);
}

TEST(JointMotionTest, ClipsOfDifferentPeopleShareOneBone) {
  // The shin's bone leans 5 degrees in the second clip.
  const double lean = 40 * std::tan(5 * 3.14159265358979 / 180);
  motion::BvhClip a = Body("a.bvh"), b = Body("b.bvh");
  b.joints[b.FindJoint("shin")].end_sites[0] = {lean, -40, 0};
  const std::vector<motion::BvhClip> clips = {a, b};
  auto ms = GatherJointMotion(clips, {}, nullptr);
  ASSERT_TRUE(ms.ok()) << ms.status();
  const JointMotion* shin = Find(*ms, "shin");
  EXPECT_NEAR(shin->bone_spread_rad * 180 / 3.14159265358979, 2.5, 1e-6);
  EXPECT_EQ(shin->rotations.size(), 4u);
  ASSERT_EQ(shin->runs.size(), 2u);
  EXPECT_EQ(shin->runs[1].clip, 1u);
  EXPECT_EQ(shin->runs[1].first, 2u);
}

TEST(JointMotionTest, AJointAbsentFromAClipAddsNoSamples) {
  motion::BvhClip small =
      MakeClip("small.bvh",
               {{"root", -1, {0, 0, 0}},
                {"hips", 0, {0, 100, 0}},
                {"spine", 1, {0, 20, 0}, true, {{0, 10, 0}}}},
               3);
  SetRotation(&small, "spine", 2, ref::FromAxisAngleDeg({0, 0, 1}, 9.0));
  const std::vector<motion::BvhClip> clips = {Body("a.bvh"), small};
  auto ms = GatherJointMotion(clips, {}, nullptr);
  ASSERT_TRUE(ms.ok()) << ms.status();
  EXPECT_EQ(Find(*ms, "spine")->rotations.size(), 5u);
  EXPECT_EQ(Find(*ms, "thigh")->rotations.size(), 2u);
}

TEST(JointMotionTest, ARootInOneClipIsSkippedThoughAChildInAnother) {
  // Like the shared clips: 002_* have RL_BoneRoot above CC_Base_Hip,
  // 006_* start at CC_Base_Hip.
  motion::BvhClip with_root =
      MakeClip("002.bvh",
               {{"RL_BoneRoot", -1, {0, 0, 0}},
                {"Hip", 0, {0, 0, 100}},
                {"Waist", 1, {0, 10, 0}, true, {{0, 10, 0}}}},
               2);
  motion::BvhClip without = MakeClip(
      "006.bvh",
      {{"Hip", -1, {0, 0, 100}}, {"Waist", 0, {0, 10, 0}, true, {{0, 10, 0}}}},
      2);
  for (motion::BvhClip* c : {&with_root, &without}) {
    SetRotation(c, "Hip", 1, ref::FromAxisAngleDeg({0, 1, 0}, 30.0));
    SetRotation(c, "Waist", 1, ref::FromAxisAngleDeg({0, 1, 0}, 10.0));
  }
  const std::vector<motion::BvhClip> clips = {with_root, without};
  std::vector<SkippedJoint> skipped;
  auto ms = GatherJointMotion(clips, {}, &skipped);
  ASSERT_TRUE(ms.ok()) << ms.status();
  ASSERT_EQ(ms->size(), 1u);
  EXPECT_EQ((*ms)[0].joint, "Waist");
  ASSERT_EQ(skipped.size(), 2u);
  EXPECT_EQ(skipped[1].joint, "Hip");
  EXPECT_NE(skipped[1].reason.find("a root of 006.bvh"), std::string::npos);
  // Asked for by name, Hip's parents differ: an error naming both.
  auto hip = GatherJointMotion(clips, std::vector<std::string>{"Hip"}, nullptr);
  EXPECT_EQ(hip.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(hip.status().message(),
            "joint \"Hip\": its parent is \"RL_BoneRoot\" in 002.bvh but none "
            "(a root) in 006.bvh (its local rotations mean different things; "
            "fit those clips apart)");
}

TEST(JointMotionTest, SelectedJointsAndErrors) {
  const std::vector<motion::BvhClip> clips = {Body("a.bvh")};
  const std::vector<std::string> pick = {"r_arm", "still", "hips"};
  auto ms = GatherJointMotion(clips, pick, nullptr);
  ASSERT_TRUE(ms.ok()) << ms.status();
  ASSERT_EQ(ms->size(), 3u);
  EXPECT_EQ((*ms)[0].joint, "r_arm");
  EXPECT_EQ((*ms)[1].joint, "still");  // named: fitted though it is still
  auto error = [&](std::vector<std::string> names) {
    return std::string(
        GatherJointMotion(clips, names, nullptr).status().message());
  };
  EXPECT_EQ(error({"nope"}), "joint \"nope\" is in none of the clips");
  EXPECT_EQ(error({"fixed"}),
            "joint \"fixed\" has no rotation channels in any clip");
  EXPECT_EQ(error({"hips", "hips"}), "joint \"hips\" is selected twice");
  // A parent that differs between clips, in the default selection too.
  motion::BvhClip moved = Body("b.bvh");
  moved.joints[moved.FindJoint("r_arm")].parent = moved.FindJoint("hips");
  const std::vector<motion::BvhClip> two = {Body("a.bvh"), moved};
  auto bad = GatherJointMotion(two, {}, nullptr);
  EXPECT_EQ(bad.status().message(),
            "joint \"r_arm\": its parent is \"spine\" in a.bvh but \"hips\" in "
            "b.bvh (its local rotations mean different things; fit those "
            "clips apart)");
  // A non-finite rotation (a clip not from the reader).
  motion::BvhClip nan = Body("nan.bvh");
  SetRotation(&nan, "thigh", 1, ref::Quat{NAN, 0, 0, 1});
  const std::vector<motion::BvhClip> with_nan = {nan};
  EXPECT_EQ(GatherJointMotion(with_nan, {}, nullptr).status().message(),
            "nan.bvh: joint \"thigh\", frame 1: the rotation is not finite or "
            "has no length");
}

TEST(JointMotionTest, FitOptionsAreChecked) {
  const std::vector<motion::BvhClip> clips = {Body("a.bvh")};
  FitOptions o;
  o.vertices = 2;
  EXPECT_EQ(FitLimitSet(clips, o).status().message(),
            "vertices is 2, must be in [3, 1024]");
  o = {};
  o.coverage = 0;
  EXPECT_EQ(FitLimitSet(clips, o).status().message(),
            "coverage is 0, must be in (0, 1]");
  o = {};
  o.margin_deg = -1;
  EXPECT_EQ(FitLimitSet(clips, o).status().message(),
            "margin_deg is -1, must be in [0, 90)");
  EXPECT_EQ(FitLimitSet({}, FitOptions{}).status().message(),
            "no clips to fit");
}

}  // namespace
}  // namespace jointlimits::fit
