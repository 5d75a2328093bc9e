// The `jointlimits` CLI, run as a process: every command against a real
// server, local evaluation with --limits, output files and exit codes.
#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "test_server.h"

namespace jointlimits::client {
namespace {

using testing::CliResult;
using testing::Describe;
using testing::ReadFile;
using testing::RunCli;
using testing::SourceDir;
using testing::TempDir;
using testing::WriteFile;

constexpr double kPi = 3.14159265358979323846;

std::string Examples() { return SourceDir() + "/examples/human_skeleton.json"; }

// "x,y,z,w" of the rotation by deg about a unit axis.
std::string AxisAngle(double ax, double ay, double az, double deg) {
  const double h = deg * kPi / 360.0;
  return absl::StrCat(ax * std::sin(h), ",", ay * std::sin(h), ",",
                      az * std::sin(h), ",", std::cos(h));
}

struct Row {
  std::map<std::string, std::string> cells;
  double num(const std::string& col) const {
    double v = 0;
    EXPECT_TRUE(absl::SimpleAtod(cells.at(col), &v))
        << col << "=" << cells.at(col);
    return v;
  }
  int status() const { return static_cast<int>(num("status")); }
};

std::vector<Row> ParseCsv(const std::string& text) {
  std::vector<std::string> lines =
      absl::StrSplit(text, '\n', absl::SkipEmpty());
  std::vector<Row> rows;
  if (lines.empty()) return rows;
  std::vector<std::string> header = absl::StrSplit(lines[0], ',');
  EXPECT_EQ(lines[0],
            "frame,joint,x,y,z,w,status,swing_excess_deg,twist_excess_deg");
  for (size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string> cells = absl::StrSplit(lines[i], ',');
    EXPECT_EQ(cells.size(), header.size()) << lines[i];
    Row row;
    for (size_t c = 0; c < header.size() && c < cells.size(); ++c) {
      row.cells[header[c]] = cells[c];
    }
    rows.push_back(row);
  }
  return rows;
}

// Poses for the skeleton: frame 0 inside everywhere; frame 1 the neck at 90
// degrees about x (45 past its 45-degree ellipse) and the l_wrist twisted 30
// degrees (20 past 10), the spine by index; frame 2 a zero quaternion
// (invalid) and a non-unit identity.
std::string SkeletonPoses() {
  return absl::StrCat("frame,joint,x,y,z,w\n", "0,spine,0,0,0,1\n", "0,neck,",
                      AxisAngle(1, 0, 0, 20), "\n", "1,neck,",
                      AxisAngle(1, 0, 0, 90), "\n", "1,l_wrist,",
                      AxisAngle(0, 0, 1, 30), "\n", "1,0,",
                      AxisAngle(0, 1, 0, 10), "\n", "# a comment line\n", "\n",
                      "2,r_knee,0,0,0,0\n", "2,l_knee,0,0,0,2\n");
}

// The shared server, driven through the CLI.
class CliTest : public testing::ServerTest {
 protected:
  CliResult Run(std::vector<std::string> args) {
    args.insert(args.begin(), {"--addr", server_->address()});
    return RunCli(args);
  }
  void PutSkeleton() {
    CliResult r = Run({"put", Examples()});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
  }

  TempDir dir_;
};

TEST_F(CliTest, Health) {
  CliResult r = Run({"health"});
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_EQ(r.out, "SERVING\n");
  // A service the server does not know.
  r = Run({"health", "--service", "no.such.Service"});
  EXPECT_NE(r.exit_code, 0) << Describe(r);
}

TEST_F(CliTest, PutGetListDelete) {
  CliResult r = Run({"put", Examples()});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.out, "put human_skeleton: version "))
      << r.out;

