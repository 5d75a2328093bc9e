// Curated edge cases on every fast path: identity, psi at 0 and near 180, t
// at +-180, w = 0, a' on a vertex and on an edge, huge and tiny norms, NaN
// and Inf. Each answer is checked against the reference (MatchesReference)
// and, where the model fixes it, against a hand-computed value.
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "test_support.h"

namespace jointlimits::testing {
namespace {

using Q = std::array<float, 4>;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

ref::Quat AboutX(double deg) { return ref::FromAxisAngleDeg({1, 0, 0}, deg); }
ref::Quat AboutY(double deg) { return ref::FromAxisAngleDeg({0, 1, 0}, deg); }
ref::Quat AboutZ(double deg) { return ref::FromAxisAngleDeg({0, 0, 1}, deg); }
Q F(const ref::Quat& q) { return ToFloat(q); }
Q Scaled(const ref::Quat& q, double s) {
  return {static_cast<float>(q.x * s), static_cast<float>(q.y * s),
          static_cast<float>(q.z * s), static_cast<float>(q.w * s)};
}
WireQuat Wire(const ref::Quat& q) {
  const Q f = F(q);
  return {f[0], f[1], f[2], f[3]};
}

JointLimitSpec Joint(SwingLimit swing, std::optional<TwistRange> twist = {}) {
  JointLimitSpec j;
  j.joint = "edge";
  j.swing = std::move(swing);
  j.twist = twist;
  return j;
}

/// Polar 45 at azimuths 45, 135, 225, 315: f(0) = atan(1/sqrt2) = 35.26439.
SwingPolygon Square() {
  return SwingPolygon{{{45, 45}, {45, 135}, {45, 225}, {45, 315}}};
}
constexpr double kSquareF0 = 35.26438968275466;

struct Answer {
  uint8_t status = 0;
  float swing_excess = 0;
  float twist_excess = 0;
  Q clamped{};
};

class EdgeCaseTest : public FastPathFixture {
 protected:
  /// Evaluates `qs` against `joint`, once as a one-joint set (one frame per
  /// rotation) and once as joint 2 of a five-joint set, checks every answer
  /// against the reference and returns those of the one-joint set.
  std::vector<Answer> Run(const JointLimitSpec& joint, const std::vector<Q>& qs,
                          Projection p = Projection::kRadial) {
    ScopedFastPath path(GetParam());
    std::vector<Answer> answers;
    for (int layout = 0; layout < 2; ++layout) {
      LimitSetSpec spec;
      spec.name = "edge";
      const size_t joints = layout == 0 ? 1 : 5, slot = layout == 0 ? 0 : 2;
      for (size_t i = 0; i < joints; ++i) {
        JointLimitSpec j = i == slot ? joint : Joint(SwingEllipse{30, 40});
        if (i != slot) j.joint = absl::StrCat("other_", i);
        spec.joints.push_back(j);
      }
      auto set = CompileOrDie(spec);
      if (set == nullptr) return {};
      std::vector<float> in;
      for (const Q& q : qs) {
        for (size_t i = 0; i < joints; ++i) {
          const Q v = i == slot ? q : Q{0, 0, 0, 1};
          in.insert(in.end(), v.begin(), v.end());
        }
      }
      const BatchResult r = RunBatch(*set, in, qs.size(), p);
      for (size_t f = 0; f < qs.size(); ++f) {
        const size_t e = f * joints + slot;
        const ref::Result want =
            ref::Evaluate(joint, ToDouble(qs[f].data()), p);
        EXPECT_TRUE(MatchesReference(joint, qs[f].data(), p, want,
                                     {r.status[e], &r.swing_excess[e],
                                      &r.twist_excess[e], &r.clamped[4 * e]}))
            << "layout " << layout << ", rotation " << f;
        if (layout == 0) {
          answers.push_back({r.status[e],
                             r.swing_excess[e],
                             r.twist_excess[e],
                             {r.clamped[4 * e], r.clamped[4 * e + 1],
                              r.clamped[4 * e + 2], r.clamped[4 * e + 3]}});
        }
      }
    }
    return answers;
  }
};

void ExpectRotation(const Q& got, const ref::Quat& want,
                    double tol_deg = kAccuracyDeg) {
  EXPECT_LE(ref::RotationAngleDeg(FromFloat(got.data()), want), tol_deg)
      << "got " << Describe(got.data()) << " want (" << want.x << ", " << want.y
      << ", " << want.z << ", " << want.w << ")";
}

/// Equal to float rounding, component by component.
void ExpectComponentsNear(const Q& got, const Q& want) {
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(got[i], want[i], 1e-6)
        << "got " << Describe(got.data()) << " want " << Describe(want.data());
  }
}

TEST_P(EdgeCaseTest, IdentityIsValidForEveryLimitShape) {
  for (const SwingLimit& s : {SwingLimit{SwingNone{}}, SwingLimit{Square()},
                              SwingLimit{SwingEllipse{10, 80}}}) {
    const auto a =
        Run(Joint(s, TwistRange{-5, 5}), {{0, 0, 0, 1}, {0, 0, 0, -1}});
    ASSERT_EQ(a.size(), 2u);
    for (const Answer& x : a) {
      EXPECT_EQ(x.status, 0);
      EXPECT_EQ(x.swing_excess, 0.0f);
      EXPECT_EQ(x.twist_excess, 0.0f);
    }
    // Unchanged to float rounding (and never flipped).
    ExpectRotation(a[0].clamped, ref::Quat{}, 1e-5);
    EXPECT_GT(a[0].clamped[3], 0.999999f);
    EXPECT_LT(a[1].clamped[3], -0.999999f);
  }
}

TEST_P(EdgeCaseTest, PureTwistAtPsiZero) {
  const auto a = Run(Joint(SwingEllipse{40, 20}, TwistRange{-30, 30}),
                     {F(AboutZ(50)), F(AboutZ(-50)), F(AboutZ(10))});
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a[0].status, kStatusTwistOutside);
  EXPECT_NEAR(a[0].twist_excess, 20, kAccuracyDeg);
  ExpectRotation(a[0].clamped, AboutZ(30));
  EXPECT_EQ(a[1].status, kStatusTwistOutside);
  ExpectRotation(a[1].clamped, AboutZ(-30));
  EXPECT_EQ(a[2].status, 0);
}

