// Runs every conformance vector (tests/vectors/*.json) directly through the
// core's C++ API, on the best SIMD target and on the forced scalar path, and
// compares with the reference's expectations under the rules of
// tests/vectors/README.md.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <memory>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "vector_file.h"

namespace jointlimits::conformance {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kHemisphereSlack = 1e-6;
constexpr size_t kMaxReported = 12;

// The rules need these too (tests/vectors/README.md): the margin near a
// boundary within which a clamped output may be re-evaluated as just outside.
constexpr double kNearBoundaryDeg = 1e-3;

struct Batch {
  std::vector<uint8_t> status;
  std::vector<float> swing, twist, clamped;
  uint32_t violating = 0;
};

Batch Run(const CompiledLimitSet& set, const std::vector<float>& rotations,
          size_t frames, Projection projection, bool excess, bool clamp) {
  const size_t n = frames * set.joint_count();
  Batch b;
  b.status.assign(n, 0xff);
  if (excess) b.swing.assign(n, -1.0f), b.twist.assign(n, -1.0f);
  if (clamp) b.clamped.assign(4 * n, -7.0f);
  EvalInput in;
  in.rotations = rotations.data();
  in.frame_count = frames;
  in.projection = projection;
  EvalOutput out;
  out.status = b.status.data();
  out.swing_excess_deg = excess ? b.swing.data() : nullptr;
  out.twist_excess_deg = excess ? b.twist.data() : nullptr;
  out.clamped = clamp ? b.clamped.data() : nullptr;
  b.violating = set.Evaluate(in, out);
  return b;
}

double Norm4(const double* q) {
  return std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
}

/// Angle in degrees of the rotation between two (not necessarily unit)
/// quaternions: 2 acos(|a . b|) after normalizing, in a stable form.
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

/// Collects failures of one vector; reports the first few in full.
class Failures {
 public:
  explicit Failures(std::string where) : where_(std::move(where)) {}
  ~Failures() {
    if (count_ > 0) {
      ADD_FAILURE() << where_ << ": " << count_ << " mismatches\n"
                    << text_.str();
    }
  }
  std::ostream& Add(size_t i) {
    ++count_;
    if (count_ > kMaxReported) return sink_;
    text_ << std::setprecision(9) << "  [" << i << "] ";
    return text_;
  }
  void EndLine() {
    if (count_ <= kMaxReported) text_ << "\n";
  }