  r = Run({"get", "human_skeleton"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  auto got = ParseLimitSetJson(r.out);
  ASSERT_TRUE(got.ok()) << got.status() << "\n" << r.out;
  auto file = ReadLimitSetFile(Examples());
  ASSERT_TRUE(file.ok());
  EXPECT_EQ(got->joints_size(), file->joints_size());
  const uint64_t version = got->version();
  EXPECT_GE(version, 1u);

  const std::string out = dir_.File("got.json");
  r = Run({"get", "human_skeleton", "--out", out});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_TRUE(ParseLimitSetJson(ReadFile(out)).ok());

  r = Run({"list"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_TRUE(absl::StrContains(
      r.out, absl::StrCat("human_skeleton\t", version, "\t14\n")))
      << r.out;
  r = Run({"list", "--json"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.out, "\"human_skeleton\"")) << r.out;

  // Compare-and-swap through the CLI: a stale version is 109.
  r = Run(
      {"put", Examples(), "--expected-version", std::to_string(version + 5)});
  EXPECT_EQ(r.exit_code, 109) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "FAILED_PRECONDITION")) << r.err;
  r = Run({"delete", "human_skeleton", "--expected-version",
           std::to_string(version + 5)});
  EXPECT_EQ(r.exit_code, 109) << Describe(r);

  r = Run({"delete", "human_skeleton"});
  ASSERT_EQ(r.exit_code, 0) << Describe(r);
  EXPECT_EQ(r.out, absl::StrCat("deleted human_skeleton (was version ", version,
                                ")\n"));
  r = Run({"get", "human_skeleton"});
  EXPECT_EQ(r.exit_code, 105) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "NOT_FOUND")) << r.err;
  r = Run({"delete", "human_skeleton"});
  EXPECT_EQ(r.exit_code, 105) << Describe(r);
}

TEST_F(CliTest, PutErrors) {
  CliResult r = Run({"put", dir_.File("missing.json")});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "missing.json")) << r.err;

  WriteFile(dir_.File("broken.json"), "{\"name\": \"x\", \"joints\": [");
  r = Run({"put", dir_.File("broken.json")});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);

  WriteFile(dir_.File("invalid.json"),
            R"({"name": "invalid", "joints": [{"joint": "hip",
                "ellipse": {"halfAngleXDeg": 190, "halfAngleYDeg": 20}}]})");
  r = Run({"put", dir_.File("invalid.json")});
  EXPECT_EQ(r.exit_code, 103) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "hip")) << r.err;
}

TEST_F(CliTest, UsageErrors) {
  EXPECT_EQ(RunCli({}).exit_code, 2);
  EXPECT_EQ(RunCli({"frobnicate"}).exit_code, 2);
  EXPECT_EQ(RunCli({"get"}).exit_code, 2);
  EXPECT_EQ(RunCli({"list", "--no-such-flag"}).exit_code, 2);
  EXPECT_EQ(RunCli({"--timeout", "-1", "list"}).exit_code, 2);
  const std::string in = dir_.File("in.csv");
  WriteFile(in, SkeletonPoses());
  // Neither or both of --set and --limits.
  CliResult r = RunCli({"check", "--in", in, "--out", dir_.File("o.csv")});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  r = RunCli({"check", "--set", "a", "--limits", Examples(), "--in", in,
              "--out", dir_.File("o.csv")});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  r = RunCli({"clamp", "--limits", Examples(), "--in", in, "--out",
              dir_.File("o.csv"), "--projection", "sideways"});
  EXPECT_EQ(r.exit_code, 2) << Describe(r);
  EXPECT_EQ(RunCli({"--help"}).exit_code, 0);
}

TEST_F(CliTest, UnreachableServer) {
  const std::string addr = absl::StrCat("127.0.0.1:", testing::FreePort());
  CliResult r = RunCli({"--addr", addr, "--timeout", "5", "health"});
  EXPECT_EQ(r.exit_code, 114) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "UNAVAILABLE")) << r.err;
  EXPECT_TRUE(absl::StrContains(r.err, addr)) << r.err;
  const std::string in = dir_.File("in.csv");
  WriteFile(in, SkeletonPoses());
  r = RunCli({"--addr", addr, "check", "--set", "human_skeleton", "--in", in,
              "--out", dir_.File("o.csv")});
  EXPECT_EQ(r.exit_code, 114) << Describe(r);
}

