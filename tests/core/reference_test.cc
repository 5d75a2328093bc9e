// The reference itself against hand-computed cases, so that the kernel tests
// do not merely trust it.
#include "jointlimits/reference/reference.h"

#include <cmath>
#include <random>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace jointlimits::reference {
namespace {

constexpr double kEps = 1e-9;  // degrees or components, double rounding

Quat AboutX(double deg) { return FromAxisAngleDeg({1, 0, 0}, deg); }
Quat AboutY(double deg) { return FromAxisAngleDeg({0, 1, 0}, deg); }
Quat AboutZ(double deg) { return FromAxisAngleDeg({0, 0, 1}, deg); }

WireQuat Wire(const Quat& q) {
  return {static_cast<float>(q.x), static_cast<float>(q.y),
          static_cast<float>(q.z), static_cast<float>(q.w)};
}

JointLimitSpec Joint(SwingLimit swing, std::optional<TwistRange> twist = {}) {
  JointLimitSpec j;
  j.joint = "ref_joint";
  j.swing = std::move(swing);
  j.twist = twist;
  return j;
}

/// Polar 45 at azimuths 45, 135, 225, 315. On the edge 315 -> 45 the edge
/// plane has normal v0 x v1 ~ (-1/sqrt2, 0, 1/2), so a direction (sin p cos a,
/// sin p sin a, cos p) on it has tan p = 1 / (sqrt2 cos a): f(a) =
/// atan(1 / (sqrt2 cos a)) for |a| <= 45, and by symmetry on every edge.
SwingPolygon Square() {
  return SwingPolygon{{{45, 45}, {45, 135}, {45, 225}, {45, 315}}};
}
double SquareF(double alpha_deg) {
  double a = std::fmod(alpha_deg + 45.0, 90.0);
  if (a < 0) a += 90.0;
  a -= 45.0;
  return std::atan(1.0 / (std::sqrt(2.0) * std::cos(a * kRadPerDeg))) *
         kDegPerRad;
}

void ExpectSameRotation(const std::array<double, 4>& got, const Quat& want,
                        double tol_deg = kEps) {
  EXPECT_LE(RotationAngleDeg(FromXyzw(got), want), tol_deg)
      << "got (" << got[0] << ", " << got[1] << ", " << got[2] << ", " << got[3]
      << ") want (" << want.x << ", " << want.y << ", " << want.z << ", "
      << want.w << ")";
}

TEST(ReferenceQuat, RotationAngleOfKnownRotations) {
  EXPECT_NEAR(RotationAngleDeg(AboutX(10), AboutX(40)), 30.0, kEps);
  EXPECT_NEAR(RotationAngleDeg(AboutX(10), Negated(AboutX(40))), 30.0, kEps);
  EXPECT_NEAR(RotationAngleDeg(Quat{}, AboutZ(1e-6)), 1e-6, 1e-15);
  const Vec3 v = Rotate(AboutZ(90), {1, 0, 0});
  EXPECT_NEAR(v.x, 0.0, kEps);
  EXPECT_NEAR(v.y, 1.0, kEps);
}

TEST(ReferenceQuat, RobustNormSurvivesHugeAndDenormalComponents) {
  EXPECT_DOUBLE_EQ(RobustNorm(Quat{1e300, 1e300, 0, 0}),
                   std::sqrt(2.0) * 1e300);
  EXPECT_DOUBLE_EQ(RobustNorm(Quat{0, 0, 3e-310, 4e-310}), 5e-310);
  const Quat n = Normalized(Quat{1e300, 1e300, 0, 0});
  EXPECT_NEAR(n.x, std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(n.y, std::sqrt(0.5), 1e-15);
}

TEST(ReferenceDecompose, ThirtyDegreesAboutX) {
  // R_x(30) z = (0, -sin 30, cos 30): psi 30, azimuth -90, no twist.
  const SwingTwist st = Decompose(AboutX(30));
  EXPECT_NEAR(st.psi_deg, 30.0, kEps);
  EXPECT_NEAR(st.alpha_deg, -90.0, kEps);
  EXPECT_NEAR(st.twist_deg, 0.0, kEps);
  EXPECT_NEAR(st.direction.y, -0.5, kEps);
}

TEST(ReferenceDecompose, PureTwistOfFiftyAboutZ) {
  const SwingTwist st = Decompose(AboutZ(50));
  EXPECT_NEAR(st.psi_deg, 0.0, kEps);
  EXPECT_NEAR(st.twist_deg, 50.0, kEps);
  EXPECT_NEAR(RotationAngleDeg(st.swing, Quat{}), 0.0, kEps);
}

TEST(ReferenceDecompose, SwingThenTwistRecomposesAndSignIsCanonical) {
  // R_y(40) then a twist of 70: a' = (sin 40, 0, cos 40), t = 70, whatever
  // the sign of the quaternion.
  const Quat q = Multiply(AboutY(40), AboutZ(70));
  for (const Quat& s : {q, Negated(q)}) {
    const SwingTwist st = Decompose(s);
    EXPECT_NEAR(st.psi_deg, 40.0, kEps);
    EXPECT_NEAR(st.alpha_deg, 0.0, kEps);
    EXPECT_NEAR(st.twist_deg, 70.0, kEps);
    EXPECT_GE(st.q_c.w, 0.0);
    EXPECT_NEAR(RotationAngleDeg(Multiply(st.swing, st.twist), q), 0.0, kEps);
  }
}

TEST(ReferenceDecompose, AlphaIsTheAzimuthOfTheSwungAxis) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  for (int i = 0; i < 1000; ++i) {
    const Quat q = Normalized(Quat{g(rng), g(rng), g(rng), g(rng)});
    const SwingTwist st = Decompose(q);
    const Vec3 a = Rotate(q, {0, 0, 1});
    EXPECT_NEAR(st.alpha_deg, std::atan2(a.y, a.x) * kDegPerRad, 1e-7);
    EXPECT_NEAR(st.psi_deg, std::acos(std::clamp(a.z, -1.0, 1.0)) * kDegPerRad,
                1e-6);
    EXPECT_GT(st.twist_deg, -180.0);
    EXPECT_LE(st.twist_deg, 180.0);
    EXPECT_NEAR(RotationAngleDeg(Multiply(st.swing, st.twist), q), 0.0, 1e-9);
  }
}

TEST(ReferenceDecompose, HalfTurnsUseTheSwingAxis) {
  // At psi = 180 (w = z = 0) alpha = atan2(u_y, u_x) - 90, u the swing axis;
  // a turn of just under 180 about +x moves z toward -y, azimuth -90.
  EXPECT_NEAR(Decompose(Quat{1, 0, 0, 0}).alpha_deg, -90.0, kEps);
  EXPECT_NEAR(Decompose(Quat{0, 1, 0, 0}).alpha_deg, 0.0, kEps);
  EXPECT_NEAR(Decompose(Quat{1, 0, 0, 0}).psi_deg, 180.0, kEps);
  EXPECT_NEAR(Decompose(Quat{1, 0, 0, 0}).twist_deg, 0.0, kEps);
  EXPECT_NEAR(Decompose(AboutX(179.9)).alpha_deg, -90.0, 1e-9);
}

TEST(ReferenceDecompose, TwistAtHalfTurnIsPlus180) {
  EXPECT_DOUBLE_EQ(Decompose(Quat{0, 0, 1, 0}).twist_deg, 180.0);
  EXPECT_DOUBLE_EQ(Decompose(Quat{0, 0, -1, 0}).twist_deg, 180.0);
  EXPECT_DOUBLE_EQ(Decompose(Quat{0, 0, -1, -0.0}).twist_deg, 180.0);
}

TEST(ReferenceBoundary, EllipseAxesAndDiagonal) {
  const SwingLimit e = SwingEllipse{60, 20};
  EXPECT_NEAR(BoundaryPolarDeg(e, 0), 60, kEps);
  EXPECT_NEAR(BoundaryPolarDeg(e, 180), 60, kEps);
  EXPECT_NEAR(BoundaryPolarDeg(e, 90), 20, kEps);
  EXPECT_NEAR(BoundaryPolarDeg(e, -90), 20, kEps);
  EXPECT_NEAR(BoundaryPolarDeg(e, 45), 1200 / std::sqrt((3600 + 400) / 2.0),
              kEps);
}

TEST(ReferenceBoundary, SquarePolygonMatchesClosedForm) {
  const SwingLimit s = Square();
  EXPECT_NEAR(BoundaryPolarDeg(s, 0), std::atan(std::sqrt(0.5)) * kDegPerRad,
              kEps);
  EXPECT_NEAR(BoundaryPolarDeg(s, 0), 35.26438968275466, kEps);
  EXPECT_NEAR(BoundaryPolarDeg(s, 45), 45, kEps);  // a vertex
  EXPECT_NEAR(BoundaryPolarDeg(s, -45), 45, kEps);
  for (double a = -180; a <= 180; a += 0.37) {
    EXPECT_NEAR(BoundaryPolarDeg(s, a), SquareF(a), 1e-9) << "alpha " << a;
  }
}

TEST(ReferenceBoundary, PolygonListedAcrossZeroAzimuth) {
  // The same square listed from 315, wrapping once past 360.
  const SwingLimit s =
      SwingPolygon{{{45, 315}, {45, 45}, {45, 135}, {45, 225}}};
  for (double a = -180; a <= 180; a += 1.3) {
    EXPECT_NEAR(BoundaryPolarDeg(s, a), SquareF(a), 1e-9) << "alpha " << a;
  }
}

TEST(ReferenceBoundary, TriangleEdgeThroughKnownPoint) {
  // Vertices on the equator: every edge is on the equator, f = 90.
  const SwingLimit t = SwingPolygon{{{90, 0}, {90, 120}, {90, 240}}};
  for (double a = -180; a <= 180; a += 7.1) {
    EXPECT_NEAR(BoundaryPolarDeg(t, a), 90, 1e-9);
  }
}

TEST(ReferenceBoundary, DistancesToTheSquare) {
  const SwingLimit s = Square();
  // From +z the nearest boundary points are the edge midpoints at 35.26.
  EXPECT_NEAR(DistanceToBoundaryDeg(s, {0, 0, 1}), 35.26438968275466, kEps);
  // Beyond a vertex along its meridian, the vertex is nearest.
  const Vec3 p = DirectionFromPolar(70, 45);
  EXPECT_NEAR(DistanceToBoundaryDeg(s, p), 25, kEps);
  const Vec3 b = NearestBoundaryPoint(s, p);
  EXPECT_NEAR(AngleBetweenDeg(b, DirectionFromPolar(45, 45)), 0, kEps);
}

TEST(ReferenceTwist, WrapAroundExampleOfTheIssue) {
  const TwistRange r{-150, 100};
  EXPECT_FALSE(TwistInside(r, 175));
  EXPECT_NEAR(TwistExcessDeg(r, 175), 35, kEps);
  EXPECT_EQ(ClampTwistDeg(r, 175), -150);
  EXPECT_NEAR(TwistExcessDeg(r, 120), 20, kEps);
  EXPECT_EQ(ClampTwistDeg(r, 120), 100);
  EXPECT_EQ(TwistExcessDeg(r, 0), 0);
  EXPECT_EQ(ClampTwistDeg(r, 0), 0);
  EXPECT_NEAR(TwistDistanceDeg(r, 0), -100, kEps);
  EXPECT_NEAR(TwistDistanceDeg(r, -160), 10, kEps);
}

TEST(ReferenceTwist, TiesGoWhereAPlainClampGoes) {
  // 180 is 10 from both -170 and 170; a plain clamp of 180 gives 170.
  EXPECT_NEAR(TwistExcessDeg({-170, 170}, 180), 10, kEps);
  EXPECT_EQ(ClampTwistDeg({-170, 170}, 180), 170);
  // -135 is 135 from both 0 and 90; a plain clamp gives 0.
  EXPECT_EQ(ClampTwistDeg({0, 90}, -135), 0);
}

TEST(ReferenceTwist, PlusOneEightyIsMinusOneEighty) {
  EXPECT_TRUE(TwistInside({-180, 0}, 180));
  EXPECT_TRUE(TwistInside({-180, 180}, 180));
  EXPECT_FALSE(TwistInside({-179, 0}, 180));
  EXPECT_EQ(TwistExcessDeg({-180, 0}, 180), 0);
}

TEST(ReferenceEvaluate, ThirtyAboutXAgainstAnEllipse) {
  // f(-90) = b = 20 < psi = 30: 10 out; radial keeps the axis: R_x(20). From
  // (30, -90), on the ellipse's short axis, the nearest point is (20, -90).
  const JointLimitSpec j = Joint(SwingEllipse{40, 20});
  for (Projection p : {Projection::kRadial, Projection::kNearest}) {
    const Result r = Evaluate(j, ToXyzw(AboutX(30)), p);
    EXPECT_EQ(r.status, kStatusSwingOutside);
    EXPECT_NEAR(r.swing_excess_deg, 10, kEps);
    EXPECT_NEAR(r.boundary_deg, 20, kEps);
    EXPECT_NEAR(r.swing_distance_deg, 10, 1e-7);
    ExpectSameRotation(r.clamped_xyzw, AboutX(20), 1e-7);
  }
}

TEST(ReferenceEvaluate, PureTwistOfFiftyIsClampedToThirty) {
  const JointLimitSpec j = Joint(SwingNone{}, TwistRange{-30, 30});
  const Result r = Evaluate(j, ToXyzw(AboutZ(50)), Projection::kRadial);
  EXPECT_EQ(r.status, kStatusTwistOutside);
  EXPECT_NEAR(r.twist_excess_deg, 20, kEps);
  EXPECT_EQ(r.swing_excess_deg, 0);
  ExpectSameRotation(r.clamped_xyzw, AboutZ(30));
}

TEST(ReferenceEvaluate, TwistWrapAroundClampsToTheNearEndInTheSameHemisphere) {
  const JointLimitSpec j = Joint(SwingNone{}, TwistRange{-150, 100});
  const Quat q = AboutZ(175);
  const Result r = Evaluate(j, ToXyzw(q), Projection::kRadial);
  EXPECT_EQ(r.status, kStatusTwistOutside);
  EXPECT_NEAR(r.twist_excess_deg, 35, kEps);
  ExpectSameRotation(r.clamped_xyzw, AboutZ(-150));
  EXPECT_GE(Dot(FromXyzw(r.clamped_xyzw), q), 0.0);
}

TEST(ReferenceEvaluate, HalfTurnTwistTieGoesToMax) {
  const JointLimitSpec j = Joint(SwingNone{}, TwistRange{-170, 170});
  for (const Quat& q : {Quat{0, 0, 1, 0}, Quat{0, 0, -1, 0}}) {
    const Result r = Evaluate(j, ToXyzw(q), Projection::kRadial);
    EXPECT_EQ(r.status, kStatusTwistOutside);
    EXPECT_NEAR(r.twist_excess_deg, 10, kEps);
    ExpectSameRotation(r.clamped_xyzw, AboutZ(170));
  }
}

TEST(ReferenceEvaluate, SquareRadialClampAlongTheMeridian) {
  const JointLimitSpec j = Joint(Square());
  const Result inside = Evaluate(j, ToXyzw(AboutX(20)), Projection::kRadial);
  EXPECT_EQ(inside.status, 0);
  ExpectSameRotation(inside.clamped_xyzw, AboutX(20), 0);
  const Result r = Evaluate(j, ToXyzw(AboutX(50)), Projection::kRadial);
  EXPECT_EQ(r.status, kStatusSwingOutside);
  EXPECT_NEAR(r.swing_excess_deg, 50 - 35.26438968275466, kEps);
  ExpectSameRotation(r.clamped_xyzw, AboutX(35.26438968275466));
}

TEST(ReferenceEvaluate, SquareNearestIsTheFootOnTheEdge) {
  // Direction (60, 20): outside edge 315 -> 45 whose plane normal is n ~
  // (-1/sqrt2, 0, 1/2); the nearest point is the foot p - (p.n) n, normalized
  // (inside the arc: its azimuth is within [-45, 45]).
  const JointLimitSpec j = Joint(Square());
  const Vec3 p = DirectionFromPolar(60, 20);
  const Vec3 n = Normalized(Vec3{-std::sqrt(0.5), 0, 0.5});
  const Vec3 foot = Normalized(p - Dot(p, n) * n);
  ASSERT_LT(std::abs(std::atan2(foot.y, foot.x) * kDegPerRad), 45);
  const Quat q = SwingFromPolar(60, 20);
  const Result nearest = Evaluate(j, ToXyzw(q), Projection::kNearest);
  const Result radial = Evaluate(j, ToXyzw(q), Projection::kRadial);
  ASSERT_EQ(nearest.status, kStatusSwingOutside);
  const Vec3 got = Rotate(FromXyzw(nearest.clamped_xyzw), {0, 0, 1});
  EXPECT_NEAR(AngleBetweenDeg(got, foot), 0, 1e-7);
  EXPECT_NEAR(nearest.swing_distance_deg, AngleBetweenDeg(p, foot), 1e-9);
  const Vec3 rad = Rotate(FromXyzw(radial.clamped_xyzw), {0, 0, 1});
  EXPECT_NEAR(PolarDeg(rad), SquareF(20), 1e-7);
  EXPECT_LT(AngleBetweenDeg(p, got) + 0.1, AngleBetweenDeg(p, rad));
  // Neither projection changes the twist (there is none to change).
  EXPECT_NEAR(Decompose(FromXyzw(nearest.clamped_xyzw)).twist_deg, 0, 1e-7);
}

TEST(ReferenceEvaluate, EllipseNearestBeatsEveryBoundarySample) {
  const SwingEllipse e{60, 20};
  const JointLimitSpec j = Joint(e);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> az(-180, 180);
  for (int i = 0; i < 50; ++i) {
    const double alpha = az(rng);
    const double psi = BoundaryPolarDeg(e, alpha) + 5 + 0.5 * i;
    if (psi >= 179) continue;
    const Vec3 p = DirectionFromPolar(psi, alpha);
    const Result r =
        Evaluate(j, ToXyzw(SwingFromPolar(psi, alpha)), Projection::kNearest);
    ASSERT_EQ(r.status, kStatusSwingOutside);
    const Vec3 got = Rotate(FromXyzw(r.clamped_xyzw), {0, 0, 1});
    const double got_alpha = std::atan2(got.y, got.x) * kDegPerRad;
    EXPECT_NEAR(PolarDeg(got), BoundaryPolarDeg(e, got_alpha), 1e-7);
    const double d = AngleBetweenDeg(p, got);
    double brute = 1e9;
    for (int k = 0; k < 36000; ++k) {
      const double b = k * 0.01;
      brute = std::min(
          brute,
          AngleBetweenDeg(p, DirectionFromPolar(BoundaryPolarDeg(e, b), b)));
    }
    EXPECT_LE(d, brute + 1e-9);
    EXPECT_NEAR(d, brute, 1e-3);
    EXPECT_NEAR(r.swing_distance_deg, d, 1e-9);
  }
}

/// Random star-shaped polygons (gaps < 180) for the brute-force checks.
SwingPolygon RandomStarPolygon(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 3 + static_cast<int>(u(rng) * 20);
  for (;;) {
    std::vector<double> w(n);
    double sum = 0;
    for (double& x : w) sum += (x = 0.2 + u(rng));
    SwingPolygon p;
    double az = 360 * u(rng);
    bool ok = true;
    for (int i = 0; i < n; ++i) {
      p.vertices.push_back({3 + 174 * u(rng), std::fmod(az, 360.0)});
      az += 360 * w[i] / sum;
      ok = ok && 360 * w[i] / sum < 179;
    }
    if (ok) return p;
  }
}

/// Points along each minor arc by slerp, which shares nothing with the
/// reference's meridian-plane intersection or its foot-of-arc projection.
std::vector<Vec3> SampleArcs(const SwingPolygon& p, int per_arc) {
  std::vector<Vec3> pts;
  const size_t n = p.vertices.size();
  for (size_t i = 0; i < n; ++i) {
    const Vec3 a =
        DirectionFromPolar(p.vertices[i].polar_deg, p.vertices[i].azimuth_deg);
    const Vec3 b = DirectionFromPolar(p.vertices[(i + 1) % n].polar_deg,
                                      p.vertices[(i + 1) % n].azimuth_deg);
    const double omega = std::acos(std::clamp(Dot(a, b), -1.0, 1.0));
    for (int k = 0; k < per_arc; ++k) {
      const double t = static_cast<double>(k) / per_arc;
      pts.push_back((std::sin((1 - t) * omega) / std::sin(omega)) * a +
                    (std::sin(t * omega) / std::sin(omega)) * b);
    }
  }
  return pts;
}

TEST(ReferenceBoundary, PolygonFMatchesPointsAlongTheArcs) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 40; ++i) {
    const SwingPolygon p = RandomStarPolygon(rng);
    for (const Vec3& b : SampleArcs(p, 50)) {
      const double alpha = std::atan2(b.y, b.x) * kDegPerRad;
      ASSERT_NEAR(BoundaryPolarDeg(p, alpha), PolarDeg(b), 1e-8)
          << "polygon " << i << " alpha " << alpha;
    }
  }
}