TEST_P(EdgeCaseTest, ThirtyAboutXAgainstAnEllipse) {
  // f(-90) = b = 20: 10 out; both projections give R_x(20).
  for (Projection p : {Projection::kRadial, Projection::kNearest}) {
    const auto a = Run(Joint(SwingEllipse{40, 20}), {F(AboutX(30))}, p);
    ASSERT_EQ(a.size(), 1u);
    EXPECT_EQ(a[0].status, kStatusSwingOutside);
    EXPECT_NEAR(a[0].swing_excess, 10, kAccuracyDeg);
    ExpectRotation(a[0].clamped, AboutX(20));
  }
}

TEST_P(EdgeCaseTest, SquarePolygonAlongAnEdgeMidpointMeridian) {
  const auto a = Run(Joint(Square()), {F(AboutX(50)), F(AboutY(-50))});
  ASSERT_EQ(a.size(), 2u);
  for (const Answer& x : a) {
    EXPECT_EQ(x.status, kStatusSwingOutside);
    EXPECT_NEAR(x.swing_excess, 50 - kSquareF0, kAccuracyDeg);
  }
  ExpectRotation(a[0].clamped, AboutX(kSquareF0));
  ExpectRotation(a[1].clamped, AboutY(-kSquareF0));
}

TEST_P(EdgeCaseTest, TwistWrapAroundGoesToTheNearEnd) {
  // t = 175 with [-150, 100]: 35 out toward -150, not 75 toward 100.
  const ref::Quat q = AboutZ(175);
  const auto a = Run(Joint(SwingNone{}, TwistRange{-150, 100}), {F(q)});
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].status, kStatusTwistOutside);
  EXPECT_NEAR(a[0].twist_excess, 35, kAccuracyDeg);
  ExpectRotation(a[0].clamped, AboutZ(-150));
  EXPECT_GE(ref::Dot(FromFloat(a[0].clamped.data()), q), 0.0);
}

