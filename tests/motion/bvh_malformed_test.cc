// Every malformed BVH gets an error naming the file, the line and the
// problem, never a crash or a guess.
#include <cmath>
#include <random>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "gtest/gtest.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::motion {
namespace {

// Line numbers:           1
constexpr char kValid[] =
    "HIERARCHY\n"        // 1
    "ROOT Hips\n"        // 2
    "{\n"                // 3
    "  OFFSET 0 90 0\n"  // 4
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
    "Yrotation\n"                                     // 5
    "  JOINT Spine\n"                                 // 6
    "  {\n"                                           // 7
    "    OFFSET 0 10 0\n"                             // 8
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"  // 9
    "    End Site\n"                                  // 10
    "    {\n"                                         // 11
    "      OFFSET 0 5 0\n"                            // 12
    "    }\n"                                         // 13
    "  }\n"                                           // 14
    "}\n"                                             // 15
    "MOTION\n"                                        // 16
    "Frames: 2\n"                                     // 17
    "Frame Time: 0.033333\n"                          // 18
    "1 2 3 10 20 30 40 50 60\n"                       // 19
    "4 5 6 11 21 31 41 51 61\n";                      // 20

absl::Status Parse(const std::string& text, const BvhLimits& limits = {}) {
  return ParseBvh(text, "bad.bvh", limits).status();
}

std::string Replace(const std::string& from, const std::string& to) {
  std::string text = kValid;
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

// The error is INVALID_ARGUMENT (or `code`), starts with "bad.bvh:LINE: "
// and mentions `problem`.
void ExpectError(const absl::Status& status, int line,
                 const std::string& problem,
                 absl::StatusCode code = absl::StatusCode::kInvalidArgument) {
  EXPECT_EQ(status.code(), code) << status;
  const std::string prefix = absl::StrCat("bad.bvh:", line, ": ");
  EXPECT_EQ(std::string(status.message()).rfind(prefix, 0), 0u)
      << "want prefix " << prefix << " in: " << status;
  EXPECT_NE(status.message().find(problem), std::string::npos)
      << "want \"" << problem << "\" in: " << status;
}

TEST(BvhMalformedTest, TheValidFileParses) {
  absl::StatusOr<BvhClip> clip = ParseBvh(kValid, "bad.bvh");
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_EQ(clip->frame_count, 2u);
  EXPECT_EQ(clip->joints[1].end_sites.size(), 1u);
}

TEST(BvhMalformedTest, TruncatedFiles) {
  const std::string text = kValid;
  // Inside the hierarchy: the block of Spine is open.
  ExpectError(Parse(text.substr(0, text.find("    End Site"))), 10,
              "the file ends inside joint 'Spine' opened at line 7");
  // Inside an OFFSET.
  ExpectError(Parse(text.substr(0, text.find(" 10 0\n"))), 8,
              "the file ends inside the OFFSET");
  // After the hierarchy: no MOTION section.
  ExpectError(Parse(text.substr(0, text.find("MOTION"))), 16,
              "no MOTION section");
  // After MOTION.
  ExpectError(Parse(text.substr(0, text.find("Frames:"))), 17,
              "the file ends after MOTION");
  // In the middle of the last frame's line.
  ExpectError(Parse(text.substr(0, text.find(" 41 51 61"))), 20,
              "frame 1 has 6 values, expected 9");
  ExpectError(Parse(text.substr(0, text.find(" 41 51 61"))), 20,
              "truncated file?");
  // A whole frame missing.
  ExpectError(Parse(text.substr(0, text.find("4 5 6"))), 20,
              "the file ends after 1 frames, but Frames is 2");
  ExpectError(Parse(""), 1, "the file is empty");
  ExpectError(Parse("HIERARCHY\n"), 2, "the file ends before any ROOT");
}

TEST(BvhMalformedTest, FramesCountDoesNotMatchTheData) {
  ExpectError(Parse(Replace("Frames: 2", "Frames: 1")), 20,
              "more frame lines than Frames (1)");
  ExpectError(Parse(Replace("Frames: 2", "Frames: 3")), 21,
              "the file ends after 2 frames, but Frames is 3");
  // A count the rest of the file cannot hold is refused before anything is
  // allocated for it.
  ExpectError(Parse(Replace("Frames: 2", "Frames: 900000")), 21,
              "the file ends after 2 frames, but Frames is 900000");
  ExpectError(Parse(Replace("Frames: 2", "Frames: -1")), 17,
              "must be a whole number >= 0");
  ExpectError(Parse(Replace("Frames: 2", "Frames: 1.5")), 17,
              "must be a whole number >= 0");
  ExpectError(Parse(Replace("Frames: 2", "Frames: two")), 17,
              "must be a whole number >= 0");
  ExpectError(Parse(Replace("Frames: 2", "Frame: 2")), 17,
              "expected 'Frames:' after MOTION, found 'Frame:'");
  ExpectError(Parse(Replace("Frame Time: 0.033333", "Frame Time: 0")), 18,
              "Frame Time is '0', must be a number of seconds > 0");
  ExpectError(Parse(Replace("Frame Time: 0.033333", "Frame Time: -1")), 18,
              "Frame Time is '-1'");
  ExpectError(Parse(Replace("Frame Time: 0.033333", "Frame Time: 0.03 x")), 18,
              "unexpected text after Frame Time");
}

TEST(BvhMalformedTest, WrongNumberOfValuesOnALine) {
  ExpectError(Parse(Replace("1 2 3 10 20 30 40 50 60", "1 2 3 10 20 30 40 50")),
              19, "frame 0 has 8 values, expected 9");
  ExpectError(
      Parse(Replace("1 2 3 10 20 30 40 50 60", "1 2 3 10 20 30 40 50 60 70")),
      19, "frame 0 has 10 values, expected 9");
}

TEST(BvhMalformedTest, NonNumericAndNonFiniteValues) {
  ExpectError(Parse(Replace("10 20 30 40", "10 2x0 30 40")), 19,
              "frame 0: value 4: value '2x0' is not a number");
  ExpectError(Parse(Replace("10 20 30 40", "10 1.2.3 30 40")), 19,
              "value '1.2.3' is not a number");
  ExpectError(Parse(Replace("11 21 31", "11 nan 31")), 20,
              "frame 1: value 4: value 'nan' is not finite");
  ExpectError(Parse(Replace("11 21 31", "11 -inf 31")), 20,
              "value '-inf' is not finite");
  ExpectError(Parse(Replace("11 21 31", "11 1e999 31")), 20,
              "value '1e999' is out of range");
  ExpectError(Parse(Replace("OFFSET 0 10 0", "OFFSET 0 ten 0")), 8,
              "OFFSET of joint 'Spine': value 'ten' is not a number");
  ExpectError(Parse(Replace("OFFSET 0 5 0", "OFFSET 0 inf 0")), 12,
              "value 'inf' is not finite");
  // Control characters in a bad token are escaped in the message.
  ExpectError(Parse(Replace("10 20 30 40", "10 \x01\x7f 30 40")), 19,
              "value '\\x01\\x7f' is not a number");
}

TEST(BvhMalformedTest, UnknownAndBadChannels) {
  ExpectError(Parse(Replace("Zrotation Xrotation Yrotation\n    End",
                            "Zrotation Wrotation Yrotation\n    End")),
              9, "unknown channel 'Wrotation' of joint 'Spine'");
  ExpectError(Parse(Replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                            "CHANNELS 3 Zrotation Xrotation Xrotation")),
              9, "channel Xrotation listed twice of joint 'Spine'");
  ExpectError(Parse(Replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                            "CHANNELS 4 Zrotation Xrotation Yrotation "
                            "Xposition")),
              9, "the count is '4', must be 3 or 6");
  ExpectError(Parse(Replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                            "CHANNELS 3 Zrotation Xrotation Yposition")),
              9, "2 rotation channels, must be 0 or 3");
  ExpectError(
      Parse(Replace("    CHANNELS 3 Zrotation Xrotation Yrotation\n", "")), 6,
      "joint 'Spine' has no CHANNELS");
  ExpectError(Parse(Replace("    OFFSET 0 10 0\n", "")), 6,
              "joint 'Spine' has no OFFSET");
  ExpectError(Parse(Replace("    OFFSET 0 10 0\n",
                            "    OFFSET 0 10 0\n    OFFSET 0 10 0\n")),
              9, "a second OFFSET of joint 'Spine'");
}

