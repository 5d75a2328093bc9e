// The CLI's pose CSV reader and result writer.
#include "cli/pose_csv.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "gtest/gtest.h"

namespace jointlimits::cli {
namespace {

const std::vector<std::string> kJoints = {"hip", "knee", "ankle"};

TEST(PoseCsvTest, HeaderNamesAndIndicesFramesInOrder) {
  auto t = ParsePoseCsv(
      "frame,joint,x,y,z,w\r\n"
      "10,knee,0.1,0.2,0.3,0.9\r\n"
      "  7 , 0 , 0, 0, 0, 1\n"
      "10,\"ankle\",nan,0,0,1\n"
      "# comment\n\n"
      "7,knee,0,0,0,-1",
      kJoints, "t.csv");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->frames, (std::vector<std::string>{"10", "7"}));
  EXPECT_EQ(t->joint_count, 3u);
  ASSERT_EQ(t->rows.size(), 4u);
  EXPECT_EQ(t->rows[1].joint, "0");
  EXPECT_EQ(t->rows[1].joint_index, 0u);
  EXPECT_EQ(t->rows[1].frame_index, 1u);
  EXPECT_EQ(t->rows[3].line, 7);
  ASSERT_EQ(t->rotations.size(), 2u * 3u * 4u);
  // Frame "10": hip unlisted (identity), knee, ankle (NaN x).
  EXPECT_EQ(t->rotations[3], 1.0f);
  EXPECT_FLOAT_EQ(t->rotations[4], 0.1f);
  EXPECT_TRUE(std::isnan(t->rotations[8]));
  // Frame "7": knee w = -1.
  EXPECT_EQ(t->rotations[12 + 4 + 3], -1.0f);
}

TEST(PoseCsvTest, ReorderedAndExtraColumns) {
  auto t = ParsePoseCsv("w,z,note,y,x,joint,frame\n1,0,hello,0,0.5,hip,a\n",
                        kJoints, "t");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->rotations[0], 0.5f);
  EXPECT_EQ(t->rotations[3], 1.0f);
}

TEST(PoseCsvTest, Errors) {
  struct Case {
    const char* csv;
    const char* message;
  };
  for (const Case& c : std::vector<Case>{
           {"0,hip,0,0,0\n", "t:1: has 5 fields"},
           {"0,elbow,0,0,0,1\n",
            "t:1: joint \"elbow\" is not in the set (joints: hip, knee, "
            "ankle)"},
           {"0,3,0,0,0,1\n", "joint index 3 is out of range"},
           {"0,hip,0,0,0,1e99\n", "column w"},
           {"0,hip,0,,0,1\n", "column y"},
           {",hip,0,0,0,1\n", "empty frame label"},
           {"0,\"hip,0,0,0,1\n", "unterminated quoted field"},
           {"0,hip,0,0,0,1\n0,0,0,0,0,1\n",
            "t:2: frame \"0\" lists joint \"hip\" again (first on line 1)"},
           {"frame,joint,x,y,w\n", "header has no column \"z\""},
           {"# only a comment\n", "no rotations"},
       }) {
    auto t = ParsePoseCsv(c.csv, kJoints, "t");
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument) << c.csv;
    EXPECT_TRUE(absl::StrContains(t.status().message(), c.message))
        << c.csv << " -> " << t.status();
  }
}

TEST(PoseCsvTest, ResultCsv) {
  auto t = ParsePoseCsv(
      "frame,joint,x,y,z,w\n\"a,b\",knee,0,0,0.70710677,0.70710677\n", kJoints,
      "t");
  ASSERT_TRUE(t.ok()) << t.status();
  PoseResults r;
  r.status = {0, 3, 0};
  r.swing_excess_deg = {0, 12.5f, 0};
  r.twist_excess_deg = {0, std::numeric_limits<float>::infinity(), 0};
  EXPECT_EQ(FormatResultCsv(*t, r),
            "frame,joint,x,y,z,w,status,swing_excess_deg,twist_excess_deg\n"
            "\"a,b\",knee,0,0,0.70710677,0.70710677,3,12.5,inf\n");
  r.rotations.assign(12, 0.0f);
  r.rotations[7] = 1.0f;
  EXPECT_TRUE(absl::StrContains(FormatResultCsv(*t, r), "knee,0,0,0,1,3"));
}

TEST(PoseCsvTest, FormatFloatRoundTrips) {
  for (float v : {0.1f, 1.0f / 3.0f, -2.5e-8f, 0.70710677f, 123456.789f}) {
    EXPECT_EQ(std::stof(FormatFloat(v)), v);
  }
  EXPECT_EQ(FormatFloat(std::numeric_limits<float>::quiet_NaN()), "nan");
  EXPECT_EQ(FormatFloat(-std::numeric_limits<float>::infinity()), "-inf");
}

}  // namespace
}  // namespace jointlimits::cli