TEST_P(EdgeCaseTest, TwistAtPlusMinus180TiesToAPlainClamp) {
  // (0, 0, +-1, 0) is t = 180, 10 from both ends of [-170, 170]; on a tie the
  // end a plain clamp of t = 180 gives: 170.
  const auto a = Run(Joint(SwingNone{}, TwistRange{-170, 170}),
                     {{0, 0, 1, 0}, {0, 0, -1, 0}});
  ASSERT_EQ(a.size(), 2u);
  for (const Answer& x : a) {
    EXPECT_EQ(x.status, kStatusTwistOutside);
    EXPECT_NEAR(x.twist_excess, 10, kAccuracyDeg);
    ExpectRotation(x.clamped, AboutZ(170));
  }
  // t = 180 is -180, an end of [-180, 0]: on the boundary (either verdict,
  // checked by Run against the reference) and in [-180, 180] always valid.
  // Ruled inside: t = 180 is the angle -180, which starts the range.
  const auto start = Run(Joint(SwingNone{}, TwistRange{-180, 0}),
                         {{0, 0, 1, 0}, {0, 0, -1, 0}});
  ASSERT_EQ(start.size(), 2u);
  EXPECT_EQ(start[0].status, 0);
  EXPECT_EQ(start[1].status, 0);
  const auto full = Run(Joint(SwingNone{}, TwistRange{-180, 180}),
                        {{0, 0, 1, 0}, {0, 0, -1, 0}});
  ASSERT_EQ(full.size(), 2u);
  EXPECT_EQ(full[0].status, 0);
  EXPECT_EQ(full[1].status, 0);
}

TEST_P(EdgeCaseTest, TwistRangeEndsNear180) {
  // Near t = +-180 the cosine of t is flat; the verdict must still be right
  // beyond the 1e-3 degree band. Ends within a degree of +-180, rotations 2e-3
  // and 5e-3 degrees either side of them, with and without a swing.
  for (double end : {179.5, 179.9, 179.99, -179.5, -179.9}) {
    const TwistRange range =
        end > 0 ? TwistRange{-60, end} : TwistRange{end, 60};
    for (double off : {2e-3, 5e-3}) {
      const double out = end > 0 ? end + off : end - off;
      const double in = end > 0 ? end - off : end + off;
      const std::vector<Q> qs = {
          F(AboutZ(out)), F(AboutZ(in)),
          F(ref::Multiply(ref::SwingFromPolar(30, 70), AboutZ(out))),
          F(ref::Multiply(ref::SwingFromPolar(30, 70), AboutZ(in)))};
      SCOPED_TRACE(::testing::Message() << "end " << end << " offset " << off);
      const auto a = Run(Joint(SwingEllipse{40, 40}, range), qs);
      ASSERT_EQ(a.size(), 4u);
      for (int i : {0, 2}) {
        EXPECT_EQ(a[i].status, kStatusTwistOutside) << "rotation " << i;
        EXPECT_NEAR(a[i].twist_excess, off, kAccuracyDeg);
      }
      EXPECT_EQ(a[1].status, 0);
      EXPECT_EQ(a[3].status, 0);
    }
  }
}

TEST_P(EdgeCaseTest, WZeroWithTwist) {
  // q = (0.6, 0, 0.8, 0): twist (0, 0, 1, 0), t = 180; swing = q twist^-1 =
  // (0, 0.6, 0, 0.8), 2 atan(0.75) = 73.74 deg about +y, so a' at azimuth 0.
  // A 60-degree cone and [-90, 100]: clamp to R_y(60) R_z(100).
  const Q q = {0.6f, 0.0f, 0.8f, 0.0f};
  const Q minus_q = {-0.6f, -0.0f, -0.8f, -0.0f};
  const auto a =
      Run(Joint(SwingEllipse{60, 60}, TwistRange{-90, 100}), {q, minus_q});
  ASSERT_EQ(a.size(), 2u);
  const double psi = 2 * std::atan(0.75) * ref::kDegPerRad;
  for (const Answer& x : a) {
    EXPECT_EQ(x.status, kStatusSwingOutside | kStatusTwistOutside);
    EXPECT_NEAR(x.swing_excess, psi - 60, kAccuracyDeg);
    EXPECT_NEAR(x.twist_excess, 80, kAccuracyDeg);
    ExpectRotation(x.clamped, ref::Multiply(AboutY(60), AboutZ(100)));
  }
  EXPECT_GE(ref::Dot(FromFloat(a[0].clamped.data()), FromFloat(q.data())), 0);
  EXPECT_GE(ref::Dot(FromFloat(a[1].clamped.data()), FromFloat(minus_q.data())),
            0);
}