TEST(BvhMalformedTest, DuplicateJointNames) {
  ExpectError(Parse(Replace("JOINT Spine", "JOINT Hips")), 6,
              "duplicate joint name 'Hips' (first at line 2)");
}

TEST(BvhMalformedTest, MissingMotionAndBadStructure) {
  ExpectError(Parse(Replace("MOTION\n", "")), 16,
              "expected ROOT or MOTION, found 'Frames:'");
  ExpectError(Parse(Replace("HIERARCHY", "HIERARCH")), 1,
              "not a BVH file: expected HIERARCHY, found 'HIERARCH'");
  ExpectError(Parse(Replace("    End Site", "    End Sight")), 10,
              "expected 'Site' after 'End', found 'Sight'");
  ExpectError(Parse(Replace("  JOINT Spine", "  BONE Spine")), 6,
              "unexpected 'BONE' in joint 'Hips'");
  ExpectError(Parse(Replace("JOINT Spine\n", "JOINT\n")), 7,
              "a ROOT or JOINT without a name");
  ExpectError(Parse(Replace("HIERARCHY\n", "HIERARCHY\nMOTION\n")), 2,
              "MOTION before any ROOT");
}

TEST(BvhMalformedTest, UnbalancedBraces) {
  // One '}' too many after the hierarchy.
  ExpectError(Parse(Replace("}\nMOTION", "}\n}\nMOTION")), 16,
              "unbalanced braces: '}' without a matching '{'");
  // Spine's '}' missing: Hips' '}' closes Spine, and Hips stays open.
  ExpectError(Parse(Replace("    }\n  }\n}\n", "    }\n}\n")), 15,
              "unbalanced braces: MOTION inside joint 'Hips' opened at line 3 "
              "(a '}' is missing)");
  // The joint's '{' missing.
  ExpectError(Parse(Replace("  JOINT Spine\n  {\n", "  JOINT Spine\n")), 7,
              "expected '{' of joint 'Spine', found 'OFFSET'");
}

