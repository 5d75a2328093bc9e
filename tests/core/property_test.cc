// Seeded property tests of every fast path: idempotent
// clamp, valid clamped outputs, valid inputs unchanged, q ~ -q, unit finite
// outputs, NEAREST never farther than RADIAL, and output options that do not
// change the answer.
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "gtest/gtest.h"
#include "test_support.h"

namespace jointlimits::testing {
namespace {

class PropertyTest : public FastPathFixture {};

constexpr Projection kProjections[] = {Projection::kRadial,
                                       Projection::kNearest};

double MaxComponentDiff(const float* a, const float* b) {
  double d = 0;
  for (int i = 0; i < 4; ++i) d = std::max(d, std::abs(double{a[i]} - b[i]));
  return d;
}

/// The swing direction a' = R(q_c) z of a joint rotation, in double.
ref::Vec3 SwingDirection(const JointLimitSpec& j, const float* q) {
  const ref::Quat qc =
      ref::ConstraintRotation(j, ref::Normalized(FromFloat(q)));
  return ref::Rotate(qc, {0, 0, 1});
}

TEST_P(PropertyTest, ClampIsIdempotentAndItsOutputIsValid) {
  ScopedFastPath path(GetParam());
  size_t failures = 0;
  for (const RandomCase& c : RandomCases()) {
    const size_t joints = c.spec.joints.size();
    for (Projection p : kProjections) {
      const BatchResult once = RunBatch(*c.set, c.in, c.frames, p);
      const BatchResult twice = RunBatch(*c.set, once.clamped, c.frames, p);
      for (size_t e = 0; e < c.frames * joints; ++e) {
        const JointLimitSpec& j = c.spec.joints[e % joints];
        const float* c1 = &once.clamped[4 * e];
        const float* c2 = &twice.clamped[4 * e];
        if (once.status[e] & kStatusInvalidInput) continue;  // rest pose
        if (twice.status[e] & kStatusOutside) {
          // Rounding may leave the first clamp a hair outside; then it must
          // be within the band, and the second clamp may move it only a hair.
          auto valid = ValidByReference(j, c1);
          const double moved =
              ref::RotationAngleDeg(FromFloat(c1), FromFloat(c2));
          const bool too_far =
              !NearHalfTurn(j, c.For(p)[e]) && moved > kVerdictBandDeg &&
              moved > kSensitivityFactor *
                          ReferenceSensitivity(j, ToDouble(c1), p).clamped_deg;
          if ((!valid || too_far) && ++failures <= 10) {
            ADD_FAILURE() << "joint " << Describe(j) << " input "
                          << Describe(&c.in[4 * e]) << " clamp " << Describe(c1)
                          << " re-clamp " << Describe(c2) << " moved " << moved
                          << " deg; " << valid.message();
          }
        } else if (MaxComponentDiff(c1, c2) > 1e-6 && ++failures <= 10) {
          ADD_FAILURE() << "joint " << Describe(j) << ": a valid clamp output "
                        << Describe(c1) << " changed to " << Describe(c2);
        }
      }
    }
  }
  EXPECT_EQ(failures, 0u);
}

/// Anatomical limits (convex-ish polygons, ellipses down to 10 degrees,
/// twist ranges, joint frames), as a skeleton's: 6 joints.
LimitSetSpec AnatomicalSet() {
  LimitSetSpec s;
  s.name = "anatomical";
  auto polygon = [](std::vector<KeyOrientation> v) {
    return SwingPolygon{std::move(v)};
  };
  JointLimitSpec shoulder{
      "shoulder",
      {},
      {},
      polygon({{95, 0}, {120, 60}, {80, 140}, {40, 200}, {30, 270}, {60, 320}}),
      TwistRange{-60, 90}};
  JointLimitSpec elbow{
      "elbow", {}, {}, SwingEllipse{10, 145}, TwistRange{-80, 80}};
  JointLimitSpec wrist{
      "wrist", {}, {}, SwingEllipse{70, 25}, TwistRange{-5, 5}};
  // Hip and knee with frames: 30 degrees about x, and 90 about y.
  JointLimitSpec hip{"hip",
                     {0.258819f, 0, 0, 0.9659258f},
                     {},
                     polygon({{120, 0}, {90, 90}, {30, 180}, {45, 270}}),
                     TwistRange{-40, 45}};
  JointLimitSpec knee{"knee",
                      {},
                      {0, 0.7071068f, 0, 0.7071068f},
                      SwingEllipse{140, 5},
                      TwistRange{-10, 10}};
  JointLimitSpec neck{"neck",
                      {0, 0, 0.3826834f, 0.9238795f},
                      {0.2588190f, 0, 0, 0.9659258f},
                      polygon({{50, 10}, {45, 100}, {60, 190}, {45, 280}}),
                      TwistRange{-70, 70}};
  s.joints = {shoulder, elbow, wrist, hip, knee, neck};
  return s;
}

/// What a client re-checking a clamped rotation sees: the part that was
/// clamped (swing, twist) is inside, exactly, not just within rounding. The
/// kernel aims a hair inside (kernel-inl.h, kInwardBias; the clamp ends in
/// compile.cc) so that float rounding of the output cannot leave it outside.
/// Without the aim, 57% of these clamped parts re-check outside (by ~1e-6
/// degrees). With it, anatomical limits leave at most 1 in 2000 outside:
/// the kernel's own verdict error (~1e-5 degrees where the boundary is
/// steep against the meridian, as the 10 x 145 degree elbow ellipse) can
/// still exceed the aim, which stays below the 1e-4 degree accuracy budget.
/// On the random (often steep, zig-zag) polygons the share is printed.
TEST_P(PropertyTest, AClampedPartRechecksInside) {
  ScopedFastPath path(GetParam());
  std::mt19937_64 rng(77);
  const LimitSetSpec spec = AnatomicalSet();
  const auto set = *CompiledLimitSet::Compile(spec);
  const size_t J = spec.joints.size();
  size_t clamped = 0, failures = 0;
  std::string examples;
  for (int round = 0; round < 4; ++round) {
    const size_t frames = 4000;
    const std::vector<float> in = RandomBatch(rng, spec, frames);
    for (Projection p : kProjections) {
      const BatchResult once = RunBatch(*set, in, frames, p);
      const BatchResult again = RunBatch(*set, once.clamped, frames, p);
      for (size_t e = 0; e < frames * J; ++e) {
        const uint8_t was = once.status[e] & kStatusOutside;
        if (!was || (once.status[e] & kStatusInvalidInput)) continue;
        const JointLimitSpec& j = spec.joints[e % J];
        // The swing angle psi of the input, as the reference computes it
        // (its whole Evaluate, NEAREST's boundary search included, is not
        // needed here).
        const ref::Quat q_c = ref::ConstraintRotation(
            j, ref::Normalized(ref::FromXyzw(ToDouble(&in[4 * e]))));
        if (ref::Decompose(q_c).psi_deg >= 180.0 - kHalfTurnBandDeg) continue;
        ++clamped;
        if ((again.status[e] & was) && ++failures <= 3) {
          const ref::Result r =
              ref::Evaluate(j, ToDouble(&once.clamped[4 * e]), p);
          examples +=
              "\n  joint " + Describe(j) + " input " + Describe(&in[4 * e]) +
              " clamped to " + Describe(&once.clamped[4 * e]) + " (status " +
              std::to_string(was) + ") re-checks with status " +
              std::to_string(again.status[e]) + "; reference swing distance " +
              std::to_string(r.swing_distance_deg) + ", twist distance " +
              std::to_string(r.twist_distance_deg) + " deg";
        }
      }
    }
  }
  EXPECT_GT(clamped, 10000u);  // the property was exercised
  std::printf(
      "[ re-check ] anatomical limits: %zu of %zu clamped parts re-check "
      "outside\n",
      failures, clamped);
  EXPECT_LE(failures, clamped / 2000)
      << "of " << clamped << " clamped rotations" << examples;

  // The random limit sets: counted, printed, not asserted.
  size_t random_clamped = 0, random_outside = 0;
  for (const RandomCase& c : RandomCases()) {
    const size_t joints = c.spec.joints.size();
    for (Projection p : kProjections) {
      const BatchResult once = RunBatch(*c.set, c.in, c.frames, p);
      const BatchResult again = RunBatch(*c.set, once.clamped, c.frames, p);
      for (size_t e = 0; e < c.frames * joints; ++e) {
        const uint8_t was = once.status[e] & kStatusOutside;
        if (!was || (once.status[e] & kStatusInvalidInput)) continue;
        ++random_clamped;
        random_outside += (again.status[e] & was) != 0;
      }
    }
  }
  std::printf(
      "[ re-check ] random limit sets: %zu of %zu clamped parts re-check "
      "outside\n",
      random_outside, random_clamped);
}

TEST_P(PropertyTest, ValidInputsComeBackUnchanged) {
  ScopedFastPath path(GetParam());
  size_t valid = 0, failures = 0;
  for (const RandomCase& c : RandomCases()) {
    for (Projection p : kProjections) {
      const BatchResult r = RunBatch(*c.set, c.in, c.frames, p);
      for (size_t e = 0; e < r.status.size(); ++e) {
        if (r.status[e] != 0) continue;
        ++valid;
        if (MaxComponentDiff(&c.in[4 * e], &r.clamped[4 * e]) > 1e-6 &&
            ++failures <= 10) {
          ADD_FAILURE() << Describe(&c.in[4 * e]) << " came back as "
                        << Describe(&r.clamped[4 * e]);
        }
      }
    }
  }
  EXPECT_GT(valid, 1000u);  // the property was exercised
  EXPECT_EQ(failures, 0u);
}

TEST_P(PropertyTest, NegatedInputGivesTheSameVerdictAndRotation) {
  ScopedFastPath path(GetParam());
  size_t failures = 0;
  for (const RandomCase& c : RandomCases()) {
    const size_t joints = c.spec.joints.size();
    std::vector<float> neg = c.in;
    for (float& v : neg) v = -v;
    for (Projection p : kProjections) {
      const BatchResult a = RunBatch(*c.set, c.in, c.frames, p);
      const BatchResult b = RunBatch(*c.set, neg, c.frames, p);
      for (size_t e = 0; e < a.status.size(); ++e) {
        const JointLimitSpec& j = c.spec.joints[e % joints];
        const ref::Result& r = c.For(p)[e];
        std::string problem;
        const uint8_t differs = a.status[e] ^ b.status[e];
        if ((differs & kStatusSwingOutside) &&
            std::abs(r.swing_distance_deg) > kVerdictBandDeg) {
          problem = "swing verdicts differ";
        } else if ((differs & kStatusTwistOutside) &&
                   std::abs(r.twist_distance_deg) > kVerdictBandDeg) {
          problem = "twist verdicts differ";
        } else if (differs & ~kStatusOutside) {
          problem = "hygiene bits differ";
        } else if (!differs && !NearHalfTurn(j, r)) {
          const double angle = ref::RotationAngleDeg(
              FromFloat(&a.clamped[4 * e]), FromFloat(&b.clamped[4 * e]));
          const double excess =
              std::max(std::abs(a.swing_excess[e] - b.swing_excess[e]),
                       std::abs(a.twist_excess[e] - b.twist_excess[e]));
          const Sensitivity s =
              angle > kAccuracyDeg || excess > kAccuracyDeg
                  ? ReferenceSensitivity(j, ToDouble(&c.in[4 * e]), p)
                  : Sensitivity{};
          if (angle >
              std::max(kAccuracyDeg, 2 * kSensitivityFactor * s.clamped_deg)) {
            problem = "clamped rotations differ by " + std::to_string(angle);
          } else if (excess >
                     std::max(kAccuracyDeg, 2 * kSensitivityFactor *
                                                std::max(s.swing_excess_deg,
                                                         s.twist_excess_deg))) {
            problem = "excesses differ by " + std::to_string(excess);
          }
        }
        // Each output lies in its own input's hemisphere.
        if (problem.empty() && !(b.status[e] & kStatusInvalidInput) &&
            (b.status[e] & kStatusOutside) &&
            ref::Dot(FromFloat(&b.clamped[4 * e]), FromFloat(&neg[4 * e])) <
                -1e-6) {
          problem = "clamped(-q) is not in -q's hemisphere";
        }
        if (!problem.empty() && ++failures <= 10) {
          ADD_FAILURE() << problem << ": joint " << Describe(j) << " q "
                        << Describe(&c.in[4 * e]) << " status "
                        << int{a.status[e]} << " vs " << int{b.status[e]}
                        << ", clamped " << Describe(&a.clamped[4 * e]) << " vs "
                        << Describe(&b.clamped[4 * e]);
        }
      }
    }
  }
  EXPECT_EQ(failures, 0u);
}

/// The random cases with every rotation scaled by 10^U(-46, 38.5) and one in
/// eight given a NaN, +-Inf, FLT_MAX, denormal or zero component (built
/// once; the reference's answers on first use).
const std::vector<RandomCase>& GarbageCases() {
  static const std::vector<RandomCase>* cases = [] {
    auto* v = new std::vector<RandomCase>(RandomCases());
    std::mt19937_64 rng(99);
    std::uniform_real_distribution<double> exponent(-46, 38.5);
    const float kSpecial[] = {std::numeric_limits<float>::quiet_NaN(),
                              std::numeric_limits<float>::infinity(),
                              -std::numeric_limits<float>::infinity(),
                              std::numeric_limits<float>::max(),
                              std::numeric_limits<float>::denorm_min(),
                              0.0f,
                              -0.0f};
    for (RandomCase& c : *v) {
      for (size_t e = 0; e < c.in.size() / 4; ++e) {
        float* q = &c.in[4 * e];
        const double scale = std::pow(10.0, exponent(rng));
        for (int i = 0; i < 4; ++i) q[i] = static_cast<float>(q[i] * scale);
        if (rng() % 8 == 0) q[rng() % 4] = kSpecial[rng() % 7];
      }
      c.Forget();
    }
    return v;
  }();
  return *cases;
}

TEST_P(PropertyTest, OutputsAreUnitAndFiniteForAnyInput) {
  ScopedFastPath path(GetParam());
  size_t failures = 0;
  for (const RandomCase& c : GarbageCases()) {
    const std::vector<float>& in = c.in;
    const size_t joints = c.spec.joints.size();
    for (Projection p : kProjections) {
      const BatchResult r = RunBatch(*c.set, in, c.frames, p);
      for (size_t e = 0; e < r.status.size(); ++e) {
        const float* q = &r.clamped[4 * e];
        bool ok = std::isfinite(q[0]) && std::isfinite(q[1]) &&
                  std::isfinite(q[2]) && std::isfinite(q[3]) &&
                  std::isfinite(r.swing_excess[e]) &&
                  std::isfinite(r.twist_excess[e]);
        // Unit unless returned unchanged (valid, within the norm tolerance).
        const double n = std::sqrt(double{q[0]} * q[0] + double{q[1]} * q[1] +
                                   double{q[2]} * q[2] + double{q[3]} * q[3]);
        if (r.status[e] != 0) ok = ok && std::abs(n - 1.0) <= 1e-5;
        if (r.status[e] == 0) ok = ok && std::abs(n - 1.0) <= 1.001e-3;
        auto m = MatchesReference(
            c.spec.joints[e % joints], &in[4 * e], p, c.For(p)[e],
            {r.status[e], &r.swing_excess[e], &r.twist_excess[e], q});
        if ((!ok || !m) && ++failures <= 10) {
          ADD_FAILURE() << "input " << Describe(&in[4 * e]) << " status "
                        << int{r.status[e]} << " clamped " << Describe(q)
                        << " norm " << n << (m ? "" : m.message());
        }
      }
    }
  }
  EXPECT_EQ(failures, 0u);
}

TEST_P(PropertyTest, NearestMovesTheSwingNoFartherThanRadial) {
  ScopedFastPath path(GetParam());
  size_t compared = 0, strictly_closer = 0, failures = 0;
  for (const RandomCase& c : RandomCases()) {
    const size_t joints = c.spec.joints.size();
    const BatchResult radial =
        RunBatch(*c.set, c.in, c.frames, Projection::kRadial);
    const BatchResult nearest =
        RunBatch(*c.set, c.in, c.frames, Projection::kNearest);
    for (size_t e = 0; e < radial.status.size(); ++e) {
      const JointLimitSpec& j = c.spec.joints[e % joints];
      if (!(radial.status[e] & nearest.status[e] & kStatusSwingOutside)) {
        continue;
      }
      if (NearHalfTurn(j, c.For(Projection::kRadial)[e]) ||
          NearHalfTurn(j, c.For(Projection::kNearest)[e])) {
        continue;
      }
      const ref::Vec3 a = SwingDirection(j, &c.in[4 * e]);
      const double d_radial =
          ref::AngleBetweenDeg(a, SwingDirection(j, &radial.clamped[4 * e]));
      const double d_nearest =
          ref::AngleBetweenDeg(a, SwingDirection(j, &nearest.clamped[4 * e]));
      ++compared;
      strictly_closer += d_nearest + 1e-3 < d_radial;
      if (d_nearest > d_radial + kAccuracyDeg && ++failures <= 10) {
        ADD_FAILURE() << "joint " << Describe(j) << " q "
                      << Describe(&c.in[4 * e]) << ": NEAREST moved a' by "
                      << d_nearest << " deg, RADIAL by " << d_radial;
      }
    }
  }
  EXPECT_GT(compared, 1000u);
  EXPECT_GT(strictly_closer, 100u);  // NEAREST is not just RADIAL
  EXPECT_EQ(failures, 0u);
}

TEST_P(PropertyTest, OptionalOutputsAndInPlaceDoNotChangeTheAnswer) {
  ScopedFastPath path(GetParam());
  for (const RandomCase& c : RandomCases()) {
    for (Projection p : kProjections) {
      const BatchResult all = RunBatch(*c.set, c.in, c.frames, p);
      const BatchResult status_only = RunBatch(
          *c.set, c.in, c.frames, p, {.excess = false, .clamped = false});
      const BatchResult excess_only = RunBatch(
          *c.set, c.in, c.frames, p, {.excess = true, .clamped = false});
      const BatchResult in_place =
          RunBatch(*c.set, c.in, c.frames, p,
                   {.excess = true, .clamped = true, .in_place = true});
      EXPECT_EQ(all.frames_outside, status_only.frames_outside);
      EXPECT_EQ(all.status, status_only.status);
      EXPECT_EQ(all.status, excess_only.status);
      EXPECT_EQ(all.status, in_place.status);
      EXPECT_EQ(all.swing_excess, excess_only.swing_excess);
      EXPECT_EQ(all.twist_excess, excess_only.twist_excess);
      EXPECT_EQ(all.clamped, in_place.clamped);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllPaths, PropertyTest,
                         ::testing::ValuesIn(AllFastPaths()), FastPathTestName);

}  // namespace
}  // namespace jointlimits::testing