TEST_P(EdgeCaseTest, SwingNearAndAtAHalfTurn) {
  // Within 0.01 degree of a half turn Run checks validity and finiteness.
  const std::vector<Q> qs = {F(AboutX(179.995)),
                             F(AboutY(179.9999)),
                             F(AboutX(-179.99999)),
                             {1, 0, 0, 0},
                             {0, 1, 0, 0},
                             {0.6f, 0.8f, 0, 0},
                             F(ref::Multiply(AboutX(179.995), AboutZ(120)))};
  for (Projection p : {Projection::kRadial, Projection::kNearest}) {
    Run(Joint(SwingEllipse{60, 30}, TwistRange{-45, 45}), qs, p);
    Run(Joint(Square(), TwistRange{10, 20}), qs, p);
    Run(Joint(SwingNone{}, TwistRange{-45, 45}), qs, p);
    Run(Joint(SwingPolygon{{{170, 0}, {175, 100}, {172, 200}, {178, 300}}}), qs,
        p);
  }
}

TEST_P(EdgeCaseTest, ExactHalfTurnSwingKeepsItsAxis) {
  // (1, 0, 0, 0) is psi = 180 with swing axis +x, so alpha = 0 - 90 = -90
  // (the limit of R_x(theta) as theta -> 180); f(-90) = 30 on a 60 x 30
  // ellipse, so RADIAL gives R_x(30). The twist is the identity (w = z = 0).
  const auto a = Run(Joint(SwingEllipse{60, 30}), {{1, 0, 0, 0}, {0, 1, 0, 0}});
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].status, kStatusSwingOutside);
  EXPECT_NEAR(a[0].swing_excess, 150, kAccuracyDeg);
  ExpectRotation(a[0].clamped, AboutX(30));
  // (0, 1, 0, 0): axis +y, alpha = 0, f(0) = 60: R_y(60).
  EXPECT_NEAR(a[1].swing_excess, 120, kAccuracyDeg);
  ExpectRotation(a[1].clamped, AboutY(60));
}

/// A polygon with vertex 2 placed exactly (in double) at a'(q) of float q.
JointLimitSpec PolygonThroughVertex(const Q& q) {
  const ref::Vec3 a =
      ref::Rotate(ref::Normalized(FromFloat(q.data())), {0, 0, 1});
  const double az = std::atan2(a.y, a.x) * ref::kDegPerRad;
  SwingPolygon p{{{30, az - 150},
                  {50, az - 70},
                  {ref::PolarDeg(a), az},
                  {35, az + 80},
                  {60, az + 160}}};
  return Joint(p, TwistRange{-90, 90});
}

TEST_P(EdgeCaseTest, SwingExactlyOnAVertex) {
  for (const ref::Quat& q :
       {ref::SwingFromPolar(40, 0), ref::SwingFromPolar(72.5, 33.3),
        ref::Multiply(ref::SwingFromPolar(65, -120), AboutZ(30))}) {
    const Q f = F(q);
    const JointLimitSpec j = PolygonThroughVertex(f);
    for (Projection p : {Projection::kRadial, Projection::kNearest}) {
      const auto a = Run(j, {f}, p);
      ASSERT_EQ(a.size(), 1u);
      EXPECT_EQ(a[0].status & kStatusTwistOutside, 0);
      // On the boundary: either verdict, but the clamp barely moves it.
      EXPECT_LE(a[0].swing_excess, kVerdictBandDeg);
      ExpectRotation(a[0].clamped, FromFloat(f.data()), kVerdictBandDeg);
    }
    // Beyond the vertex along its meridian RADIAL lands on the vertex.
    const ref::SwingTwist st = ref::Decompose(FromFloat(f.data()));
    const Q beyond = F(ref::Multiply(
        ref::SwingFromPolar(st.psi_deg + 5, st.alpha_deg), st.twist));
    const auto b = Run(j, {beyond});
    ASSERT_EQ(b.size(), 1u);
    EXPECT_EQ(b[0].status, kStatusSwingOutside);
    EXPECT_NEAR(b[0].swing_excess, 5, kAccuracyDeg);
    ExpectRotation(b[0].clamped, FromFloat(f.data()), kAccuracyDeg);
  }
}

