// Shared helpers of the core tests: the fast paths to run, seeded random
// limits and rotations, a batch runner, and the comparison with the
// double-precision reference under the accuracy budget below.
#ifndef JOINTLIMITS_TESTS_CORE_TEST_SUPPORT_H_
#define JOINTLIMITS_TESTS_CORE_TEST_SUPPORT_H_

#include <array>
#include <cstdint>
#include <memory>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/core/limit_spec.h"
#include "jointlimits/reference/reference.h"

namespace jointlimits::testing {

namespace ref = ::jointlimits::reference;

// ---------------------------------------------------------------------------
// Tolerances: the accuracy budget in float32.

/// Boundary position and clamped outputs: within 1e-4 degrees of the
/// reference.
inline constexpr double kAccuracyDeg = 1e-4;
/// How far inside the boundary a clamp aims on purpose (1e-6 rad: the
/// kernel's kInwardBias and the twist's kClampBiasRad), added to the
/// budget of a clamped rotation.
inline constexpr double kClampAimDeg = 1e-6 * 57.29577951308232;
/// Verdicts may disagree only this close to a boundary.
inline constexpr double kVerdictBandDeg = 1e-3;
/// Within this of a 180-degree swing only validity and finiteness count.
inline constexpr double kHalfTurnBandDeg = 0.01;
/// A float32 kernel rounds q_c = P^-1 q C to a few ulps; where the problem
/// itself is ill-conditioned (steep polygon edges under RADIAL, the twist near
/// a half-turn swing) no float kernel can meet kAccuracyDeg. Tolerances are
/// therefore max(fixed, kSensitivityFactor * s), s the change of the
/// reference's own answer when its input moves by kPerturbation (a few float
/// ulps); for well-conditioned inputs s is far below the fixed tolerance.
inline constexpr double kPerturbation = 0x1p-22;
inline constexpr double kSensitivityFactor = 4.0;

// ---------------------------------------------------------------------------
// Fast paths.

/// One evaluation path: the forced-scalar mode, or one SIMD target.
struct FastPath {
  std::string name;
  bool scalar = false;
  int64_t target = 0;
};

/// Every SIMD target compiled in (CompiledSimdTargets(): the same names on
/// every machine and under every JOINTLIMITS_SIMD cap), then the scalar mode.
std::vector<FastPath> AllFastPaths();
/// Whether this CPU (and the cap) lets `path` run: the scalar mode always.
bool Available(const FastPath& path);

/// The fixture of the tests run on every fast path: a target this machine
/// cannot run (or the cap excludes) is skipped, and says so.
class FastPathFixture : public ::testing::TestWithParam<FastPath> {
 protected:
  void SetUp() override {
    if (!Available(GetParam())) {
      GTEST_SKIP() << GetParam().name
                   << " is not available here (CPU or JOINTLIMITS_SIMD cap)";
    }
  }
};
/// gtest prints the path by name.
void PrintTo(const FastPath& path, std::ostream* os);
std::string FastPathTestName(const ::testing::TestParamInfo<FastPath>& info);

/// Selects a fast path for its lifetime; restores the default on exit.
class ScopedFastPath {
 public:
  explicit ScopedFastPath(const FastPath& path);
  ~ScopedFastPath();
  ScopedFastPath(const ScopedFastPath&) = delete;
  ScopedFastPath& operator=(const ScopedFastPath&) = delete;
};

// ---------------------------------------------------------------------------
// Seeded random limits and rotations.

/// A polygon star-shaped about +z: `n` vertices, every azimuth gap in
/// [min_gap, 179] degrees, listed counter-clockwise from a random start
/// (wrapped into [0, 360)). `wild` polygons take polar angles anywhere in
/// [3, 177]; tame ones stay within 25 degrees of a random base in [15, 140].
SwingPolygon RandomPolygon(std::mt19937_64& rng, int n, bool wild);
SwingEllipse RandomEllipse(std::mt19937_64& rng);
/// Identity half the time, else uniform on S^3 (rounded to float).
WireQuat RandomFrame(std::mt19937_64& rng);
/// Polygon (3..64 vertices), ellipse or none; twist range or none; random
/// frames.
JointLimitSpec RandomJoint(std::mt19937_64& rng, const std::string& name);
LimitSetSpec RandomSet(std::mt19937_64& rng, int joints);

ref::Quat UniformQuat(std::mt19937_64& rng);
/// A rotation whose swing and/or twist lies within a random, mostly tiny,
/// distance (log-uniform 1e-7..3 degrees, either side) of the limit.
ref::Quat NearBoundaryQuat(std::mt19937_64& rng, const JointLimitSpec& joint);
/// 60% uniform, 40% near the boundary; random overall sign.
ref::Quat MixedQuat(std::mt19937_64& rng, const JointLimitSpec& joint);

std::array<float, 4> ToFloat(const ref::Quat& q);
ref::Quat FromFloat(const float* q);
std::array<double, 4> ToDouble(const float* q);

/// A batch of frame-major rotations for `set`, from MixedQuat.
std::vector<float> RandomBatch(std::mt19937_64& rng, const LimitSetSpec& set,
                               size_t frames);

std::shared_ptr<const CompiledLimitSet> CompileOrDie(const LimitSetSpec& spec);

// ---------------------------------------------------------------------------
// Running a batch.

/// Which optional outputs to request.
struct Outputs {
  bool excess = true;
  bool clamped = true;
  bool in_place = false;  ///< clamped aliases a copy of the input
};

struct BatchResult {
  uint32_t frames_outside = 0;
  std::vector<uint8_t> status;
  std::vector<float> swing_excess;  ///< empty unless requested
  std::vector<float> twist_excess;
  std::vector<float> clamped;
};

BatchResult RunBatch(const CompiledLimitSet& set, const std::vector<float>& in,
                     size_t frames, Projection projection,
                     Outputs outputs = {});

/// A random limit set with a batch for it and the reference's answers for
/// both projections.
struct RandomCase {
  LimitSetSpec spec;
  std::shared_ptr<const CompiledLimitSet> set;
  size_t frames = 0;
  std::vector<float> in;
  /// The reference's answers for `in` under `p`, computed on first use (the
  /// NEAREST ones cost most of a test's time; not every test needs them).
  /// After a change of `in`, Forget() them.
  const std::vector<ref::Result>& For(Projection p) const;
  void Forget() { radial_.clear(), nearest_.clear(); }

