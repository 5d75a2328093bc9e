// Every fast path (each SIMD target and the forced-scalar mode) against the
// double-precision reference, on seeded random limits and rotations.
#include <algorithm>
#include <cstring>
#include <limits>
#include <map>
#include <string>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "test_support.h"

namespace jointlimits::testing {
namespace {

class FastPathTest : public FastPathFixture {};

/// The kind of a MatchesReference failure: the words after "problem: " up to
/// the first number, with the projection.
std::string ProblemKind(const std::string& message) {
  const size_t at = message.find("problem: ");
  std::string kind = at == std::string::npos ? message : message.substr(at + 9);
  kind = kind.substr(0, kind.find_first_of("0123456789("));
  const bool nearest = message.find(" NEAREST\n") != std::string::npos;
  return kind + (nearest ? "[NEAREST]" : "[RADIAL]");
}

TEST(FastPaths, AtLeastOneSimdTargetIsAvailable) {
  EXPECT_FALSE(AvailableSimdTargets().empty());
}

TEST_P(FastPathTest, ForcingTheTargetTakesEffect) {
  if (GetParam().scalar) {
    ScopedFastPath path(GetParam());
    const std::string active = ActiveSimdTarget();
    EXPECT_THAT(active, ::testing::AnyOf("EMU128", "SCALAR"));
    return;
  }
  ScopedFastPath path(GetParam());
  EXPECT_STREQ(ActiveSimdTarget(), SimdTargetName(GetParam().target));
}

/// The output variants every batch runs with.
const Outputs kVariants[] = {
    {.excess = true, .clamped = true, .in_place = false},
    {.excess = false, .clamped = false, .in_place = false},
    {.excess = true, .clamped = false, .in_place = false},
    {.excess = false, .clamped = true, .in_place = true},
};

TEST_P(FastPathTest, RandomLimitsAndRotationsMatchTheReference) {
  const std::vector<RandomCase>& cases = RandomCases();
  ASSERT_FALSE(cases.empty());
  ScopedFastPath path(GetParam());
  size_t checked = 0, failures = 0;
  std::map<std::string, size_t> kinds;  // failures by kind of problem
  for (const RandomCase& c : cases) {
    const size_t joints = c.spec.joints.size();
    for (Projection p : {Projection::kRadial, Projection::kNearest}) {
      const std::vector<ref::Result>& want = c.For(p);
      for (const Outputs& o : kVariants) {
        const BatchResult got = RunBatch(*c.set, c.in, c.frames, p, o);
        for (size_t e = 0; e < c.frames * joints; ++e) {
          KernelAnswer k;
          k.status = got.status[e];
          if (o.excess) {
            k.swing_excess = &got.swing_excess[e];
            k.twist_excess = &got.twist_excess[e];
          }
          if (!got.clamped.empty()) k.clamped = &got.clamped[4 * e];
          ++checked;
          auto m = MatchesReference(c.spec.joints[e % joints], &c.in[4 * e], p,
                                    want[e], k);
          if (!m) ++kinds[ProblemKind(m.message())];
          if (!m && ++failures <= 12) {
            ADD_FAILURE() << "frame " << e / joints << " of " << c.frames
                          << ", joint " << e % joints << " of " << joints
                          << " (excess " << o.excess << ", clamped "
                          << o.clamped << ", in place " << o.in_place
                          << "): " << m.message();
          }
        }
      }
    }
  }
  std::string summary;
  for (const auto& [kind, n] : kinds) {
    summary += absl::StrCat("\n  ", n, " x ", kind);
  }
  EXPECT_EQ(failures, 0u) << "of " << checked << " answers:" << summary;
}

/// Every fifth quaternion of `in` made a hygiene case in turn: scaled up
/// or down (renormalized), a NaN or infinite component, zero, or below
/// kMinNorm (invalid).
std::vector<float> WithHygieneCases(std::vector<float> in) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (size_t e = 2, k = 0; 4 * e < in.size(); e += 5, ++k) {
    float* q = &in[4 * e];
    switch (k % 6) {
      case 0:
        for (int c = 0; c < 4; ++c) q[c] *= 2.5f;
        break;
      case 1:
        for (int c = 0; c < 4; ++c) q[c] *= 1e-3f;
        break;
      case 2:
        q[1] = nan;
        break;
      case 3:
        q[3] = -inf;
        break;
      case 4:
        q[0] = q[1] = q[2] = q[3] = 0.0f;
        break;
      default:
        for (int c = 0; c < 4; ++c) q[c] *= 1e-7f;
        break;
    }
  }
  return in;
}

/// Calls of few quaternions, as engines and IK solvers make (one joint at a
/// time, one frame at a time): the small-call path (at most 4 quaternions)
/// and the batch loops just above it (one to two full vectors of any
/// target, with their tails). One-joint sets in calls of 1 to 33
/// quaternions, sets of 2 to 4 joints in calls of 1 to 3 frames; every
/// output variant (in-place clamp among them), both projections, unit and
/// hygiene inputs; every answer against the reference, and the returned
/// count of violating frames against the status bytes.
TEST_P(FastPathTest, FewQuaternionsPerCallMatchTheReference) {
  ScopedFastPath path(GetParam());
  size_t checked = 0, failures = 0, calls = 0;
  for (const RandomCase& c : RandomCases()) {
    const size_t joints = c.spec.joints.size();
    if (joints > 4) continue;
    const size_t n = std::min<size_t>(c.frames * joints, 72) / joints * joints;
    const std::vector<float> all =
        WithHygieneCases({c.in.begin(), c.in.begin() + 4 * n});
    for (Projection p : {Projection::kRadial, Projection::kNearest}) {
      std::vector<ref::Result> want;
      for (size_t e = 0; e < n; ++e) {
        want.push_back(
            ref::Evaluate(c.spec.joints[e % joints], ToDouble(&all[4 * e]), p));
      }
      // One joint: 1 to 9 quaternions, and one and two vectors of 8 and 16
      // lanes with one more and one fewer; more joints: 1 to 3 frames.
      std::vector<size_t> frame_counts = {1, 2, 3};
      if (joints == 1) {
        frame_counts = {1, 2, 3, 4, 5, 6, 7, 8, 9, 15, 16, 17, 31, 32, 33};
      }
      for (size_t frames : frame_counts) {
        const size_t per_call = frames * joints;
        for (const Outputs& o : kVariants) {
          for (size_t e0 = 0; e0 + per_call <= n; e0 += per_call) {
            const std::vector<float> in(all.begin() + 4 * e0,
                                        all.begin() + 4 * (e0 + per_call));
            const BatchResult got = RunBatch(*c.set, in, frames, p, o);
            ++calls;
            uint32_t outside = 0;
            for (size_t f = 0; f < frames; ++f) {
              bool any = false;
              for (size_t j = 0; j < joints; ++j) {
                any = any || (got.status[f * joints + j] & kStatusOutside);
              }
              outside += any;
            }
            if (got.frames_outside != outside && ++failures <= 12) {
              ADD_FAILURE() << per_call << " per call from " << e0 << ": "
                            << got.frames_outside << " violating frames, "
                            << outside << " by the status bytes";
            }
            for (size_t l = 0; l < per_call; ++l) {
              const size_t e = e0 + l;
              KernelAnswer a;
              a.status = got.status[l];
              if (o.excess) {
                a.swing_excess = &got.swing_excess[l];
                a.twist_excess = &got.twist_excess[l];
              }
              if (!got.clamped.empty()) a.clamped = &got.clamped[4 * l];
              ++checked;
              auto m = MatchesReference(c.spec.joints[e % joints], &all[4 * e],
                                        p, want[e], a);
              if (!m && ++failures <= 12) {
                ADD_FAILURE()
                    << per_call << " per call, quaternion " << e << ", joints "
                    << joints << " (excess " << o.excess << ", clamped "
                    << o.clamped << ", in place " << o.in_place
                    << "): " << m.message();
              }
            }
          }
        }
      }
    }
  }
  EXPECT_GT(calls, 0u);
  EXPECT_EQ(failures, 0u) << "of " << checked << " answers in " << calls
                          << " calls";
}

TEST_P(FastPathTest, ReturnsTheNumberOfFramesWithAJointOutside) {
  ScopedFastPath path(GetParam());
  for (const RandomCase& c : RandomCases()) {
    const size_t joints = c.spec.joints.size();
    const BatchResult got =
        RunBatch(*c.set, c.in, c.frames, Projection::kRadial, {});
    uint32_t want = 0;
    for (size_t f = 0; f < c.frames; ++f) {
      bool any = false;
      for (size_t j = 0; j < joints; ++j) {
        any = any || (got.status[f * joints + j] & kStatusOutside);
      }
      want += any;
    }
    EXPECT_EQ(got.frames_outside, want);
  }
}

TEST_P(FastPathTest, ZeroFramesWritesNothing) {
  ScopedFastPath path(GetParam());
  const RandomCase& c = RandomCases().front();
  uint8_t status = 0x5a;
  float excess = 7.0f, clamped[4] = {1, 2, 3, 4};
  EvalInput in{c.in.data(), 0, Projection::kRadial};
  EvalOutput out{&status, &excess, &excess, clamped};
  EXPECT_EQ(c.set->Evaluate(in, out), 0u);
  EXPECT_EQ(status, 0x5a);
  EXPECT_EQ(excess, 7.0f);
  EXPECT_EQ(clamped[3], 4.0f);
}

INSTANTIATE_TEST_SUITE_P(AllPaths, FastPathTest,
                         ::testing::ValuesIn(AllFastPaths()), FastPathTestName);

}  // namespace
}  // namespace jointlimits::testing