 private:
  std::string where_;
  size_t count_ = 0;
  std::ostringstream text_, sink_;
};

#define JL_FAIL(i, msg)  \
  do {                   \
    fails.Add(i) << msg; \
    fails.EndLine();     \
  } while (0)

void CheckVector(const Vector& v, const std::string& where) {
  auto compiled = CompiledLimitSet::Compile(v.spec);
  ASSERT_TRUE(compiled.ok()) << where << ": " << compiled.status();
  const CompiledLimitSet& set = **compiled;
  ASSERT_EQ(set.joint_count(), v.joint_count) << where;

  const Batch got = Run(set, v.rotations, v.frame_count, v.projection,
                        v.report_excess, v.clamp);
  const size_t n = v.frame_count * v.joint_count;
  Failures fails(where);

  // Clamped outputs are re-evaluated: each must be inside its limit.
  Batch again;
  if (v.clamp) {
    again = Run(set, got.clamped, v.frame_count, v.projection, true, false);
  }

  bool any_near_boundary = false;
  for (size_t i = 0; i < n; ++i) {
    const size_t joint = i % v.joint_count;
    const uint8_t want = v.status[i], have = got.status[i];
    const bool invalid = (want & kStatusInvalidInput) != 0;
    const double tol = v.ToleranceDeg(i);
    any_near_boundary = any_near_boundary || v.near_boundary[i];

    if ((have & ~uint8_t{15}) != 0)
      JL_FAIL(i, "status " << int(have) << " has unknown bits");
    if ((have & 12) != (want & 12)) {
      JL_FAIL(i, "hygiene bits: status " << int(have) << ", expected "
                                         << int(want));
    }
    if (!v.near_boundary[i] && (have & 3) != (want & 3)) {
      JL_FAIL(i, "verdict: status " << int(have) << ", expected " << int(want));
    }
    const bool same = have == want;

    if (v.report_excess) {
      const double gs = got.swing[i], gt = got.twist[i];
      if (!std::isfinite(gs) || !std::isfinite(gt) || gs < 0.0 || gt < 0.0) {
        JL_FAIL(i, "excess not finite and >= 0: " << gs << ", " << gt);
      } else if (invalid && (gs != 0.0 || gt != 0.0)) {
        JL_FAIL(i, "invalid input reports excess " << gs << ", " << gt);
      } else {
        if (!(have & kStatusSwingOutside) && gs != 0.0) {
          JL_FAIL(i, "swing inside but excess " << gs);
        }
        if (!(have & kStatusTwistOutside) && gt != 0.0) {
          JL_FAIL(i, "twist inside but excess " << gt);
        }
        if (same && !v.near_180[i]) {
          if (std::abs(gs - v.swing_excess_deg[i]) > tol) {
            JL_FAIL(i, "swing excess " << gs << ", expected "
                                       << v.swing_excess_deg[i] << " (tol "
                                       << tol << ")");
          }
          if (std::abs(gt - v.twist_excess_deg[i]) > tol) {
            JL_FAIL(i, "twist excess " << gt << ", expected "
                                       << v.twist_excess_deg[i] << " (tol "
                                       << tol << ")");
          }
        }
      }
    }

    if (v.clamp) {
      double q[4], e[4], in[4];
      bool finite = true;
      for (int k = 0; k < 4; ++k) {
        q[k] = got.clamped[4 * i + k];
        e[k] = v.clamped[4 * i + k];
        in[k] = v.rotations[4 * i + k];
        finite = finite && std::isfinite(q[k]);
      }
      if (!finite) {
        JL_FAIL(i, "clamped rotation not finite");
        continue;
      }
      if (std::abs(Norm4(q) - 1.0) > v.norm_tol) {
        JL_FAIL(i, "clamped rotation has norm " << Norm4(q));
      }
      if (invalid) {
        if (RotationAngleDeg(q, e) > tol) {
          JL_FAIL(i, "invalid input: output is " << RotationAngleDeg(q, e)
                                                 << " deg from the rest pose");
        }
        continue;
      }
      const double dot =
          (q[0] * in[0] + q[1] * in[1] + q[2] * in[2] + q[3] * in[3]) /
          (Norm4(q) * Norm4(in));
      if (dot < -kHemisphereSlack)
        JL_FAIL(i, "output not in the input's hemisphere");
      if (same && !v.near_180[i] && !v.near_tie[i] &&
          RotationAngleDeg(q, e) > tol) {
        JL_FAIL(i, "clamped rotation is " << RotationAngleDeg(q, e)
                                          << " deg from the expected (tol "
                                          << tol << ")");
      }
      // Validity of the output. Twist is ill-conditioned at a half-turn
      // swing, which an unlimited swing may keep.
      const bool free_swing =
          std::holds_alternative<SwingNone>(v.spec.joints[joint].swing);
      const double slack = tol + kNearBoundaryDeg;
      if (again.swing[i] > slack) {
        JL_FAIL(i, "clamped output is still " << again.swing[i]
                                              << " deg outside (swing)");
      }
      if (again.twist[i] > slack && !(v.near_180[i] && free_swing)) {
        JL_FAIL(i, "clamped output is still " << again.twist[i]
                                              << " deg outside (twist)");
      }
    }
  }

  // The return value: frames with any joint outside.
  uint32_t from_status = 0, expected = 0;
  for (size_t f = 0; f < v.frame_count; ++f) {
    bool g = false, e = false;
    for (size_t j = 0; j < v.joint_count; ++j) {
      g = g || (got.status[f * v.joint_count + j] & kStatusOutside);
      e = e || (v.status[f * v.joint_count + j] & kStatusOutside);
    }
    from_status += g;
    expected += e;
  }
  EXPECT_EQ(got.violating, from_status)
      << where << ": violating frames vs status bytes";
  if (!any_near_boundary) {
    EXPECT_EQ(got.violating, expected) << where;
  }
}

struct Param {
  std::string file;
  bool scalar;
};

void PrintTo(const Param& p, std::ostream* os) {
  *os << p.file << (p.scalar ? " (scalar)" : " (best SIMD target)");
}

/// The vector directory: JOINTLIMITS_VECTORS_DIR from the environment (to
/// try other vectors), else the repository's tests/vectors.
std::string VectorDir() {
  const char* env = std::getenv("JOINTLIMITS_VECTORS_DIR");
  return env != nullptr && env[0] != '\0' ? env : JOINTLIMITS_VECTORS_DIR;
}

std::vector<Param> AllParams() {
  std::vector<Param> out;
  for (const std::string& f : ListVectorFiles(VectorDir())) {
    out.push_back({f, false});
    out.push_back({f, true});
  }
  return out;
}

class VectorTest : public ::testing::TestWithParam<Param> {
 protected:
  void SetUp() override {
    SetSimdMode(GetParam().scalar ? SimdMode::kScalar : SimdMode::kBest);
  }
  void TearDown() override { SetSimdMode(SimdMode::kBest); }
};

TEST_P(VectorTest, MatchesReference) {
  const Vector v = LoadVector(GetParam().file);
  CheckVector(v, v.name + " on " + ActiveSimdTarget());
}

INSTANTIATE_TEST_SUITE_P(
    Vectors, VectorTest, ::testing::ValuesIn(AllParams()),
    [](const ::testing::TestParamInfo<Param>& info) {
      return std::filesystem::path(info.param.file).stem().string() +
             (info.param.scalar ? "_scalar" : "_best");
    });

TEST(VectorFiles, EnoughOfThem) {
  // Guards against an empty or misplaced vector directory passing vacuously.
  EXPECT_GE(ListVectorFiles(VectorDir()).size(), 20u);
}

TEST(VectorFiles, ScalarModeReallyIsScalar) {
  SetSimdMode(SimdMode::kScalar);
  const std::string scalar = ActiveSimdTarget();
  SetSimdMode(SimdMode::kBest);
  EXPECT_TRUE(scalar == "EMU128" || scalar == "SCALAR") << scalar;
}

TEST(LimitSetJson, CamelAndSnakeCaseAndDefaults) {
  const auto camel = nlohmann::json::parse(R"({"name": "s", "joints": [
    {"joint": "a", "parentFrame": {"z": 1}, "polygon": {"vertices": [
      {"polarDeg": 10}, {"polarDeg": 20, "azimuthDeg": 120},
      {"polarDeg": "30", "azimuthDeg": 240}]}, "twist": {"maxDeg": 5}},
    {"joint": "b", "ellipse": {"halfAngleXDeg": 1.5, "halfAngleYDeg": 2}}]})");
  const auto snake = nlohmann::json::parse(R"({"name": "s", "joints": [
    {"joint": "a", "parent_frame": {"z": 1}, "polygon": {"vertices": [
      {"polar_deg": 10}, {"polar_deg": 20, "azimuth_deg": 120},
      {"polar_deg": "30", "azimuth_deg": 240}]}, "twist": {"max_deg": 5}},
    {"joint": "b", "ellipse": {"half_angle_x_deg": 1.5, "half_angle_y_deg": 2}}]})");
  for (const auto& doc : {camel, snake}) {
    const LimitSetSpec s = LimitSetFromJson(doc);
    ASSERT_EQ(s.joints.size(), 2u);
    const JointLimitSpec& a = s.joints[0];
    EXPECT_EQ(a.parent_frame.z, 1.0f);
    EXPECT_EQ(a.parent_frame.w, 0.0f);  // a present Quat's absent w is 0
    EXPECT_EQ(a.child_frame.w, 1.0f);   // an absent Quat is the identity
    const auto& p = std::get<SwingPolygon>(a.swing);
    ASSERT_EQ(p.vertices.size(), 3u);
    EXPECT_EQ(p.vertices[0].azimuth_deg, 0.0);
    EXPECT_EQ(p.vertices[2].polar_deg, 30.0);
    ASSERT_TRUE(a.twist.has_value());
    EXPECT_EQ(a.twist->min_deg, 0.0);
    EXPECT_EQ(a.twist->max_deg, 5.0);
    const auto& e = std::get<SwingEllipse>(s.joints[1].swing);
    EXPECT_EQ(e.half_angle_x_deg, 1.5);
    EXPECT_FALSE(s.joints[1].twist.has_value());
  }
  EXPECT_TRUE(std::isnan(JsonNumber("NaN")));
  EXPECT_EQ(JsonNumber("-Infinity"), -std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace jointlimits::conformance
