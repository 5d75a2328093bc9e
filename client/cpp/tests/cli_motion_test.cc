// The motion-capture commands of the `jointlimits` CLI, run as a process:
// import, fit, and check --bvh locally and through a real server.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "jointlimits/motion/bvh.h"
#include "nlohmann/json.hpp"
#include "test_server.h"

namespace jointlimits::client {
namespace {

using testing::CliResult;
using testing::Describe;
using testing::ReadFile;
using testing::RunCli;
using testing::SourceDir;
using testing::TempDir;
using testing::TestServer;
using testing::WriteFile;

std::string Clip(const std::string& file) {
  return SourceDir() + "/data/mocap/" + file;
}

std::vector<std::string> Lines(const std::string& text) {
  return absl::StrSplit(text, '\n', absl::SkipEmpty());
}

class CliMotionTest : public ::testing::Test {
 protected:
  // One fitted set of the walk clips for the tests that need one.
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    walk_ = dir_->File("walk.json");
    report_ = dir_->File("walk_report.json");
    fit_ = RunCli({"fit", Clip("002_01.bvh"), Clip("002_02.bvh"), "--out",
                   walk_, "--report", report_});
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static TempDir* dir_;
  static std::string walk_, report_;
  static CliResult fit_;
};
TempDir* CliMotionTest::dir_ = nullptr;
std::string CliMotionTest::walk_, CliMotionTest::report_;
CliResult CliMotionTest::fit_;

TEST_F(CliMotionTest, ImportWritesEveryFrameAndJoint) {
  const std::string out = dir_->File("run.csv");
  CliResult r = RunCli({"import", Clip("002_03.bvh"), "--out", out});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.out, "101 joints")) << r.out;
  const std::vector<std::string> lines = Lines(ReadFile(out));
  ASSERT_EQ(lines.size(), 1u + 86u * 101u);
  EXPECT_EQ(lines[0], "frame,joint,x,y,z,w");
  // Every row is the library's rotation, to the float.
  absl::StatusOr<motion::BvhClip> clip =
      motion::ReadBvhFile(Clip("002_03.bvh"));
  ASSERT_TRUE(clip.ok()) << clip.status();
  for (size_t i = 1; i < lines.size(); i += 97) {
    const std::vector<std::string> cells = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(cells.size(), 6u) << lines[i];
    const size_t frame = (i - 1) / 101, slot = (i - 1) % 101;
    EXPECT_EQ(cells[0], absl::StrCat(frame));
    EXPECT_EQ(cells[1], clip->joints[clip->rotation_joints[slot]].name);
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(std::stof(cells[2 + k]), clip->Rotation(frame, slot)[k])
          << lines[i];
    }
  }
}

TEST_F(CliMotionTest, ImportErrorsNameTheFileAndLine) {
  CliResult r = RunCli({"import", dir_->File("none.bvh"), "--out", "-"});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "none.bvh: cannot open")) << r.err;
  const std::string bad = dir_->File("bad.bvh");
  WriteFile(bad,
            "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation "
            "Yrotation Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 "
            "2\n");
  r = RunCli({"import", bad, "--out", dir_->File("bad.csv")});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(absl::StrContains(
      r.err, absl::StrCat(bad, ":10: frame 0 has 2 values, expected 3")))
      << r.err;
}

