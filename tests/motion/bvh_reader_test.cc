// The BVH reader on files the tests write themselves: random hierarchies,
// channel orders and offsets, compared with rotations composed
// independently (3x3 matrices), and the real clips in data/mocap/.
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "bvh_writer.h"
#include "gtest/gtest.h"
#include "jointlimits/motion/bvh.h"
#include "jointlimits/motion/quat.h"

namespace jointlimits::motion {
namespace {

using testing::ChannelMatrix;
using testing::MaxDifference;
using testing::NumberStyle;
using testing::QuatMatrix;
using testing::RandomFrames;
using testing::RandomRig;
using testing::Rig;
using testing::WriteBvh;

/// float32 output of double-precision products: a rotation matrix entry is
/// within a few float ulps of the exact one.
constexpr double kMatrixTolerance = 1e-6;

std::string MocapPath(const std::string& file) {
  return absl::StrCat(JOINTLIMITS_TEST_SOURCE_DIR, "/data/mocap/", file);
}

void ExpectClipMatches(const Rig& rig,
                       const std::vector<std::vector<double>>& frames,
                       const BvhClip& clip) {
  ASSERT_EQ(clip.joints.size(), rig.joints.size());
  ASSERT_EQ(clip.frame_count, frames.size());
  ASSERT_EQ(clip.channel_count, rig.ChannelCount());
  size_t first = 0;
  for (size_t i = 0; i < rig.joints.size(); ++i) {
    const testing::RigJoint& want = rig.joints[i];
    const BvhJoint& got = clip.joints[i];
    EXPECT_EQ(got.name, want.name);
    EXPECT_EQ(got.parent, want.parent) << want.name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(got.offset[k], want.offset[k], 1e-6) << want.name;
    }
    EXPECT_EQ(got.channels, want.channels) << want.name;
    ASSERT_EQ(got.end_sites.size(), want.end_sites.size()) << want.name;
    for (size_t e = 0; e < want.end_sites.size(); ++e) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(got.end_sites[e][k], want.end_sites[e][k], 1e-6);
      }
    }
    EXPECT_EQ(got.first_value, first);
    int rotations = 0, positions = 0;
    for (Channel c : want.channels) {
      if (c == Channel::kXrotation || c == Channel::kYrotation ||
          c == Channel::kZrotation) {
        ++rotations;
      } else {
        ++positions;
      }
    }
    EXPECT_EQ(got.rotation_slot >= 0, rotations == 3) << want.name;
    EXPECT_EQ(got.position_slot >= 0, positions == 3) << want.name;
    for (size_t f = 0; f < frames.size(); ++f) {
      const std::vector<double> values(
          frames[f].begin() + first,
          frames[f].begin() + first + want.channels.size());
      if (got.rotation_slot >= 0) {
        const float* q = clip.Rotation(f, got.rotation_slot).data();
        const double norm =
            std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        EXPECT_NEAR(norm, 1.0, 1e-6);
        EXPECT_LE(
            MaxDifference(QuatMatrix(q), ChannelMatrix(want.channels, values)),
            kMatrixTolerance)
            << want.name << " frame " << f;
      }
      if (got.position_slot >= 0) {
        const float* p =
            clip.positions.data() +
            (f * clip.position_joints.size() + got.position_slot) * 3;
        for (size_t k = 0; k < want.channels.size(); ++k) {
          const Channel c = want.channels[k];
          const int axis = c == Channel::kXposition   ? 0
                           : c == Channel::kYposition ? 1
                           : c == Channel::kZposition ? 2
                                                      : -1;
          if (axis >= 0) {
            EXPECT_NEAR(p[axis], values[k], 1e-4 * (1 + std::abs(values[k])));
          }
        }
      }
    }
    first += want.channels.size();
  }
}

TEST(BvhReaderTest, RandomRigsChannelOrdersAndOffsets) {
  std::mt19937_64 rng(20261217);
  for (int trial = 0; trial < 40; ++trial) {
    const int joints = 1 + static_cast<int>(rng() % 30);
    const Rig rig = RandomRig(rng, joints);
    const auto frames = RandomFrames(rng, rig, 1 + static_cast<int>(rng() % 8));
    const NumberStyle style =
        trial % 2 == 0 ? NumberStyle::kFixed : NumberStyle::kMixed;
    const std::string text = WriteBvh(rig, frames, 1.0 / 120.0, style, &rng);
    absl::StatusOr<BvhClip> clip = ParseBvh(text, "random.bvh");
    ASSERT_TRUE(clip.ok()) << clip.status() << "\n" << text;
    EXPECT_NEAR(clip->frame_time_s, 1.0 / 120.0, 1e-6);
    ExpectClipMatches(rig, frames, *clip);
  }
}