TEST(ReferenceBoundary, PolygonNearestBeatsEveryArcSample) {
  std::mt19937_64 rng(6);
  std::normal_distribution<double> g;
  for (int i = 0; i < 40; ++i) {
    const SwingPolygon p = RandomStarPolygon(rng);
    const std::vector<Vec3> samples = SampleArcs(p, 400);
    for (int k = 0; k < 25; ++k) {
      const Vec3 d = Normalized(Vec3{g(rng), g(rng), g(rng)});
      const Vec3 b = NearestBoundaryPoint(p, d);
      const double got = AngleBetweenDeg(d, b);
      double brute = 1e9;
      for (const Vec3& s : samples) {
        brute = std::min(brute, AngleBetweenDeg(d, s));
      }
      EXPECT_LE(got, brute + 1e-9);
      EXPECT_NEAR(got, brute, 0.1);
      EXPECT_NEAR(DistanceToBoundaryDeg(p, d), got, 1e-12);
      // The point is on the boundary: polar == f(azimuth).
      EXPECT_NEAR(PolarDeg(b),
                  BoundaryPolarDeg(p, std::atan2(b.y, b.x) * kDegPerRad), 1e-8);
    }
  }
}

TEST(ReferenceEvaluate, FramesAreAppliedAsPInverseQC) {
  // P = R_x(90), C = R_z(40); q = P R_y(30) C^-1 has q_c = R_y(30): psi 30 at
  // azimuth 0. An ellipse with f(0) = 20 clamps q_c to R_y(20).
  JointLimitSpec j = Joint(SwingEllipse{20, 40});
  const Quat p = AboutX(90), c = AboutZ(40);
  j.parent_frame = Wire(p);
  j.child_frame = Wire(c);
  const Quat q = Multiply(Multiply(p, AboutY(30)), Conjugate(c));
  const Result r = Evaluate(j, ToXyzw(q), Projection::kRadial);
  EXPECT_NEAR(r.psi_deg, 30, 1e-5);
  EXPECT_NEAR(r.alpha_deg, 0, 1e-5);
  EXPECT_EQ(r.status, kStatusSwingOutside);
  ExpectSameRotation(r.clamped_xyzw,
                     Multiply(Multiply(p, AboutY(20)), Conjugate(c)), 1e-5);
  // The rest pose P C^-1 is q_c = identity: valid, returned unchanged.
  const Quat rest = Multiply(p, Conjugate(c));
  const Result at_rest = Evaluate(j, ToXyzw(rest), Projection::kRadial);
  EXPECT_EQ(at_rest.status, 0);
  EXPECT_NEAR(at_rest.psi_deg, 0, 1e-5);
}