// check on the server: statuses, excess, exit 1 because some are outside.
TEST_F(CliTest, CheckOnServer) {
  PutSkeleton();
  const std::string in = dir_.File("poses.csv"), out = dir_.File("result.csv");
  WriteFile(in, SkeletonPoses());
  CliResult r =
      Run({"check", "--set", "human_skeleton", "--in", in, "--out", out});
  EXPECT_EQ(r.exit_code, 1) << Describe(r);
  std::vector<Row> rows = ParseCsv(ReadFile(out));
  ASSERT_EQ(rows.size(), 7u);
  EXPECT_EQ(rows[0].cells["frame"], "0");
  EXPECT_EQ(rows[0].cells["joint"], "spine");
  EXPECT_EQ(rows[0].status(), 0);
  EXPECT_EQ(rows[1].status(), 0);
  EXPECT_EQ(rows[2].cells["joint"], "neck");
  EXPECT_EQ(rows[2].status(), 1);  // swing outside
  EXPECT_NEAR(rows[2].num("swing_excess_deg"), 45.0, 1e-3);
  EXPECT_NEAR(rows[2].num("x"), std::sin(kPi / 4),
              1e-6);               // the input, unchanged
  EXPECT_EQ(rows[3].status(), 2);  // twist outside
  EXPECT_NEAR(rows[3].num("twist_excess_deg"), 20.0, 1e-3);
  EXPECT_EQ(rows[4].cells["joint"], "0");  // as written
  EXPECT_EQ(rows[5].cells["joint"], "r_knee");
  EXPECT_NE(rows[5].status() & 8, 0);  // invalid input
  EXPECT_EQ(rows[6].status(), 4);      // renormalized, inside
  EXPECT_TRUE(absl::StrContains(r.out, "7 rotations in 3 frames")) << r.out;

  // Frames of only valid rotations exit 0.
  WriteFile(in, "frame,joint,x,y,z,w\n0,neck,0,0,0,1\n1,spine,0,0,0,1\n");
  r = Run({"check", "--set", "human_skeleton", "--in", in, "--out", out});
  EXPECT_EQ(r.exit_code, 0) << Describe(r);
}

// clamp on the server, then check the clamped file locally: all inside.
TEST_F(CliTest, ClampThenCheckLocally) {
  PutSkeleton();
  const std::string in = dir_.File("poses.csv"), out = dir_.File("clamped.csv");
  WriteFile(in, SkeletonPoses());
  for (const char* projection : {"radial", "nearest"}) {
    CliResult r = Run({"clamp", "--set", "human_skeleton", "--in", in, "--out",
                       out, "--projection", projection});
    ASSERT_EQ(r.exit_code, 0) << Describe(r);
    std::vector<Row> rows = ParseCsv(ReadFile(out));
    ASSERT_EQ(rows.size(), 7u);
    EXPECT_EQ(rows[2].status(), 1);
    // The neck at 90 about x clamps to 45 about x (both projections: the
    // boundary is a circle).
    EXPECT_NEAR(rows[2].num("x"), std::sin(kPi / 8), 1e-5) << projection;
    EXPECT_NEAR(rows[2].num("w"), std::cos(kPi / 8), 1e-5) << projection;
    // The clamped file (with its extra columns) is valid input; the invalid
    // row came back as the rest pose, so everything is inside now.
    const std::string recheck = dir_.File("recheck.csv");
    r = RunCli(
        {"check", "--limits", Examples(), "--in", out, "--out", recheck});
    EXPECT_EQ(r.exit_code, 0) << Describe(r) << ReadFile(recheck);
  }
}

// --limits evaluates with no server and gives what the server gives.
TEST_F(CliTest, LocalMatchesServer) {
  PutSkeleton();
  // Many frames, every joint by index, in several batches on the server.
  std::string poses = "frame,joint,x,y,z,w\n";
  uint32_t state = 1;
  auto next = [&] {
    state = state * 1664525u + 1013904223u;
    return static_cast<double>(state >> 8) / (1 << 24) * 2 - 1;
  };
  for (int f = 0; f < 57; ++f) {
    for (int j = 0; j < 14; ++j) {
      double q[4], n = 0;
      for (double& c : q) {
        c = next();
        n += c * c;
      }
      n = std::sqrt(n);
      absl::StrAppend(&poses, "f", f, ",", j, ",", q[0] / n, ",", q[1] / n, ",",
                      q[2] / n, ",", q[3] / n, "\n");
    }
  }
  const std::string in = dir_.File("many.csv");
  WriteFile(in, poses);
  for (const char* command : {"check", "clamp"}) {
    const std::string remote = dir_.File("remote.csv"),
                      local = dir_.File("local.csv");
    CliResult r = Run({command, "--set", "human_skeleton", "--in", in, "--out",
                       remote, "--batch-frames", "5", "--window", "3"});
    ASSERT_LE(r.exit_code, 1) << Describe(r);
    // No server address at all for the local run.
    CliResult l = RunCli({"--addr", "127.0.0.1:1", command, "--limits",
                          Examples(), "--in", in, "--out", local});
    ASSERT_EQ(l.exit_code, r.exit_code) << Describe(l);
    std::vector<Row> a = ParseCsv(ReadFile(remote)),
                     b = ParseCsv(ReadFile(local));
    ASSERT_EQ(a.size(), 57u * 14u);
    ASSERT_EQ(a.size(), b.size());
    int outside = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].cells["frame"], b[i].cells["frame"]);
      EXPECT_EQ(a[i].status(), b[i].status()) << i;
      outside += a[i].status() != 0;
      for (const char* col : {"x", "y", "z", "w"}) {
        EXPECT_NEAR(a[i].num(col), b[i].num(col), 1e-6) << i << col;
      }
      for (const char* col : {"swing_excess_deg", "twist_excess_deg"}) {
        EXPECT_NEAR(a[i].num(col), b[i].num(col), 1e-4) << i << col;
      }
    }
    EXPECT_GT(outside, 0);
  }
}