// Every one of the six orders of three rotation channels composes as the
// file lists it (R = R_c1 R_c2 R_c3), checked on one joint with 90-degree
// turns where a wrong order gives a different matrix.
TEST(BvhReaderTest, EveryRotationOrderComposesInListedOrder) {
  const std::vector<std::vector<Channel>> orders = {
      {Channel::kXrotation, Channel::kYrotation, Channel::kZrotation},
      {Channel::kXrotation, Channel::kZrotation, Channel::kYrotation},
      {Channel::kYrotation, Channel::kXrotation, Channel::kZrotation},
      {Channel::kYrotation, Channel::kZrotation, Channel::kXrotation},
      {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation},
      {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation},
  };
  for (const auto& order : orders) {
    Rig rig;
    rig.joints.push_back({"root", -1, {0, 0, 0}, order, {{0, 1, 0}}});
    const std::vector<std::vector<double>> frames = {{90, 90, 0},
                                                     {30, -45, 60}};
    absl::StatusOr<BvhClip> clip =
        ParseBvh(WriteBvh(rig, frames, 0.01), "order.bvh");
    ASSERT_TRUE(clip.ok()) << clip.status();
    ExpectClipMatches(rig, frames, *clip);
  }
  // Z 90 then X 90 (R = Rz Rx): +y goes to R (0,1,0) = Rz (0,0,1) = +z.
  Rig rig;
  rig.joints.push_back(
      {"root",
       -1,
       {0, 0, 0},
       {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation},
       {{0, 1, 0}}});
  absl::StatusOr<BvhClip> clip =
      ParseBvh(WriteBvh(rig, {{90, 90, 0}}, 0.01), "zxy.bvh");
  ASSERT_TRUE(clip.ok()) << clip.status();
  const std::array<float, 4> q = {
      clip->Rotation(0, 0)[0], clip->Rotation(0, 0)[1], clip->Rotation(0, 0)[2],
      clip->Rotation(0, 0)[3]};
  const glm::dvec3 y = FromXyzw(q) * glm::dvec3(0, 1, 0);
  EXPECT_NEAR(y.x, 0.0, 1e-6);
  EXPECT_NEAR(y.y, 0.0, 1e-6);
  EXPECT_NEAR(y.z, 1.0, 1e-6);
}

TEST(BvhReaderTest, ZeroFramesAndBlankLinesAndCrlf) {
  Rig rig;
  rig.joints.push_back(
      {"hips",
       -1,
       {0, 90, 0},
       {Channel::kXposition, Channel::kYposition, Channel::kZposition,
        Channel::kZrotation, Channel::kXrotation, Channel::kYrotation},
       {}});
  rig.joints.push_back(
      {"spine",
       0,
       {0, 10, 0},
       {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation},
       {{0, 0, 0}}});
  absl::StatusOr<BvhClip> empty = ParseBvh(WriteBvh(rig, {}, 0.02), "e.bvh");
  ASSERT_TRUE(empty.ok()) << empty.status();
  EXPECT_EQ(empty->frame_count, 0u);
  EXPECT_TRUE(empty->rotations.empty());

  const std::vector<std::vector<double>> frames = {
      {1, 2, 3, 10, 20, 30, 4, 5, 6}, {0, 0, 0, 0, 0, 0, 0, 0, 0}};
  std::string text = WriteBvh(rig, frames, 0.02);
  // Windows line ends and blank lines between frames are accepted.
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += "\r";
    crlf += c;
  }
  crlf += "\r\n   \r\n";
  absl::StatusOr<BvhClip> clip = ParseBvh(crlf, "crlf.bvh");
  ASSERT_TRUE(clip.ok()) << clip.status();
  ExpectClipMatches(rig, frames, *clip);
  EXPECT_EQ(clip->FindJoint("spine"), 1);
  EXPECT_EQ(clip->FindJoint("nope"), -1);
}

