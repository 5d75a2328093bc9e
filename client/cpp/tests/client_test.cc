// jointlimits::client::Client against a real jointlimits-server: CRUD,
// versions and compare-and-swap, every error, and Evaluate checked against
// closed-form cases and against core/ evaluating the same set locally.
#include "jointlimits/client/client.h"

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "test_server.h"
#include "wire/convert.h"

namespace jointlimits::client {
namespace {

using testing::SourceDir;
using testing::TestServer;

constexpr double kPi = 3.14159265358979323846;

// (x, y, z, w) of the rotation by `deg` about the unit axis (ax, ay, az).
std::vector<float> AxisAngle(double ax, double ay, double az, double deg) {
  const double h = deg * kPi / 360.0;
  return {static_cast<float>(ax * std::sin(h)),
          static_cast<float>(ay * std::sin(h)),
          static_cast<float>(az * std::sin(h)),
          static_cast<float>(std::cos(h))};
}

v1::LimitSet Elbow(const std::string& name = "elbow") {
  auto set =
      ParseLimitSetJson(R"({"name": "elbow", "joints": [{"joint": "r_elbow",
      "ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
      "twist": {"minDeg": -80, "maxDeg": 90}}]})");
  EXPECT_TRUE(set.ok()) << set.status();
  set->set_name(name);
  return *set;
}

v1::LimitSet Skeleton() {
  auto set = ReadLimitSetFile(SourceDir() + "/examples/human_skeleton.json");
  EXPECT_TRUE(set.ok()) << set.status();
  return *set;
}

bool SameLimits(v1::LimitSet a, v1::LimitSet b) {
  a.clear_version();
  b.clear_version();
  return google::protobuf::util::MessageDifferencer::Equals(a, b);
}

using ClientTest = testing::ServerTest;

TEST_F(ClientTest, HealthIsServing) {
  auto status = client_->Health();
  ASSERT_TRUE(status.ok()) << status.status();
  EXPECT_EQ(*status, ServingStatus::kServing);
  EXPECT_STREQ(ServingStatusName(*status), "SERVING");
}

TEST_F(ClientTest, PutGetListDeleteWithVersions) {
  const v1::LimitSet skeleton = Skeleton();
  auto v1put = client_->Put(skeleton);
  ASSERT_TRUE(v1put.ok()) << v1put.status();
  EXPECT_EQ(v1put->version(), 1u);
  EXPECT_EQ(v1put->name(), "human_skeleton");
  EXPECT_TRUE(SameLimits(*v1put, skeleton));

  auto v2put = client_->Put(skeleton);
  ASSERT_TRUE(v2put.ok()) << v2put.status();
  EXPECT_EQ(v2put->version(), 2u);

  auto got = client_->Get("human_skeleton");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->version(), 2u);
  EXPECT_TRUE(SameLimits(*got, skeleton));

  ASSERT_TRUE(client_->Put(Elbow("crud_elbow")).ok());
  auto list = client_->List();
  ASSERT_TRUE(list.ok()) << list.status();
  std::vector<std::string> names;
  for (const auto& s : *list) names.push_back(s.name());
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_NE(std::find(names.begin(), names.end(), "human_skeleton"),
            names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "crud_elbow"), names.end());

  // Compare-and-swap: a stale version changes nothing.
  auto stale = client_->Put(skeleton, /*expected_version=*/1);
  EXPECT_EQ(stale.status().code(), absl::StatusCode::kFailedPrecondition)
      << stale.status();
  EXPECT_TRUE(absl::StartsWith(stale.status().message(), "PutLimitSet: "))
      << stale.status();
  auto cas = client_->Put(skeleton, /*expected_version=*/2);
  ASSERT_TRUE(cas.ok()) << cas.status();
  EXPECT_EQ(cas->version(), 3u);

  auto bad_delete = client_->Delete("human_skeleton", /*expected_version=*/2);
  EXPECT_EQ(bad_delete.status().code(), absl::StatusCode::kFailedPrecondition);
  auto deleted = client_->Delete("human_skeleton", /*expected_version=*/3);
  ASSERT_TRUE(deleted.ok()) << deleted.status();
  EXPECT_EQ(*deleted, 3u);

  EXPECT_EQ(client_->Get("human_skeleton").status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(client_->Delete("human_skeleton").status().code(),
            absl::StatusCode::kNotFound);
  ASSERT_TRUE(client_->Delete("crud_elbow").ok());
}