TEST(ReferenceEvaluate, HygieneBits) {
  JointLimitSpec j = Joint(SwingEllipse{20, 40}, TwistRange{-10, 10});
  const Quat p = AboutX(90), c = AboutZ(40);
  j.parent_frame = Wire(p);
  j.child_frame = Wire(c);
  const Quat rest = Multiply(p, Conjugate(c));
  const double nan = std::nan(""), inf = INFINITY;
  for (const std::array<double, 4>& bad : {std::array<double, 4>{nan, 0, 0, 1},
                                           {0, inf, 0, 1},
                                           {0, 0, -inf, 1},
                                           {0, 0, 0, 0},
                                           {1e-30, 0, 0, 0},
                                           {0, 0, 0, 1e-40},
                                           {0, 0, 0, 9e-7}}) {
    const Result r = Evaluate(j, bad, Projection::kRadial);
    EXPECT_EQ(r.status, kStatusInvalidInput);
    EXPECT_EQ(r.swing_excess_deg, 0);
    EXPECT_EQ(r.twist_excess_deg, 0);
    ExpectSameRotation(r.clamped_xyzw, rest, 1e-5);
  }
  // Huge but finite: renormalized, evaluated as the unit rotation.
  const Result huge = Evaluate(
      j,
      ToXyzw(Quat{1e30 * rest.x, 1e30 * rest.y, 1e30 * rest.z, 1e30 * rest.w}),
      Projection::kRadial);
  EXPECT_EQ(huge.status, kStatusRenormalized);
  ExpectSameRotation(huge.clamped_xyzw, rest, 1e-5);
  EXPECT_NEAR(RobustNorm(FromXyzw(huge.clamped_xyzw)), 1, 1e-12);
  // 1.0005 is within tolerance: valid, returned exactly as given.
  const std::array<double, 4> near_unit = {1.0005 * rest.x, 1.0005 * rest.y,
                                           1.0005 * rest.z, 1.0005 * rest.w};
  const Result close = Evaluate(j, near_unit, Projection::kRadial);
  EXPECT_EQ(close.status, 0);
  EXPECT_EQ(close.clamped_xyzw, near_unit);
  const Result two =
      Evaluate(Joint(SwingNone{}), {0, 0, 0, 2}, Projection::kRadial);
  EXPECT_EQ(two.status, kStatusRenormalized);
  EXPECT_EQ(two.clamped_xyzw[3], 1.0);
}

TEST(ReferenceEvaluate, OutputsShareTheInputsHemisphere) {
  const JointLimitSpec j = Joint(SwingEllipse{30, 30}, TwistRange{-20, 20});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g;
  for (int i = 0; i < 500; ++i) {
    const Quat q = Normalized(Quat{g(rng), g(rng), g(rng), g(rng)});
    for (Projection p : {Projection::kRadial, Projection::kNearest}) {
      const Result r = Evaluate(j, ToXyzw(q), p);
      EXPECT_GE(Dot(FromXyzw(r.clamped_xyzw), q), 0.0);
      const Result again = Evaluate(j, r.clamped_xyzw, p);
      EXPECT_LE(again.swing_distance_deg, 1e-9);
      EXPECT_LE(again.twist_distance_deg, 1e-9);
    }
  }
}

}  // namespace
}  // namespace jointlimits::reference