TEST_P(EdgeCaseTest, SwingExactlyOnAnEdge) {
  // The square's edge 315 -> 45 at its midpoint (azimuth 0, polar 35.26) and
  // at a point a quarter along it.
  const ref::Vec3 v0 = ref::DirectionFromPolar(45, 315);
  const ref::Vec3 v1 = ref::DirectionFromPolar(45, 45);
  std::vector<Q> qs;
  for (double s : {0.5, 0.25}) {
    const ref::Vec3 d = ref::Normalized((1 - s) * v0 + s * v1);
    qs.push_back(F(ref::SwingFromPolar(
        ref::PolarDeg(d), std::atan2(d.y, d.x) * ref::kDegPerRad)));
  }
  for (Projection p : {Projection::kRadial, Projection::kNearest}) {
    const auto a = Run(Joint(Square()), qs, p);
    ASSERT_EQ(a.size(), 2u);
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_LE(a[i].swing_excess, kVerdictBandDeg);
      ExpectRotation(a[i].clamped, FromFloat(qs[i].data()), kVerdictBandDeg);
    }
  }
}

TEST_P(EdgeCaseTest, NearestNextToAVertexStaysOnTheEdge) {
  // On the square's edge 315 -> 45 (plane normal n, +z side inside), take
  // the point f a hair short of the vertex (45, 45) and move straight out by
  // `out`: a' = cos(out) f - sin(out) n. Its nearest allowed point is f
  // itself. The vertex is farther, but when a' is within ~0.02 deg of both,
  // or 4 deg out where the distance is flat along the edge, the difference
  // is below float32's resolution of a dot product near 1: a kernel must not
  // pick the vertex by comparing cosines.
  const ref::Vec3 v0 = ref::DirectionFromPolar(45, 315);
  const ref::Vec3 v1 = ref::DirectionFromPolar(45, 45);
  const ref::Vec3 n = ref::Normalized(ref::Cross(v0, v1));
  for (double out_deg : {4.0, 1e-3, 2e-5}) {
    for (double short_deg : {0.003, 0.0003, 0.03}) {
      SCOPED_TRACE(::testing::Message() << out_deg << " deg out");
      const ref::Vec3 f = ref::Rotate(ref::FromAxisAngleDeg(n, -short_deg), v1);
      const double o = out_deg * ref::kRadPerDeg;
      const ref::Vec3 a = std::cos(o) * f - std::sin(o) * n;
      const Q q = F(ref::SwingFromPolar(
          ref::PolarDeg(a), std::atan2(a.y, a.x) * ref::kDegPerRad));
      const auto got = Run(Joint(Square()), {q}, Projection::kNearest);
      ASSERT_EQ(got.size(), 1u);
      if (out_deg > kVerdictBandDeg) {
        EXPECT_EQ(got[0].status, kStatusSwingOutside);
      }
      const ref::Vec3 moved =
          ref::Rotate(FromFloat(got[0].clamped.data()), {0, 0, 1});
      EXPECT_LE(ref::AngleBetweenDeg(moved, f), kAccuracyDeg)
          << short_deg << " deg short of the vertex; got a'' "
          << ref::AngleBetweenDeg(moved, v1) << " deg from the vertex";
    }
  }
}

TEST_P(EdgeCaseTest, HugeNormsAreRenormalized) {
  // Finite components whose squares overflow float: the norm must be taken
  // robustly (4.2e38 and 6.8e38 exceed FLT_MAX = 3.4e38).
  const float big = std::numeric_limits<float>::max();
  const std::vector<Q> qs = {Scaled(AboutX(30), 1e30),
                             {3e38f, 0, 0, 3e38f},
                             {big, big, big, big},
                             {0, 0, 0, 1e30f},
                             {-big, 0, 0, 0}};
  const auto a = Run(Joint(SwingEllipse{40, 20}), qs);
  ASSERT_EQ(a.size(), qs.size());
  for (const Answer& x : a) {
    EXPECT_TRUE(x.status & kStatusRenormalized);
    EXPECT_FALSE(x.status & kStatusInvalidInput);
  }
  EXPECT_EQ(a[0].status, kStatusRenormalized | kStatusSwingOutside);
  ExpectRotation(a[0].clamped, AboutX(20));
  // (3e38, 0, 0, 3e38) is R_x(90): psi 90 at alpha -90, f = 20.
  EXPECT_EQ(a[1].status, kStatusRenormalized | kStatusSwingOutside);
  EXPECT_NEAR(a[1].swing_excess, 70, kAccuracyDeg);
  ExpectRotation(a[1].clamped, AboutX(20));
  EXPECT_EQ(a[3].status, kStatusRenormalized);
  ExpectComponentsNear(a[3].clamped, {0, 0, 0, 1});
}