TEST_F(ClientTest, InvalidNamesAndLimitsAreInvalidArgument) {
  v1::LimitSet bad_name = Elbow("no spaces allowed");
  EXPECT_EQ(client_->Put(bad_name).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->Get("../etc").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(client_->Delete("").status().code(),
            absl::StatusCode::kInvalidArgument);

  auto two_vertices =
      ParseLimitSetJson(R"({"name": "bad", "joints": [{"joint": "knee",
      "polygon": {"vertices": [{"polarDeg": 30, "azimuthDeg": 0},
                               {"polarDeg": 30, "azimuthDeg": 120}]}}]})");
  ASSERT_TRUE(two_vertices.ok());
  auto put = client_->Put(*two_vertices);
  EXPECT_EQ(put.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(put.status().message(), "knee"))
      << put.status();

  auto twist =
      ParseLimitSetJson(R"({"name": "bad", "joints": [{"joint": "wrist",
      "twist": {"minDeg": 40, "maxDeg": -40}}]})");
  ASSERT_TRUE(twist.ok());
  put = client_->Put(*twist);
  EXPECT_EQ(put.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(put.status().message(), "wrist"))
      << put.status();
  EXPECT_EQ(client_->Get("bad").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(ClientTest, ParseLimitSetJsonRejectsUnknownFields) {
  auto set = ParseLimitSetJson(R"({"name": "x", "jionts": []})");
  EXPECT_EQ(set.status().code(), absl::StatusCode::kInvalidArgument);
  auto file = ReadLimitSetFile("/nonexistent/limits.json");
  EXPECT_EQ(file.status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(
      absl::StrContains(file.status().message(), "/nonexistent/limits.json"));
  // Round trip through the JSON printer.
  auto again = ParseLimitSetJson(LimitSetToJson(Skeleton()));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(SameLimits(*again, Skeleton()));
}

// Closed-form cases of the README's elbow (ellipse 10 x 145 degrees, twist
// [-80, 90]).
TEST_F(ClientTest, EvaluateClosedFormElbow) {
  ASSERT_TRUE(client_->Put(Elbow("cf_elbow")).ok());
  std::vector<float> rotations;
  auto add = [&](std::vector<float> q) {
    rotations.insert(rotations.end(), q.begin(), q.end());
  };
  add({0, 0, 0, 1});              // identity: inside
  add(AxisAngle(1, 0, 0, 90));    // +z toward -y by 90: inside 145
  add(AxisAngle(0, 1, 0, 90));    // +z toward +x by 90: 80 past 10
  add(AxisAngle(0, 0, 1, 100));   // twist 100: 10 past 90
  add(AxisAngle(0, 0, 1, -120));  // twist -120: 40 past -80
  add({0, 0, 0, 2});              // identity, not unit: renormalized
  add({0, 0, 0, 0});              // invalid
  add({std::numeric_limits<float>::quiet_NaN(), 0, 0, 1});  // invalid
  const uint32_t frames = 8;
  auto r = client_->Evaluate("cf_elbow", frames, rotations,
                             {.clamp = true, .report_excess = true});
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->status().size(), frames);
  ASSERT_EQ(r->swing_excess_deg_size(), static_cast<int>(frames));
  ASSERT_EQ(r->twist_excess_deg_size(), static_cast<int>(frames));
  ASSERT_EQ(r->rotations_size(), static_cast<int>(frames * 4));
  auto status = [&](int i) { return static_cast<uint8_t>(r->status()[i]); };
  EXPECT_EQ(status(0), 0);
  EXPECT_EQ(status(1), 0);
  EXPECT_EQ(status(2), kStatusSwingOutside);
  EXPECT_NEAR(r->swing_excess_deg(2), 80.0, 1e-3);
  EXPECT_EQ(status(3), kStatusTwistOutside);
  EXPECT_NEAR(r->twist_excess_deg(3), 10.0, 1e-3);
  EXPECT_EQ(status(4), kStatusTwistOutside);
  EXPECT_NEAR(r->twist_excess_deg(4), 40.0, 1e-3);
  EXPECT_EQ(status(5), kStatusRenormalized);
  EXPECT_NE(status(6) & kStatusInvalidInput, 0);
  EXPECT_NE(status(7) & kStatusInvalidInput, 0);
  EXPECT_EQ(r->violating_frames(), 3u);
  // Clamped: 90 about y comes back as 10 about y (radial keeps the azimuth).
  const std::vector<float> want = AxisAngle(0, 1, 0, 10);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(r->rotations(8 + k), want[k], 1e-5);
  // Twist 100 clamps to 90, twist -120 to -80.
  const std::vector<float> t90 = AxisAngle(0, 0, 1, 90),
                           tm80 = AxisAngle(0, 0, 1, -80);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(r->rotations(12 + k), t90[k], 1e-5);
    EXPECT_NEAR(r->rotations(16 + k), tm80[k], 1e-5);
  }
  // Invalid inputs clamp to the rest pose (identity frames: the identity).
  for (int i : {6, 7}) {
    EXPECT_NEAR(r->rotations(4 * i + 3), 1.0, 1e-6);
    EXPECT_EQ(r->swing_excess_deg(i), 0.0f);
  }
  EXPECT_GE(r->limit_set_version(), 1u);
  ASSERT_TRUE(client_->Delete("cf_elbow").ok());
}

