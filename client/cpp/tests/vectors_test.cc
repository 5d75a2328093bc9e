// The conformance vectors (tests/vectors/*.json, format
// `jointlimits-vectors/1`, tests/vectors/README.md) through the C++ Client
// against a real server: each vector's limit set is Put with the client, its
// rotations evaluated with a unary Evaluate and again through a StreamSession
// (in several batches), and every output held to the same rules and
// tolerances as the core's own runner (tests/conformance/vector_test.cc):
//   - status: unknown bits never; hygiene bits (renormalized, invalid) always
//     equal; verdict bits equal except where `near_boundary`;
//   - excess: finite, >= 0, 0 when inside or invalid; within the tolerance
//     (max of angle_tol_deg and loose_tol_deg[i]) when the status matches and
//     not `near_180`;
//   - clamped: finite, unit within norm_tol, in the input's hemisphere,
//     within the tolerance of the expected rotation when the status matches
//     and neither `near_180` nor `near_tie` (the rest pose for an invalid
//     input), and inside its limit when evaluated again (by the server);
//   - violating_frames: consistent with the status bytes, and equal to the
//     expected count when no quaternion of the vector is near a boundary.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "jointlimits/client/client.h"
#include "jointlimits/core/evaluate.h"
#include "nlohmann/json.hpp"
#include "test_server.h"

namespace jointlimits::client {
namespace {

using json = nlohmann::json;
using testing::SourceDir;
using testing::TestServer;

constexpr double kPi = 3.14159265358979323846;
constexpr double kHemisphereSlack = 1e-6;
constexpr double kNearBoundaryDeg = 1e-3;
constexpr size_t kMaxReported = 12;

double JsonNumber(const json& v) {
  if (v.is_number()) return v.get<double>();
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    if (s == "NaN") return std::nan("");
    if (s == "Infinity") return HUGE_VAL;
    if (s == "-Infinity") return -HUGE_VAL;
    return std::stod(s);
  }
  throw std::runtime_error("expected a number, got " + v.dump());
}

struct Vector {
  std::string file, name;
  v1::LimitSet set;
  bool free_swing_joint[1024] = {};
  size_t frames = 0, joints = 0;
  std::vector<float> rotations;
  EvaluateOptions options;
  double angle_tol = 0, norm_tol = 0;
  std::vector<uint8_t> status;
  std::vector<double> swing, twist, clamped;
  std::vector<bool> near_boundary, near_180, near_tie;
  std::map<size_t, double> loose;
  double Tol(size_t i) const {
    auto it = loose.find(i);
    return it == loose.end() ? angle_tol : std::max(angle_tol, it->second);
  }
};

std::vector<double> Numbers(const json& a) {
  std::vector<double> out;
  for (const json& x : a) out.push_back(JsonNumber(x));
  return out;
}

std::vector<bool> Flags(const json& a) {
  std::vector<bool> out;
  for (const json& x : a)
    out.push_back(x.is_boolean() ? x.get<bool>() : x.get<int>() != 0);
  return out;
}

Vector Load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  const json doc = json::parse(in);
  if (doc.at("format") != "jointlimits-vectors/1") {
    throw std::runtime_error(path + ": unknown format " +
                             doc.at("format").dump());
  }
  Vector v;
  v.file = path;
  v.name = doc.at("name").get<std::string>();
  // The limit set goes to the server as is: the protobuf JSON mapping.
  auto set = ParseLimitSetJson(doc.at("limit_set").dump());
  if (!set.ok())
    throw std::runtime_error(path + ": " + std::string(set.status().message()));
  v.set = *set;
  v.frames = doc.at("frame_count").get<size_t>();
  v.joints = doc.at("joint_count").get<size_t>();
  if (v.joints != static_cast<size_t>(v.set.joints_size()) || v.joints > 1024) {
    throw std::runtime_error(path +
                             ": joint_count does not match the limit set");
  }
  for (int j = 0; j < v.set.joints_size(); ++j) {
    v.free_swing_joint[j] =
        v.set.joints(j).swing_case() == v1::JointLimit::SWING_NOT_SET;
  }
  const size_t n = v.frames * v.joints;
  for (const json& x : doc.at("rotations"))
    v.rotations.push_back(static_cast<float>(JsonNumber(x)));
  if (v.rotations.size() != 4 * n)
    throw std::runtime_error(path + ": rotations length");
  const json& opt = doc.at("options");
  v.options.clamp = opt.at("clamp").get<bool>();
  v.options.report_excess = opt.at("report_excess").get<bool>();
  const std::string projection = opt.at("projection").get<std::string>();
  if (!v1::Projection_Parse(projection, &v.options.projection)) {
    throw std::runtime_error(path + ": unknown projection " + projection);
  }
  v.angle_tol = doc.at("tolerances").at("angle_tol_deg").get<double>();
  v.norm_tol = doc.at("tolerances").at("norm_tol").get<double>();
  const json& exp = doc.at("expected");
  for (const json& s : exp.at("status")) v.status.push_back(s.get<uint8_t>());
  if (v.status.size() != n) throw std::runtime_error(path + ": status length");
  if (v.options.report_excess) {
    v.swing = Numbers(exp.at("swing_excess_deg"));
    v.twist = Numbers(exp.at("twist_excess_deg"));
    if (v.swing.size() != n || v.twist.size() != n)
      throw std::runtime_error(path + ": excess length");
  }
  if (v.options.clamp) {
    v.clamped = Numbers(exp.at("rotations"));
    if (v.clamped.size() != 4 * n)
      throw std::runtime_error(path + ": clamped length");
  }
  v.near_boundary = Flags(doc.at("near_boundary"));
  v.near_180 = Flags(doc.at("near_180"));
  v.near_tie = Flags(doc.at("near_tie"));
  if (v.near_boundary.size() != n || v.near_180.size() != n ||
      v.near_tie.size() != n) {
    throw std::runtime_error(path + ": flags length");
  }
  for (const auto& [key, value] : doc.at("loose_tol_deg").items()) {
    v.loose[std::stoul(key)] = value.get<double>();
  }
  return v;
}