TEST_P(EdgeCaseTest, EllipseSwingAtAPoleAfterTheFrame) {
  // Found by evaluate_fuzzer (fuzz/corpus/evaluate_fuzzer/crash-9431c72d...):
  // huge components that normalize to (0, -0.707, 0, -0.707), which the
  // parent frame turns into a swing with |h|^2 a denormal; the reciprocal
  // square-root estimate of a denormal is infinite, so the verdict was wrong
  // (outside by 45 degrees) and RADIAL's clamp NaN. Now |h|^2 < 1e-36 counts
  // as no azimuth.
  JointLimitSpec j = Joint(SwingEllipse{100, 20});
  j.parent_frame = {0.5f, 0.5f, 0.5f, 0.5f};
  const std::vector<Q> qs = {
      {-1.30616e+14f, -5.60934e+34f, -2.29567e-38f, -5.60934e+34f},
      {0, -0.70710678f, 0, -0.70710678f}};
  for (Projection p : {Projection::kRadial, Projection::kNearest}) {
    for (const Answer& x : Run(j, qs, p)) {
      double n2 = 0;
      for (float c : x.clamped) {
        EXPECT_TRUE(std::isfinite(c)) << Describe(x.clamped.data());
        n2 += double{c} * c;
      }
      EXPECT_NEAR(std::sqrt(n2), 1.0, 1e-5);  // verdicts: Run checks them
    }
  }
}

TEST_P(EdgeCaseTest, SlightlyNonUnitNorms) {
  // |norm - 1| <= 1e-3 is accepted as is (valid: returned unchanged); beyond
  // it bit 2 is set and the output is unit.
  const ref::Quat q = AboutY(10);
  const auto a = Run(Joint(SwingEllipse{40, 20}),
                     {Scaled(q, 1.0005), Scaled(q, 0.9995), Scaled(q, 1.002),
                      Scaled(q, 0.998), Scaled(q, 1e-5)});
  ASSERT_EQ(a.size(), 5u);
  EXPECT_EQ(a[0].status, 0);
  ExpectComponentsNear(a[0].clamped, Scaled(q, 1.0005));
  EXPECT_EQ(a[1].status, 0);
  for (int i = 2; i < 5; ++i) {
    EXPECT_EQ(a[i].status, kStatusRenormalized);
    ExpectRotation(a[i].clamped, q, kAccuracyDeg);
  }
}

TEST_P(EdgeCaseTest, TinyAndDenormalNormsAreInvalid) {
  JointLimitSpec j = Joint(SwingEllipse{40, 20}, TwistRange{-10, 10});
  j.parent_frame = Wire(AboutX(90));
  j.child_frame = Wire(AboutZ(40));
  const float denorm = std::numeric_limits<float>::denorm_min();
  const auto a = Run(j, {Scaled(AboutX(30), 1e-30),
                         {0, 0, 0, 1e-40f},
                         {denorm, 0, 0, 0},
                         {0, 0, 0, 0},
                         {-0.0f, -0.0f, -0.0f, -0.0f},
                         {0, 0, 5e-7f, 0}});
  const ref::Quat rest = ref::JointRotation(j, ref::Quat{});
  ASSERT_EQ(a.size(), 6u);
  for (const Answer& x : a) {
    EXPECT_EQ(x.status, kStatusInvalidInput);
    EXPECT_EQ(x.swing_excess, 0.0f);
    EXPECT_EQ(x.twist_excess, 0.0f);
    ExpectRotation(x.clamped, rest);
  }
}