TEST_F(ClientTest, EvaluateErrors) {
  ASSERT_TRUE(client_->Put(Elbow("err_elbow")).ok());
  std::vector<float> one = {0, 0, 0, 1};
  auto missing = client_->Evaluate("no_such_set", 1, one);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound)
      << missing.status();
  EXPECT_TRUE(absl::StartsWith(missing.status().message(), "Evaluate: "));
  auto short_batch = client_->Evaluate("err_elbow", 2, one);
  EXPECT_EQ(short_batch.status().code(), absl::StatusCode::kInvalidArgument);
  auto bad_name = client_->Evaluate("bad name", 1, one);
  EXPECT_EQ(bad_name.status().code(), absl::StatusCode::kInvalidArgument);
  ASSERT_TRUE(client_->Delete("err_elbow").ok());
}

// The server and core/ evaluating the same set locally agree (the wire path
// loses nothing): random rotations, both projections.
TEST_F(ClientTest, EvaluateMatchesLocalCore) {
  const v1::LimitSet skeleton = Skeleton();
  auto stored = client_->Put(skeleton);
  ASSERT_TRUE(stored.ok()) << stored.status();
  auto compiled = CompiledLimitSet::Compile(wire::ToLimitSetSpec(skeleton));
  ASSERT_TRUE(compiled.ok()) << compiled.status();
  const size_t joints = (*compiled)->joint_count();
  const uint32_t frames = 300;
  std::mt19937 rng(12345);
  std::normal_distribution<float> normal;
  std::vector<float> rotations(frames * joints * 4);
  for (size_t i = 0; i < frames * joints; ++i) {
    float n = 0;
    for (int k = 0; k < 4; ++k) {
      rotations[i * 4 + k] = normal(rng);
      n += rotations[i * 4 + k] * rotations[i * 4 + k];
    }
    n = std::sqrt(n);
    for (int k = 0; k < 4; ++k) rotations[i * 4 + k] /= n;
  }
  for (auto [wire, core] :
       {std::pair{v1::PROJECTION_RADIAL, Projection::kRadial},
        std::pair{v1::PROJECTION_NEAREST, Projection::kNearest}}) {
    auto r = client_->Evaluate(
        skeleton.name(), frames, rotations,
        {.clamp = true, .projection = wire, .report_excess = true});
    ASSERT_TRUE(r.ok()) << r.status();
    std::vector<uint8_t> status(frames * joints);
    std::vector<float> swing(frames * joints), twist(frames * joints),
        clamped(frames * joints * 4);
    const uint32_t violating = (*compiled)->Evaluate(
        {rotations.data(), frames, core},
        {status.data(), swing.data(), twist.data(), clamped.data()});
    EXPECT_EQ(r->violating_frames(), violating);
    EXPECT_GT(violating, 0u);
    ASSERT_EQ(r->status().size(), status.size());
    for (size_t i = 0; i < status.size(); ++i) {
      EXPECT_EQ(static_cast<uint8_t>(r->status()[i]), status[i]) << i;
      EXPECT_NEAR(r->swing_excess_deg(i), swing[i], 1e-4) << i;
      EXPECT_NEAR(r->twist_excess_deg(i), twist[i], 1e-4) << i;
    }
    for (size_t i = 0; i < clamped.size(); ++i) {
      EXPECT_NEAR(r->rotations(i), clamped[i], 1e-5) << i;
    }
  }
  ASSERT_TRUE(client_->Delete(skeleton.name()).ok());
}

TEST(ClientConnectTest, UnreachableServerIsUnavailable) {
  const int port = testing::FreePort();
  auto client = Client::Connect({.address = "127.0.0.1:" + std::to_string(port),
                                 .timeout = absl::Seconds(5)});
  ASSERT_TRUE(client.ok());
  auto list = (*client)->List();
  EXPECT_EQ(list.status().code(), absl::StatusCode::kUnavailable)
      << list.status();
  EXPECT_TRUE(absl::StartsWith(list.status().message(), "ListLimitSets: "));
  auto health = (*client)->Health();
  EXPECT_EQ(health.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(Client::Connect({.address = ""}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ClientConnectTest, WaitForReadyTimesOutWithDeadlineExceeded) {
  const int port = testing::FreePort();
  auto client = Client::Connect({.address = "127.0.0.1:" + std::to_string(port),
                                 .timeout = absl::Milliseconds(300),
                                 .wait_for_ready = true});
  ASSERT_TRUE(client.ok());
  auto list = (*client)->List();
  EXPECT_EQ(list.status().code(), absl::StatusCode::kDeadlineExceeded)
      << list.status();
}

TEST(ClientSeedTest, SeededServerServesTheExamples) {
  auto server = TestServer::Start(/*seed_examples=*/true);
  ASSERT_TRUE(server.ok()) << server.status();
  auto client = Client::Connect({.address = (*server)->address()});
  ASSERT_TRUE(client.ok());
  auto got = (*client)->Get("human_skeleton");
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_TRUE(SameLimits(*got, Skeleton()));
  // Identity for every joint is inside every limit of the examples' joints
  // whose twist range holds 0 and whose swing holds +z (all of them).
  std::vector<float> identity;
  for (int j = 0; j < got->joints_size(); ++j) {
    identity.insert(identity.end(), {0, 0, 0, 1});
  }
  auto r = (*client)->Evaluate("human_skeleton", 1, identity);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->violating_frames(), 0u);
}

}  // namespace
}  // namespace jointlimits::client