TEST(BvhReaderTest, RotationsForJointsInASetsOrder) {
  std::mt19937_64 rng(7);
  const Rig rig = RandomRig(rng, 6);
  const auto frames = RandomFrames(rng, rig, 3);
  absl::StatusOr<BvhClip> clip =
      ParseBvh(WriteBvh(rig, frames, 0.01), "set.bvh");
  ASSERT_TRUE(clip.ok()) << clip.status();
  std::vector<std::string> names = {"missing"};
  for (int i = static_cast<int>(clip->joints.size()) - 1; i >= 0; --i) {
    names.push_back(clip->joints[i].name);
  }
  std::vector<std::string> absent;
  const std::vector<float> rotations =
      RotationsForJoints(*clip, names, &absent);
  ASSERT_EQ(rotations.size(), clip->frame_count * names.size() * 4);
  std::vector<std::string> want_absent = {"missing"};
  for (size_t n = 1; n < names.size(); ++n) {
    const BvhJoint& j = clip->joints[clip->FindJoint(names[n])];
    if (j.rotation_slot < 0) want_absent.push_back(names[n]);
  }
  EXPECT_EQ(absent, want_absent);
  for (size_t f = 0; f < clip->frame_count; ++f) {
    for (size_t n = 0; n < names.size(); ++n) {
      const float* got = rotations.data() + (f * names.size() + n) * 4;
      const int index = clip->FindJoint(names[n]);
      const int slot = index < 0 ? -1 : clip->joints[index].rotation_slot;
      for (int k = 0; k < 4; ++k) {
        const float want =
            slot < 0 ? (k == 3 ? 1.0f : 0.0f) : clip->Rotation(f, slot)[k];
        EXPECT_EQ(got[k], want);
      }
    }
  }
}

TEST(BvhReaderTest, ReadsAFileAndNamesItInErrors) {
  const std::string path = ::testing::TempDir() + "/jointlimits_read.bvh";
  std::mt19937_64 rng(3);
  const Rig rig = RandomRig(rng, 4);
  const auto frames = RandomFrames(rng, rig, 2);
  {
    std::ofstream out(path, std::ios::binary);
    out << WriteBvh(rig, frames, 0.05);
  }
  absl::StatusOr<BvhClip> clip = ReadBvhFile(path);
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_EQ(clip->source, path);
  ExpectClipMatches(rig, frames, *clip);

  BvhLimits small;
  small.max_file_bytes = 100;
  absl::StatusOr<BvhClip> big = ReadBvhFile(path, small);
  EXPECT_EQ(big.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(big.status().message().find(path), std::string::npos);
  EXPECT_NE(big.status().message().find("file size limit of 100 bytes"),
            std::string::npos)
      << big.status();

  absl::StatusOr<BvhClip> missing = ReadBvhFile(path + ".nope");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find(path + ".nope"), std::string::npos);
}

// The real clips (data/mocap/, CMU database on a game rig).
TEST(BvhReaderTest, MocapClipWithExtraRoot) {
  absl::StatusOr<BvhClip> clip = ReadBvhFile(MocapPath("002_01.bvh"));
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_EQ(clip->joints.size(), 101u);
  EXPECT_EQ(clip->rotation_joints.size(), 101u);
  EXPECT_EQ(clip->position_joints.size(), 1u);
  EXPECT_EQ(clip->frame_count, 171u);
  EXPECT_NEAR(clip->frame_time_s, 0.016667, 1e-9);
  EXPECT_EQ(clip->channel_count, 6u + 100u * 3u);
  const BvhJoint& root = clip->joints[0];
  EXPECT_EQ(root.name, "RL_BoneRoot");
  EXPECT_EQ(root.parent, -1);
  const BvhJoint& hip = clip->joints[clip->FindJoint("CC_Base_Hip")];
  EXPECT_EQ(hip.parent, 0);
  EXPECT_NEAR(hip.offset[2], 105.214241, 1e-9);
  const BvhJoint& thigh = clip->joints[clip->FindJoint("CC_Base_L_Thigh")];
  EXPECT_EQ(clip->joints[thigh.parent].name, "CC_Base_Pelvis");
  // Frame 0 of the root: its first data line starts
  // 0 0 0 -0.000002 -10.721063 -89.999954 (Zrotation Yrotation Xrotation).
  const testing::Mat3 want = ChannelMatrix(
      {Channel::kXposition, Channel::kYposition, Channel::kZposition,
       Channel::kZrotation, Channel::kYrotation, Channel::kXrotation},
      {0, 0, 0, -0.000002, -10.721063, -89.999954});
  EXPECT_LE(MaxDifference(QuatMatrix(clip->Rotation(0, 0).data()), want),
            kMatrixTolerance);
}

TEST(BvhReaderTest, MocapClipStartingAtTheHip) {
  absl::StatusOr<BvhClip> clip = ReadBvhFile(MocapPath("006_01.bvh"));
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_EQ(clip->joints.size(), 100u);
  EXPECT_EQ(clip->frame_count, 246u);
  EXPECT_EQ(clip->joints[0].name, "CC_Base_Hip");
  EXPECT_EQ(clip->joints[0].channels.size(), 6u);
  for (size_t i = 1; i < clip->joints.size(); ++i) {
    EXPECT_EQ(clip->joints[i].channels,
              (std::vector<Channel>{Channel::kZrotation, Channel::kYrotation,
                                    Channel::kXrotation}))
        << clip->joints[i].name;
  }
  for (float v : clip->rotations) ASSERT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace jointlimits::motion