TEST(BvhMalformedTest, LimitsAreNamed) {
  BvhLimits limits;
  limits.max_joints = 1;
  ExpectError(Parse(kValid, limits), 6, "more than 1 joints (the joint limit)",
              absl::StatusCode::kResourceExhausted);
  limits = {};
  limits.max_frames = 1;
  ExpectError(Parse(kValid, limits), 17,
              "Frames is 2, more than the frame limit 1",
              absl::StatusCode::kResourceExhausted);
  limits = {};
  limits.max_file_bytes = 10;
  absl::Status big = Parse(kValid, limits);
  EXPECT_EQ(big.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(big.message().find("bad.bvh: "), std::string::npos) << big;
  EXPECT_NE(big.message().find("more than the file size limit of 10 bytes"),
            std::string::npos)
      << big;
}

}  // namespace
}  // namespace jointlimits::motion

namespace jointlimits::motion {
namespace {

// Cut at every byte, and 3000 seeded random byte edits: each is either a
// valid file or an error naming the file and a line; never a crash (the
// sanitizer builds run this too).
TEST(BvhMalformedTest, EveryTruncationAndRandomEditIsHandled) {
  const std::string valid = kValid;
  auto check = [](const std::string& text) -> bool {
    absl::StatusOr<BvhClip> clip = ParseBvh(text, "bad.bvh");
    if (clip.ok()) {
      for (float v : clip->rotations) EXPECT_TRUE(std::isfinite(v));
      return true;
    }
    EXPECT_EQ(std::string(clip.status().message()).rfind("bad.bvh:", 0), 0u)
        << clip.status();
    return false;
  };
  size_t accepted = 0;
  for (size_t n = 0; n <= valid.size(); ++n) {
    if (check(valid.substr(0, n))) ++accepted;
  }
  // Only the whole file, the file without its last newline, and the file
  // cut inside its last number ("61" read as "6": no reader can tell) are
  // valid.
  EXPECT_EQ(accepted, 3u);
  std::mt19937_64 rng(12);
  const std::string alphabet = "0123456789.-+eE {}\n\tXYZrotaionpsRJ:";
  for (int i = 0; i < 3000; ++i) {
    std::string text = valid;
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % text.size();
      switch (rng() % 3) {
        case 0:
          text[at] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          text.erase(at, 1 + rng() % 4);
          break;
        default:
          text.insert(at, 1, alphabet[rng() % alphabet.size()]);
          break;
      }
      if (text.empty()) text.push_back('x');
    }
    check(text);
  }
}

}  // namespace
}  // namespace jointlimits::motion