TEST_P(EdgeCaseTest, NonFiniteComponentsGiveTheRestPose) {
  JointLimitSpec j = Joint(Square(), TwistRange{-10, 10});
  j.parent_frame = Wire(AboutY(-60));
  j.child_frame = Wire(ref::Multiply(AboutX(20), AboutZ(70)));
  std::vector<Q> qs;
  for (float bad : {kNaN, kInf, -kInf}) {
    for (int i = 0; i < 4; ++i) {
      Q q = F(AboutX(30));
      q[i] = bad;
      qs.push_back(q);
    }
  }
  qs.push_back({kNaN, kNaN, kNaN, kNaN});
  qs.push_back({kInf, -kInf, 0, 0});
  const ref::Quat rest = ref::JointRotation(j, ref::Quat{});
  for (Projection p : {Projection::kRadial, Projection::kNearest}) {
    const auto a = Run(j, qs, p);
    ASSERT_EQ(a.size(), qs.size());
    for (const Answer& x : a) {
      EXPECT_EQ(x.status, kStatusInvalidInput);
      EXPECT_EQ(x.swing_excess, 0.0f);
      EXPECT_EQ(x.twist_excess, 0.0f);
      ExpectRotation(x.clamped, rest);
    }
  }
}

TEST_P(EdgeCaseTest, InvalidInputsDoNotCountAsOutsideNorDisturbNeighbours) {
  // A batch mixing NaN, valid and outside rotations: each lane is answered on
  // its own (Run checks all of them against the reference).
  ScopedFastPath path(GetParam());
  LimitSetSpec spec;
  spec.name = "mixed";
  for (int i = 0; i < 3; ++i) {
    JointLimitSpec j = Joint(SwingEllipse{40, 20}, TwistRange{-30, 30});
    j.joint = absl::StrCat("j", i);
    spec.joints.push_back(j);
  }
  auto set = CompileOrDie(spec);
  ASSERT_NE(set, nullptr);
  std::vector<float> in;
  const Q kinds[] = {{kNaN, 0, 0, 1}, F(AboutX(10)), F(AboutX(30))};
  for (int f = 0; f < 21; ++f) {
    for (int j = 0; j < 3; ++j) {
      const Q& q = kinds[(f + j) % 3 == 0 ? 0 : (f % 2 == 0 ? 1 : 2)];
      in.insert(in.end(), q.begin(), q.end());
    }
  }
  const BatchResult r = RunBatch(*set, in, 21, Projection::kRadial);
  uint32_t frames_outside = 0;
  for (int f = 0; f < 21; ++f) {
    bool any = false;
    for (int j = 0; j < 3; ++j) {
      const size_t e = f * 3 + j;
      const ref::Result want = ref::Evaluate(
          spec.joints[j], ToDouble(&in[4 * e]), Projection::kRadial);
      any = any || (want.status & kStatusOutside);
      EXPECT_TRUE(MatchesReference(spec.joints[j], &in[4 * e],
                                   Projection::kRadial, want,
                                   {r.status[e], &r.swing_excess[e],
                                    &r.twist_excess[e], &r.clamped[4 * e]}));
    }
    frames_outside += any;
  }
  EXPECT_EQ(r.frames_outside, frames_outside);
}

TEST_P(EdgeCaseTest, FramesAreAppliedAsPInverseQC) {
  // P = R_x(90), C = R_z(40), q = P R_y(30) C^-1: q_c = R_y(30), psi 30 at
  // azimuth 0; f(0) = 20 clamps q_c to R_y(20).
  JointLimitSpec j = Joint(SwingEllipse{20, 40});
  const ref::Quat p = AboutX(90), c = AboutZ(40);
  j.parent_frame = Wire(p);
  j.child_frame = Wire(c);
  const auto a = Run(
      j, {F(ref::Multiply(ref::Multiply(p, AboutY(30)), ref::Conjugate(c)))});
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].status, kStatusSwingOutside);
  EXPECT_NEAR(a[0].swing_excess, 10, kAccuracyDeg);
  ExpectRotation(a[0].clamped, ref::Multiply(ref::Multiply(p, AboutY(20)),
                                             ref::Conjugate(c)));
}

INSTANTIATE_TEST_SUITE_P(AllPaths, EdgeCaseTest,
                         ::testing::ValuesIn(AllFastPaths()), FastPathTestName);

}  // namespace
}  // namespace jointlimits::testing