TEST_F(CliMotionTest, FitWritesALimitSetTheServerTakes) {
  ASSERT_EQ(fit_.exit_code, 0) << Describe(fit_);
  EXPECT_TRUE(absl::StrContains(fit_.out, "set \"walk\"")) << fit_.out;
  EXPECT_TRUE(absl::StrContains(fit_.out, "CC_Base_L_Thigh")) << fit_.out;
  absl::StatusOr<v1::LimitSet> set = ReadLimitSetFile(walk_);
  ASSERT_TRUE(set.ok()) << set.status();
  EXPECT_EQ(set->name(), "walk");
  const nlohmann::json report = nlohmann::json::parse(ReadFile(report_));
  ASSERT_EQ(report["joints"].size(), static_cast<size_t>(set->joints_size()));
  EXPECT_EQ(report["limit_set"], "walk");
  EXPECT_EQ(report["options"]["vertices"], 12);
  EXPECT_EQ(report["clips"].size(), 2u);
  EXPECT_EQ(report["skipped"][0]["joint"], "RL_BoneRoot");
  for (const auto& j : report["joints"]) {
    EXPECT_EQ(j["inside_fraction"], 1.0) << j["joint"];
    EXPECT_LT(j["swing"]["polygon_area_sr"].get<double>(),
              1.5 * j["swing"]["cone_area_sr"].get<double>());
    EXPECT_TRUE(j["twist"].contains("limited"));
  }
  for (const v1::JointLimit& j : set->joints()) {
    EXPECT_EQ(j.polygon().vertices_size(), 12) << j.joint();
    EXPECT_TRUE(j.has_parent_frame() && j.has_child_frame()) << j.joint();
  }
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start();
  ASSERT_TRUE(server.ok()) << server.status();
  CliResult put = RunCli({"--addr", (*server)->address(), "put", walk_});
  EXPECT_EQ(put.exit_code, 0) << Describe(put);
}

TEST_F(CliMotionTest, FitOptionsAndErrors) {
  const std::string out = dir_->File("two.json");
  CliResult r =
      RunCli({"fit", Clip("006_01.bvh"), "--out", out, "--name", "legs",
              "--joints", "CC_Base_R_Calf, CC_Base_L_Calf", "--vertices", "8",
              "--coverage", "0.99", "--margin-deg", "3"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  absl::StatusOr<v1::LimitSet> set = ReadLimitSetFile(out);
  ASSERT_TRUE(set.ok()) << set.status();
  EXPECT_EQ(set->name(), "legs");
  ASSERT_EQ(set->joints_size(), 2);
  EXPECT_EQ(set->joints(0).joint(), "CC_Base_R_Calf");
  EXPECT_EQ(set->joints(1).polygon().vertices_size(), 8);

  r = RunCli({"fit", Clip("006_01.bvh"), "--out", out, "--joints", "nope"});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(
      absl::StrContains(r.err, "joint \"nope\" is in none of the clips"))
      << r.err;
  r = RunCli({"fit", Clip("006_01.bvh"), "--out", dir_->File("bad name.json")});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "give --name")) << r.err;
  r = RunCli({"fit", Clip("006_01.bvh"), "--out", out, "--vertices", "2"});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  r = RunCli({"fit", Clip("006_01.bvh"), "--out", out, "--coverage", "1.5"});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  r = RunCli({"fit", dir_->File("none.bvh"), "--out", out});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
}

// Per joint: frames outside, largest excess, first frame outside (and, at the
// clip's Frame Time, three speed columns after them).
struct JointLine {
  int outside = -1;
  std::string first;
};
std::map<std::string, JointLine> Summary(const std::string& out) {
  std::map<std::string, JointLine> rows;
  for (const std::string& line : Lines(out)) {
    std::vector<std::string> cells =
        absl::StrSplit(line, ' ', absl::SkipEmpty());
    if ((cells.size() == 5 || cells.size() == 8) && cells[0] != "joint") {
      rows[cells[0]] = {std::stoi(cells[1]), cells[4]};
    }
  }
  return rows;
}