 private:
  mutable std::vector<ref::Result> radial_, nearest_;
};

/// The seeded random cases shared by every fast path (built once): sets of
/// one joint with many frames, of 2..40 joints, and of 64..256 joints with a
/// few frames.
const std::vector<RandomCase>& RandomCases();

// ---------------------------------------------------------------------------
// Comparison with the reference.

/// How much the reference's answer moves under input perturbations of
/// kPerturbation (max over a few random directions).
struct Sensitivity {
  double clamped_deg = 0.0;
  double swing_excess_deg = 0.0;
  double twist_excess_deg = 0.0;
  double swing_distance_deg = 0.0;
  double twist_distance_deg = 0.0;
};
Sensitivity ReferenceSensitivity(const JointLimitSpec& joint,
                                 const std::array<double, 4>& q,
                                 Projection projection);

/// True when the input's swing or the reference's clamped swing is within
/// kHalfTurnBandDeg of 180 degrees.
bool NearHalfTurn(const JointLimitSpec& joint, const ref::Result& r);

/// Whether `q` (a kernel output) is valid by the reference, allowing the
/// verdict band (widened by the reference's sensitivity at q).
::testing::AssertionResult ValidByReference(const JointLimitSpec& joint,
                                            const float* q);

/// One kernel answer for one rotation.
struct KernelAnswer {
  uint8_t status = 0;
  const float* swing_excess = nullptr;  ///< null when not requested
  const float* twist_excess = nullptr;
  const float* clamped = nullptr;
};

/// Checks one kernel answer against the reference `r` for input `q`, with
/// every rule of the accuracy budget: exact hygiene bits; verdicts equal except
/// within the verdict band; excesses and clamped rotation within kAccuracyDeg
/// (widened only by the problem's sensitivity); valid inputs unchanged;
/// outputs unit, finite and in the input's hemisphere; near a half-turn swing
/// only validity and finiteness.
::testing::AssertionResult MatchesReference(const JointLimitSpec& joint,
                                            const float* q,
                                            Projection projection,
                                            const ref::Result& r,
                                            const KernelAnswer& k);

/// A readable one-line description of a joint limit, for failure messages.
std::string Describe(const JointLimitSpec& joint);
std::string Describe(const float* q);

}  // namespace jointlimits::testing

#endif  // JOINTLIMITS_TESTS_CORE_TEST_SUPPORT_H_