std::vector<std::string> VectorFiles() {
  std::vector<std::string> out;
  const std::filesystem::path dir = SourceDir() + "/tests/vectors";
  if (!std::filesystem::is_directory(dir)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".json") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

double Norm4(const double* q) {
  return std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
}

// Angle in degrees of the rotation between two quaternions (q ~ -q).
double RotationAngleDeg(const double* a, const double* b) {
  const double na = Norm4(a), nb = Norm4(b);
  double dot = 0.0;
  for (int k = 0; k < 4; ++k) dot += (a[k] / na) * (b[k] / nb);
  const double s = dot < 0.0 ? -1.0 : 1.0;
  double d2 = 0.0, p2 = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double ua = a[k] / na, ub = s * b[k] / nb;
    d2 += (ua - ub) * (ua - ub);
    p2 += (ua + ub) * (ua + ub);
  }
  return 4.0 * std::atan2(std::sqrt(d2), std::sqrt(p2)) * 180.0 / kPi;
}

class Failures {
 public:
  explicit Failures(std::string where) : where_(std::move(where)) {}
  ~Failures() {
    if (count_ > 0)
      ADD_FAILURE() << where_ << ": " << count_ << " mismatches\n"
                    << text_.str();
  }
  void Add(size_t i, const std::string& what) {
    if (++count_ <= kMaxReported) text_ << "  [" << i << "] " << what << "\n";
  }

 private:
  std::string where_;
  size_t count_ = 0;
  std::ostringstream text_;
};