TEST_F(CliTest, StdinAndStdout) {
  const std::string in = dir_.File("poses.csv");
  WriteFile(in, SkeletonPoses());
  CliResult r =
      RunCli({"check", "--limits", Examples(), "--in", "-", "--out", "-"}, in);
  EXPECT_EQ(r.exit_code, 1) << Describe(r);
  EXPECT_EQ(ParseCsv(r.out).size(), 7u);
  EXPECT_TRUE(absl::StrContains(r.err, "7 rotations")) << r.err;
}

TEST_F(CliTest, InputAndOutputErrors) {
  PutSkeleton();
  const std::string in = dir_.File("poses.csv"), out = dir_.File("o.csv");
  struct Case {
    std::string csv;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"frame,joint,x,y,z,w\n0,tail,0,0,0,1\n",
       ":2: joint \"tail\" is not in the set"},
      {"frame,joint,x,y,z,w\n0,14,0,0,0,1\n",
       ":2: joint index 14 is out of range"},
      {"frame,joint,x,y,z,w\n0,neck,0,0,zero,1\n", ":2: column z"},
      {"frame,joint,x,y,z,w\n0,neck,0,0,0,1\n0,neck,0,0,0,1\n",
       ":3: frame \"0\" lists joint"},
      {"frame,joint,x,y,z\n0,neck,0,0,0\n", ":1: header has no column \"w\""},
      {"0,neck,0,0\n", ":1: has 4 fields"},
      {"frame,joint,x,y,z,w\n", "no rotations"},
  };
  for (const Case& c : cases) {
    WriteFile(in, c.csv);
    for (bool local : {false, true}) {
      CliResult r = local ? RunCli({"check", "--limits", Examples(), "--in", in,
                                    "--out", out})
                          : Run({"check", "--set", "human_skeleton", "--in", in,
                                 "--out", out});
      EXPECT_EQ(r.exit_code, 3) << c.csv << Describe(r);
      EXPECT_TRUE(absl::StrContains(r.err, c.message)) << c.message << "\n"
                                                       << r.err;
    }
  }
  // A header-less file with the columns in order is fine.
  WriteFile(in, "0,neck,0,0,0,1\n");
  EXPECT_EQ(RunCli({"check", "--limits", Examples(), "--in", in, "--out", out})
                .exit_code,
            0);
  // Missing input, unwritable output, unknown set, invalid local set.
  CliResult r = RunCli({"check", "--limits", Examples(), "--in",
                        dir_.File("nope.csv"), "--out", out});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
  r = RunCli({"clamp", "--limits", Examples(), "--in", in, "--out",
              dir_.File("no/such/dir/o.csv")});
  EXPECT_EQ(r.exit_code, 4) << Describe(r);
  r = Run({"check", "--set", "no_such_set", "--in", in, "--out", out});
  EXPECT_EQ(r.exit_code, 105) << Describe(r);
  WriteFile(dir_.File("bad_limits.json"),
            R"({"name": "bad", "joints": [{"joint": "neck",
                "twist": {"minDeg": 10, "maxDeg": -10}}]})");
  r = RunCli({"check", "--limits", dir_.File("bad_limits.json"), "--in", in,
              "--out", out});
  EXPECT_EQ(r.exit_code, 5) << Describe(r);
  EXPECT_TRUE(absl::StrContains(r.err, "neck")) << r.err;
  r = RunCli(
      {"check", "--limits", dir_.File("nope.json"), "--in", in, "--out", out});
  EXPECT_EQ(r.exit_code, 3) << Describe(r);
}

}  // namespace
}  // namespace jointlimits::client
