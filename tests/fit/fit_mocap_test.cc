// Fits of the real clips in data/mocap/ (CMU database, subjects 2 and 6, on
// a game rig): every training sample inside by the core, polygons well below
// the cone on hips, knees, shoulders and elbows, held-out clips of the same
// subject and motion mostly inside, and the same answer every time.
#include <string>
#include <vector>

#include "fit_test_support.h"
#include "gtest/gtest.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/fit/fit.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::fit {
namespace {

using testing::ClipStatuses;
using testing::MocapPath;
using testing::SliceClip;

const std::vector<std::string> kKeyJoints = {
    "CC_Base_L_Thigh",   "CC_Base_R_Thigh",    "CC_Base_L_Calf",
    "CC_Base_R_Calf",    "CC_Base_L_Upperarm", "CC_Base_R_Upperarm",
    "CC_Base_L_Forearm", "CC_Base_R_Forearm"};

motion::BvhClip Read(const std::string& file) {
  absl::StatusOr<motion::BvhClip> clip = motion::ReadBvhFile(MocapPath(file));
  EXPECT_TRUE(clip.ok()) << clip.status();
  return clip.ok() ? *std::move(clip) : motion::BvhClip{};
}

const JointFitReport* Report(const FitResult& fit, const std::string& joint) {
  for (const JointFitReport& j : fit.report.joints) {
    if (j.joint == joint) return &j;
  }
  return nullptr;
}

struct Held {
  double all = 0.0;  // (frame, joint) pairs inside, over all fitted joints
  std::vector<double> key;  // per key joint, frames inside
};

Held Inside(const FitResult& fit, const motion::BvhClip& clip) {
  const std::vector<uint8_t> status = ClipStatuses(fit.limit_set, clip);
  const size_t jc = fit.limit_set.joints.size();
  Held h;
  size_t inside = 0;
  for (uint8_t s : status) inside += (s & kStatusOutside) == 0;
  h.all = static_cast<double>(inside) / status.size();
  for (const std::string& name : kKeyJoints) {
    size_t j = 0;
    while (j < jc && fit.limit_set.joints[j].joint != name) ++j;
    EXPECT_LT(j, jc) << name;
    size_t in = 0;
    for (size_t f = 0; f < clip.frame_count; ++f) {
      in += (status[f * jc + j] & kStatusOutside) == 0;
    }
    h.key.push_back(static_cast<double>(in) / clip.frame_count);
  }
  return h;
}

FitResult Fit(const std::vector<motion::BvhClip>& clips,
              const FitOptions& options = {}) {
  absl::StatusOr<FitResult> fit = FitLimitSet(clips, options);
  EXPECT_TRUE(fit.ok()) << fit.status();
  return fit.ok() ? *std::move(fit) : FitResult{};
}

TEST(FitMocapTest, WalkClipsEveryTrainingSampleInsideAndBelowTheCone) {
  const std::vector<motion::BvhClip> clips = {Read("002_01.bvh"),
                                              Read("002_02.bvh")};
  const FitResult fit = Fit(clips);
  EXPECT_GT(fit.limit_set.joints.size(), 40u);
  ASSERT_FALSE(fit.report.skipped.empty());
  EXPECT_EQ(fit.report.skipped[0].joint, "RL_BoneRoot");
  for (const motion::BvhClip& clip : clips) {
    const std::vector<uint8_t> status = ClipStatuses(fit.limit_set, clip);
    size_t outside = 0;
    for (uint8_t s : status) outside += (s & kStatusOutside) != 0;
    EXPECT_EQ(outside, 0u) << clip.source;
  }
  for (const JointFitReport& j : fit.report.joints) {
    EXPECT_EQ(j.inside_fraction, 1.0) << j.joint;
    EXPECT_EQ(j.samples, 171u + 148u) << j.joint;
  }
  // Not round: well below the cone (0.16 to 0.54 measured with the default
  // 5-degree margin).
  for (const std::string& name : kKeyJoints) {
    const JointFitReport* j = Report(fit, name);
    ASSERT_NE(j, nullptr) << name;
    EXPECT_LT(j->polygon_area_sr, 0.6 * j->cone_area_sr) << name;
    EXPECT_EQ(j->vertices, 12) << name;
    EXPECT_EQ(j->bone_source, BoneSource::kChild) << name;
  }
}

// Fitted on one clip, another of the same subject and motion: 95.5 % of
// the walk's (frame, joint) pairs inside and 99.5 % of the dribble's when
// measured; every key joint at least 75 %.
TEST(FitMocapTest, HeldOutClipsOfTheSameSubjectAndMotionMostlyInside) {
  const Held walk = Inside(Fit({Read("002_01.bvh")}), Read("002_02.bvh"));
  EXPECT_GE(walk.all, 0.93);
  const Held dribble = Inside(Fit({Read("006_02.bvh")}), Read("006_03.bvh"));
  EXPECT_GE(dribble.all, 0.97);
  for (size_t k = 0; k < kKeyJoints.size(); ++k) {
    EXPECT_GE(walk.key[k], 0.7) << kKeyJoints[k];
    EXPECT_GE(dribble.key[k], 0.85) << kKeyJoints[k];
  }
}

// A clip fitted on its first two thirds keeps the last third inside (99.9 %
// of the pairs measured).
TEST(FitMocapTest, AClipFittedOnPartOfItselfKeepsTheRestInside) {
  const motion::BvhClip walk = Read("006_01.bvh");
  const size_t cut = walk.frame_count * 2 / 3;
  const Held rest = Inside(Fit({SliceClip(walk, 0, cut)}),
                           SliceClip(walk, cut, walk.frame_count - cut));
  EXPECT_GE(rest.all, 0.98);
  for (size_t k = 0; k < kKeyJoints.size(); ++k) {
    EXPECT_GE(rest.key[k], 0.9) << kKeyJoints[k];
  }
}

// 002_* carry RL_BoneRoot above CC_Base_Hip, 006_* start at CC_Base_Hip:
// they fit together, CC_Base_Hip left out as a root of 006_01.
TEST(FitMocapTest, ClipsWithAndWithoutTheExtraRootFitTogether) {
  const FitResult fit = Fit({Read("002_01.bvh"), Read("006_01.bvh")});
  bool hip_skipped = false;
  for (const SkippedJoint& s : fit.report.skipped) {
    if (s.joint == "CC_Base_Hip") {
      hip_skipped = true;
      EXPECT_NE(s.reason.find("006_01.bvh"), std::string::npos) << s.reason;
    }
  }
  EXPECT_TRUE(hip_skipped);
  const JointFitReport* thigh = Report(fit, "CC_Base_L_Thigh");
  ASSERT_NE(thigh, nullptr);
  EXPECT_EQ(thigh->clips, 2u);
  EXPECT_EQ(thigh->samples, 171u + 246u);
  EXPECT_EQ(thigh->inside_fraction, 1.0);
  // Two people retargeted onto one rig: the same bones (spread 0 here; the
  // in-memory tests cover clips whose bones differ).
  EXPECT_LT(thigh->bone_spread_deg, 5.0);
}

TEST(FitMocapTest, Deterministic) {
  const std::vector<motion::BvhClip> clips = {Read("006_02.bvh")};
  FitOptions options;
  options.joints = kKeyJoints;
  const FitResult a = Fit(clips, options);
  const FitResult b = Fit(clips, options);
  ASSERT_EQ(a.limit_set.joints.size(), kKeyJoints.size());
  ASSERT_EQ(b.limit_set.joints.size(), kKeyJoints.size());
  for (size_t j = 0; j < kKeyJoints.size(); ++j) {
    const auto& pa = std::get<SwingPolygon>(a.limit_set.joints[j].swing);
    const auto& pb = std::get<SwingPolygon>(b.limit_set.joints[j].swing);
    ASSERT_EQ(pa.vertices.size(), pb.vertices.size());
    for (size_t k = 0; k < pa.vertices.size(); ++k) {
      EXPECT_EQ(pa.vertices[k].polar_deg, pb.vertices[k].polar_deg);
      EXPECT_EQ(pa.vertices[k].azimuth_deg, pb.vertices[k].azimuth_deg);
    }
    EXPECT_EQ(a.limit_set.joints[j].parent_frame.x,
              b.limit_set.joints[j].parent_frame.x);
    EXPECT_EQ(a.limit_set.joints[j].child_frame.w,
              b.limit_set.joints[j].child_frame.w);
  }
}

}  // namespace
}  // namespace jointlimits::fit