// Checks one FrameResult (the whole vector) against the expectations; the
// clamped outputs are re-evaluated by `client`.
void CheckResult(const Vector& v, const v1::FrameResult& r, Client& client,
                 const std::string& where) {
  const size_t n = v.frames * v.joints;
  ASSERT_FALSE(r.has_error()) << where << ": " << BatchStatus(r);
  ASSERT_EQ(r.status().size(), n) << where;
  if (v.options.report_excess) {
    ASSERT_EQ(static_cast<size_t>(r.swing_excess_deg_size()), n) << where;
    ASSERT_EQ(static_cast<size_t>(r.twist_excess_deg_size()), n) << where;
  } else {
    EXPECT_EQ(r.swing_excess_deg_size(), 0) << where;
  }
  if (v.options.clamp) {
    ASSERT_EQ(static_cast<size_t>(r.rotations_size()), 4 * n) << where;
  } else {
    EXPECT_EQ(r.rotations_size(), 0) << where;
  }

  v1::FrameResult again;
  if (v.options.clamp) {
    std::vector<float> clamped(r.rotations().begin(), r.rotations().end());
    auto a = client.Evaluate(v.set.name(), static_cast<uint32_t>(v.frames),
                             clamped, {.report_excess = true});
    ASSERT_TRUE(a.ok()) << where << ": re-evaluating the clamped outputs: "
                        << a.status();
    again = *std::move(a);
  }

  Failures fails(where);
  bool any_near_boundary = false;
  for (size_t i = 0; i < n; ++i) {
    const size_t joint = i % v.joints;
    const uint8_t want = v.status[i],
                  have = static_cast<uint8_t>(r.status()[i]);
    const bool invalid = (want & kStatusInvalidInput) != 0;
    const double tol = v.Tol(i);
    any_near_boundary = any_near_boundary || v.near_boundary[i];
    if ((have & ~uint8_t{15}) != 0)
      fails.Add(i, absl::StrCat("status ", have, " has unknown bits"));
    if ((have & 12) != (want & 12)) {
      fails.Add(
          i, absl::StrCat("hygiene bits: status ", have, ", expected ", want));
    }
    if (!v.near_boundary[i] && (have & 3) != (want & 3)) {
      fails.Add(i, absl::StrCat("verdict: status ", have, ", expected ", want));
    }
    const bool same = have == want;

    if (v.options.report_excess) {
      const double gs = r.swing_excess_deg(static_cast<int>(i));
      const double gt = r.twist_excess_deg(static_cast<int>(i));
      if (!std::isfinite(gs) || !std::isfinite(gt) || gs < 0.0 || gt < 0.0) {
        fails.Add(i,
                  absl::StrCat("excess not finite and >= 0: ", gs, ", ", gt));
      } else if (invalid && (gs != 0.0 || gt != 0.0)) {
        fails.Add(i,
                  absl::StrCat("invalid input reports excess ", gs, ", ", gt));
      } else {
        if (!(have & kStatusSwingOutside) && gs != 0.0) {
          fails.Add(i, absl::StrCat("swing inside but excess ", gs));
        }
        if (!(have & kStatusTwistOutside) && gt != 0.0) {
          fails.Add(i, absl::StrCat("twist inside but excess ", gt));
        }
        if (same && !v.near_180[i]) {
          if (std::abs(gs - v.swing[i]) > tol) {
            fails.Add(i, absl::StrCat("swing excess ", gs, ", expected ",
                                      v.swing[i], " (tol ", tol, ")"));
          }
          if (std::abs(gt - v.twist[i]) > tol) {
            fails.Add(i, absl::StrCat("twist excess ", gt, ", expected ",
                                      v.twist[i], " (tol ", tol, ")"));
          }
        }
      }
    }

    if (v.options.clamp) {
      double q[4], e[4], in[4];
      bool finite = true;
      for (int k = 0; k < 4; ++k) {
        q[k] = r.rotations(static_cast<int>(4 * i + k));
        e[k] = v.clamped[4 * i + k];
        in[k] = v.rotations[4 * i + k];
        finite = finite && std::isfinite(q[k]);
      }
      if (!finite) {
        fails.Add(i, "clamped rotation not finite");
        continue;
      }
      if (std::abs(Norm4(q) - 1.0) > v.norm_tol) {
        fails.Add(i, absl::StrCat("clamped rotation has norm ", Norm4(q)));
      }
      if (invalid) {
        if (RotationAngleDeg(q, e) > tol) {
          fails.Add(i, absl::StrCat("invalid input: output is ",
                                    RotationAngleDeg(q, e),
                                    " deg from the rest pose"));
        }
        continue;
      }
      const double dot =
          (q[0] * in[0] + q[1] * in[1] + q[2] * in[2] + q[3] * in[3]) /
          (Norm4(q) * Norm4(in));
      if (dot < -kHemisphereSlack)
        fails.Add(i, "output not in the input's hemisphere");
      if (same && !v.near_180[i] && !v.near_tie[i] &&
          RotationAngleDeg(q, e) > tol) {
        fails.Add(i,
                  absl::StrCat("clamped rotation is ", RotationAngleDeg(q, e),
                               " deg from the expected (tol ", tol, ")"));
      }
      const double slack = tol + kNearBoundaryDeg;
      const double as = again.swing_excess_deg(static_cast<int>(i));
      const double at = again.twist_excess_deg(static_cast<int>(i));
      if (as > slack)
        fails.Add(i, absl::StrCat("clamped output is still ", as,
                                  " deg outside (swing)"));
      if (at > slack && !(v.near_180[i] && v.free_swing_joint[joint])) {
        fails.Add(i, absl::StrCat("clamped output is still ", at,
                                  " deg outside (twist)"));
      }
    }
  }

  uint32_t from_status = 0, expected = 0;
  for (size_t f = 0; f < v.frames; ++f) {
    bool g = false, e = false;
    for (size_t j = 0; j < v.joints; ++j) {
      g = g ||
          (static_cast<uint8_t>(r.status()[f * v.joints + j]) & kStatusOutside);
      e = e || (v.status[f * v.joints + j] & kStatusOutside);
    }
    from_status += g;
    expected += e;
  }
  EXPECT_EQ(r.violating_frames(), from_status)
      << where << ": violating frames vs status bytes";
  if (!any_near_boundary) {
    EXPECT_EQ(r.violating_frames(), expected) << where;
  }
}