TEST_F(CliMotionTest, CheckBvhLocallyAndThroughTheServer) {
  ASSERT_EQ(fit_.exit_code, 0) << Describe(fit_);
  // The training clip is inside everywhere.
  CliResult r =
      RunCli({"check", "--limits", walk_, "--bvh", Clip("002_01.bvh")});
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
  std::map<std::string, JointLine> rows = Summary(r.out);
  EXPECT_GT(rows.size(), 40u);
  for (const auto& [joint, line] : rows) {
    EXPECT_EQ(line.outside, 0) << joint;
    EXPECT_EQ(line.first, "-") << joint;
  }
  // A run is not a walk: some frames outside, exit 1 as check does.
  const std::string local_csv = dir_->File("local.csv");
  CliResult local = RunCli({"check", "--limits", walk_, "--bvh",
                            Clip("002_03.bvh"), "--out", local_csv});
  EXPECT_EQ(local.exit_code, 1) << Describe(local);
  rows = Summary(local.out);
  int outside = 0;
  for (const auto& [joint, line] : rows) outside += line.outside;
  EXPECT_GT(outside, 0);
  EXPECT_TRUE(absl::StrContains(local.out, "in 86 frames")) << local.out;

  // The same through the server.
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start();
  ASSERT_TRUE(server.ok()) << server.status();
  ASSERT_EQ(RunCli({"--addr", (*server)->address(), "put", walk_}).exit_code,
            0);
  const std::string remote_csv = dir_->File("remote.csv");
  CliResult remote =
      RunCli({"--addr", (*server)->address(), "check", "--set", "walk", "--bvh",
              Clip("002_03.bvh"), "--out", remote_csv, "--batch-frames", "10"});
  EXPECT_EQ(remote.exit_code, 1) << Describe(remote);
  EXPECT_EQ(Summary(remote.out).size(), rows.size());
  for (const auto& [joint, line] : Summary(remote.out)) {
    EXPECT_EQ(line.outside, rows[joint].outside) << joint;
    EXPECT_EQ(line.first, rows[joint].first) << joint;
  }
  EXPECT_EQ(Lines(ReadFile(remote_csv)).size(),
            Lines(ReadFile(local_csv)).size());

  // import --limits then check --in gives the result file check --bvh
  // gives.
  const std::string poses = dir_->File("run_poses.csv");
  ASSERT_EQ(
      RunCli({"import", Clip("002_03.bvh"), "--out", poses, "--limits", walk_})
          .exit_code,
      0);
  const std::string via_csv = dir_->File("via_csv.csv");
  CliResult csv =
      RunCli({"check", "--limits", walk_, "--in", poses, "--out", via_csv});
  EXPECT_EQ(csv.exit_code, 1) << Describe(csv);
  EXPECT_EQ(ReadFile(via_csv), ReadFile(local_csv));
  // Without --limits the CSV has joints the set lacks (RL_BoneRoot, the
  // still ones): check --in refuses it, naming one.
  const std::string all = dir_->File("all_poses.csv");
  ASSERT_EQ(RunCli({"import", Clip("002_03.bvh"), "--out", all}).exit_code, 0);
  csv = RunCli({"check", "--limits", walk_, "--in", all, "--out", via_csv});
  EXPECT_EQ(csv.exit_code, 3) << Describe(csv);
  EXPECT_TRUE(absl::StrContains(csv.err, "RL_BoneRoot")) << csv.err;
}

TEST_F(CliMotionTest, ImportSelectsJoints) {
  const std::string out = dir_->File("two.csv");
  CliResult r = RunCli({"import", Clip("006_01.bvh"), "--out", out, "--joints",
                        "CC_Base_R_Calf,CC_Base_Hip"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  const std::vector<std::string> lines = Lines(ReadFile(out));
  ASSERT_EQ(lines.size(), 1u + 246u * 2u);
  EXPECT_TRUE(absl::StartsWith(lines[1], "0,CC_Base_R_Calf,")) << lines[1];
  EXPECT_TRUE(absl::StartsWith(lines[2], "0,CC_Base_Hip,")) << lines[2];
  r = RunCli(
      {"import", Clip("006_01.bvh"), "--out", out, "--joints", "RL_BoneRoot"});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "no joint \"RL_BoneRoot\"")) << r.err;
}

TEST_F(CliMotionTest, CheckBvhUsageErrors) {
  ASSERT_EQ(fit_.exit_code, 0) << Describe(fit_);
  CliResult r = RunCli({"check", "--limits", walk_, "--bvh", Clip("002_01.bvh"),
                        "--in", "x.csv"});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  r = RunCli({"check", "--limits", walk_, "--in", "x.csv"});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "--out is required with --in")) << r.err;
  r = RunCli({"check", "--limits", walk_});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  r = RunCli({"check", "--limits", walk_, "--bvh", dir_->File("none.bvh")});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  // A set with a joint the clip lacks: evaluated without it, and said so.
  const std::string extra = dir_->File("extra.json");
  WriteFile(extra,
            R"({"name": "extra", "joints": [{"joint": "CC_Base_L_Calf"},
                {"joint": "tail"}]})");
  r = RunCli({"check", "--limits", extra, "--bvh", Clip("002_01.bvh")});
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.out, "not in the clip (not evaluated): tail"))
      << r.out;
}

}  // namespace
}  // namespace jointlimits::client
