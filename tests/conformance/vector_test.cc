// Runs every conformance vector (tests/vectors/*.json) directly through the
// core's C++ API, on the best SIMD target and on the forced scalar path, and
// has the one checker (tests/reference/vector_check.py) judge what it got by
// the rules of tests/vectors/README.md. This runner holds no rule and no
// tolerance: it only evaluates and writes.
#include <cstdlib>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "tests/support/temp_dir.h"
#include "vector_file.h"
#include "wire/convert.h"

namespace jointlimits::conformance {
namespace {

/// Evaluates `frames` frames of `rotations`; the outputs not asked for stay
/// empty (not returned).
Got Run(const CompiledLimitSet& set, const std::vector<float>& rotations,
        size_t frames, Projection projection, bool excess, bool clamp) {
  const size_t n = frames * set.joint_count();
  Got got;
  got.status.assign(n, 0xff);
  if (excess) {
    got.swing_excess_deg.assign(n, -1.0f);
    got.twist_excess_deg.assign(n, -1.0f);
  }
  if (clamp) got.rotations.assign(4 * n, -7.0f);
  EvalInput in;
  in.rotations = rotations.data();
  in.frame_count = frames;
  in.projection = projection;
  EvalOutput out;
  out.status = got.status.data();
  out.swing_excess_deg = excess ? got.swing_excess_deg.data() : nullptr;
  out.twist_excess_deg = excess ? got.twist_excess_deg.data() : nullptr;
  out.clamped = clamp ? got.rotations.data() : nullptr;
  got.violating_frames = set.Evaluate(in, out);
  return got;
}

/// The vector directory: JOINTLIMITS_VECTORS_DIR from the environment (to
/// try other vectors), else the repository's tests/vectors.
std::string VectorDir() {
  const char* env = std::getenv("JOINTLIMITS_VECTORS_DIR");
  return env != nullptr && env[0] != '\0' ? env : JOINTLIMITS_VECTORS_DIR;
}

/// Every vector on the active SIMD target, judged by the checker.
void RunAllVectors() {
  const std::string target = ActiveSimdTarget();
  ResultsFile results("core on " + target);
  for (const std::string& file : ListVectorFiles(VectorDir())) {
    VectorCase v;
    try {
      v = LoadVectorCase(file);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    auto compiled =
        CompiledLimitSet::Compile(wire::ToLimitSetSpec(v.limit_set));
    if (!compiled.ok()) {
      ADD_FAILURE() << v.name << ": " << compiled.status();
      continue;
    }
    const CompiledLimitSet& set = **compiled;
    EXPECT_EQ(set.joint_count(), v.joint_count) << v.name;
    auto projection = wire::ToProjection(v.projection);
    ASSERT_TRUE(projection.ok()) << projection.status();
    Got got = Run(set, v.rotations, v.frame_count, *projection, v.report_excess,
                  v.clamp);
    got.via = "CompiledLimitSet::Evaluate";
    if (v.clamp) {
      // The clamped outputs evaluated again: each must be inside its limit.
      const Got again =
          Run(set, got.rotations, v.frame_count, *projection, true, false);
      got.again_swing_excess_deg = again.swing_excess_deg;
      got.again_twist_excess_deg = again.twist_excess_deg;
    }
    results.Add(v, got);
  }
  tests::TempDir dir;
  const std::string path = dir.File("results.json");
  results.Write(path);
  const CheckOutcome outcome = RunChecker(path, VectorDir());
  EXPECT_EQ(outcome.exit_code, 0) << outcome.output;
}

TEST(Vectors, MatchReferenceOnBestTarget) {
  SetSimdMode(SimdMode::kBest);
  RunAllVectors();
}

TEST(Vectors, MatchReferenceOnScalarPath) {
  SetSimdMode(SimdMode::kScalar);
  RunAllVectors();
  SetSimdMode(SimdMode::kBest);
}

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

}  // namespace
}  // namespace jointlimits::conformance