// The stream's batches, concatenated back into one FrameResult.
void Append(v1::FrameResult* all, const v1::FrameResult& part) {
  all->mutable_status()->append(part.status());
  all->mutable_swing_excess_deg()->Add(part.swing_excess_deg().begin(),
                                       part.swing_excess_deg().end());
  all->mutable_twist_excess_deg()->Add(part.twist_excess_deg().begin(),
                                       part.twist_excess_deg().end());
  all->mutable_rotations()->Add(part.rotations().begin(),
                                part.rotations().end());
  all->set_violating_frames(all->violating_frames() + part.violating_frames());
  if (part.has_error()) *all->mutable_error() = part.error();
}

class VectorsTest : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    auto server = TestServer::Start();
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static TestServer* server_;
};
TestServer* VectorsTest::server_ = nullptr;

TEST_P(VectorsTest, ThroughEvaluateAndStream) {
  ASSERT_NE(server_, nullptr);
  Vector v;
  try {
    v = Load(GetParam());
  } catch (const std::exception& e) {
    FAIL() << e.what();
  }
  auto client = Client::Connect({.address = server_->address()});
  ASSERT_TRUE(client.ok());
  auto stored = (*client)->Put(v.set);
  ASSERT_TRUE(stored.ok()) << v.name << ": " << stored.status();

  auto unary = (*client)->Evaluate(
      v.set.name(), static_cast<uint32_t>(v.frames), v.rotations, v.options);
  ASSERT_TRUE(unary.ok()) << v.name << ": " << unary.status();
  EXPECT_EQ(unary->limit_set_version(), stored->version());
  CheckResult(v, *unary, **client, v.name + " via Evaluate");

  // Stream: batches of up to 7 frames, a window of 3.
  const size_t per_batch = 7, floats_per_frame = v.joints * 4;
  std::vector<v1::FrameBatch> batches;
  for (size_t first = 0; first < v.frames; first += per_batch) {
    const size_t count = std::min(per_batch, v.frames - first);
    batches.push_back(MakeBatch(
        v.set.name(), static_cast<uint32_t>(count),
        std::span<const float>(v.rotations.data() + first * floats_per_frame,
                               count * floats_per_frame),
        v.options));
  }
  v1::FrameResult streamed;
  uint64_t want_seq = 1;
  absl::Status status = (*client)->EvaluateStream(
      batches,
      [&](v1::FrameResult r) {
        EXPECT_EQ(r.seq(), want_seq++);
        EXPECT_EQ(r.limit_set_version(), stored->version());
        Append(&streamed, r);
        return absl::OkStatus();
      },
      {.window = 3});
  ASSERT_TRUE(status.ok()) << v.name << ": " << status;
  EXPECT_EQ(want_seq, batches.size() + 1);
  CheckResult(v, streamed, **client, v.name + " via Stream");

  ASSERT_TRUE((*client)->Delete(v.set.name()).ok());
}

INSTANTIATE_TEST_SUITE_P(
    Vectors, VectorsTest, ::testing::ValuesIn(VectorFiles()),
    [](const ::testing::TestParamInfo<std::string>& info) {
      return std::filesystem::path(info.param).stem().string();
    });
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(VectorsTest);

TEST(VectorFilesTest, EnoughOfThem) {
  // An empty or misplaced vector directory must not pass vacuously.
  EXPECT_GE(VectorFiles().size(), 20u) << SourceDir() << "/tests/vectors";
}

}  // namespace
}  // namespace jointlimits::client
