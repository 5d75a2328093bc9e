// The polygon fit's pieces: areas, the closed-form smallest polar angle, the
// cap centre and twist arc, and FitSwingPolygon on shapes with known
// answers, every input checked with the double-precision reference.
#include "jointlimits/fit/swing_polygon.h"

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "glm/glm.hpp"
#include "gtest/gtest.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/fit/sphere_stats.h"
#include "jointlimits/reference/reference.h"

namespace jointlimits::fit {
namespace {

namespace ref = ::jointlimits::reference;
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

glm::dvec3 Dir(double polar_deg, double azimuth_deg) {
  const ref::Vec3 d = ref::DirectionFromPolar(polar_deg, azimuth_deg);
  return {d.x, d.y, d.z};
}
ref::Vec3 Ref(const glm::dvec3& d) { return {d.x, d.y, d.z}; }

// The angular distance from d to the polygon's boundary, signed: < 0
// inside (reference geometry).
double SignedDistanceDeg(const SwingPolygon& p, const glm::dvec3& d) {
  const double dist = ref::DistanceToBoundaryDeg(p, Ref(d));
  return ref::SwingInside(p, Ref(d)) ? -dist : dist;
}

TEST(SwingPolygonTest, Areas) {
  // The octant triangle (x, y, z) is an eighth of the sphere.
  EXPECT_NEAR(TriangleArea({1, 0, 0}, {0, 1, 0}, {0, 0, 1}), kPi / 2, 1e-12);
  EXPECT_NEAR(ConeArea(kPi / 2), 2 * kPi, 1e-12);
  EXPECT_NEAR(ConeArea(kPi), 4 * kPi, 1e-12);
  // Four vertices on the equator: the hemisphere.
  SwingPolygon hemisphere;
  for (double az : {0.0, 90.0, 180.0, 270.0}) {
    hemisphere.vertices.push_back({90.0, az});
  }
  EXPECT_NEAR(PolygonArea(hemisphere), 2 * kPi, 1e-12);
  // A regular N-gon of circumradius r about +z: N spherical triangles whose
  // area follows from the spherical excess of their angles.
  for (int n : {3, 5, 12}) {
    const double r = 40.0 * kDeg;
    SwingPolygon p;
    for (int k = 0; k < n; ++k) p.vertices.push_back({40.0, 360.0 * k / n});
    // Each triangle (z, v_k, v_k+1): apex angle 2 pi / n, base angles b
    // with cos(r) = cot(pi/n) cot(b) (the right triangle's rule).
    const double b = std::atan(1.0 / (std::cos(r) * std::tan(kPi / n)));
    const double excess = 2 * kPi / n + 2 * b - kPi;
    EXPECT_NEAR(PolygonArea(p), n * excess, 1e-9) << n;
  }
}

// MinPolarForSector against bisection on the inside test itself.
TEST(SwingPolygonTest, MinPolarMatchesBisection) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double lo = 0.01 * kDeg, hi = 179.0 * kDeg;
  int checked = 0;
  for (int i = 0; i < 4000; ++i) {
    const double az_a = 360.0 * unit(rng);
    const double gap = 1.0 + 170.0 * unit(rng);
    const double az_b = az_a + gap;
    const double az_s = az_a + gap * unit(rng);
    const glm::dvec3 s = Dir(150.0 * unit(rng), az_s);
    const bool first = i % 2 == 0;
    const glm::dvec3 other = first ? Dir(1.0 + 150.0 * unit(rng), az_b)
                                   : Dir(1.0 + 150.0 * unit(rng), az_a);
    const double moving_az = (first ? az_a : az_b) * kDeg;
    auto inside = [&](double p) {
      const glm::dvec3 v = Dir(p / kDeg, moving_az / kDeg);
      const glm::dvec3 va = first ? v : other, vb = first ? other : v;
      return glm::dot(glm::cross(va, vb), s) >= 0.0;
    };
    const double got = MinPolarForSector(moving_az, first, other, s, lo, hi);
    if (!inside(hi)) {
      EXPECT_TRUE(std::isinf(got));
      continue;
    }
    ASSERT_TRUE(std::isfinite(got));
    EXPECT_TRUE(inside(got)) << i;
    // Monotone: inside above, outside just below (unless at the floor).
    EXPECT_TRUE(inside(std::min(hi, got + 1e-6)));
    if (got > lo + 1e-9) {
      EXPECT_FALSE(inside(got - 1e-7)) << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(SwingPolygonTest, SmallestCapAndShortestArc) {
  // Two directions: the cap's centre is their midpoint.
  const std::vector<glm::dvec3> two = {Dir(30, 0), Dir(30, 180)};
  const glm::dvec3 c = SmallestCapCentre(two);
  EXPECT_NEAR(c.z, 1.0, 1e-9);
  // A ring of directions plus many near one edge: the centre stays at the
  // ring's axis (the mean would not).
  std::vector<glm::dvec3> ring;
  ring.reserve(36 + 200);
  for (int k = 0; k < 36; ++k) ring.push_back(Dir(50, 10.0 * k));
  for (int k = 0; k < 200; ++k) ring.push_back(Dir(45, 0.1 * k));
  const glm::dvec3 r = SmallestCapCentre(ring);
  EXPECT_LT(ref::AngleBetweenDeg(Ref(r), {0, 0, 1}), 0.01);
  // Directions all round the sphere: no cap, the mean.
  const std::vector<glm::dvec3> all = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                       {0, -1, 0}, {0, 0, 1},  {0, 0, -1},
                                       {0, 0, 1}};
  EXPECT_NEAR(SmallestCapCentre(all).z, 1.0, 1e-9);

  const std::vector<double> angles = {170 * kDeg, -175 * kDeg, 178 * kDeg,
                                      -160 * kDeg, 10 * kDeg};
  const Arc wrap = ShortestArc(angles, 0.8);  // 4 of 5: across +-180
  EXPECT_NEAR(wrap.width_rad, 30 * kDeg, 1e-12);
  EXPECT_NEAR(std::abs(wrap.centre_rad), 175 * kDeg, 1e-12);
  EXPECT_EQ(wrap.held, 4u);
  const Arc all_of_them = ShortestArc(angles, 1.0);
  EXPECT_NEAR(all_of_them.width_rad, 190 * kDeg, 1e-12);
}

// Fits `directions` and checks what every fit must give: exactly N
// vertices, a polygon the core compiles, every direction (and its margin
// ring) inside by the reference, the area reported as computed.
PolygonFit FitAndCheck(const std::vector<glm::dvec3>& directions, int n,
                       double margin_deg) {
  PolygonFitOptions options;
  options.vertices = n;
  options.margin_rad = margin_deg * kDeg;
  PolygonFit fit = FitSwingPolygon(directions, options);
  EXPECT_EQ(fit.polygon.vertices.size(), static_cast<size_t>(n));
  EXPECT_EQ(fit.unreachable, 0u);
  LimitSetSpec spec;
  spec.name = "t";
  spec.joints.push_back({"j", {}, {}, fit.polygon, std::nullopt});
  auto compiled = CompiledLimitSet::Compile(spec);
  EXPECT_TRUE(compiled.ok()) << compiled.status();
  EXPECT_NEAR(fit.area_sr, PolygonArea(fit.polygon), 1e-9);
  double worst = -180.0;
  for (const glm::dvec3& d : directions) {
    worst = std::max(worst, SignedDistanceDeg(fit.polygon, d));
  }
  // Inside by the margin (the ring of 12 points bounds it to cos 15 deg of
  // it between the points).
  EXPECT_LE(worst, -margin_deg * std::cos(kPi / 12) + 1e-9);
  return fit;
}

TEST(SwingPolygonTest, RoundCapGetsANearlyCircumscribedPolygon) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<glm::dvec3> cap;
  for (int i = 0; i < 3000; ++i) {
    const double c = 1 - unit(rng) * (1 - std::cos(30 * kDeg));
    cap.push_back(Dir(std::acos(c) / kDeg, 360 * unit(rng)));
  }
  for (int k = 0; k < 360; ++k) cap.push_back(Dir(30, k));
  for (int n : {6, 12, 24}) {
    const PolygonFit fit = FitAndCheck(cap, n, 0.0);
    // The best N-gon holding a cap is the regular circumscribed one: area
    // ratio to the cap N tan(pi/N) / pi in the plane, a little less here.
    const double ratio = fit.area_sr / ConeArea(30 * kDeg);
    EXPECT_GE(ratio, 1.0) << n;
    EXPECT_LE(ratio, 1.02 * n * std::tan(kPi / n) / kPi) << n;
  }
}

TEST(SwingPolygonTest, ThinBandThroughTheCentreIsFarBelowTheCone) {
  // A hinge: directions on a great-circle arc of +-60 degrees through +z
  // (azimuth 30 / 210), +-1 degree across.
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<glm::dvec3> band;
  for (int i = 0; i < 2000; ++i) {
    const double along = -60 + 120 * unit(rng), across = -1 + 2 * unit(rng);
    const ref::Quat q = ref::Multiply(
        ref::FromAxisAngleDeg({std::cos(120 * kDeg), std::sin(120 * kDeg), 0},
                              along),
        ref::FromAxisAngleDeg({std::cos(30 * kDeg), std::sin(30 * kDeg), 0},
                              across));
    const ref::Vec3 d = ref::Rotate(q, {0, 0, 1});
    band.push_back({d.x, d.y, d.z});
  }
  const PolygonFit fit = FitAndCheck(band, 12, 1.0);
  const double cone = ConeArea(61 * kDeg);
  EXPECT_LT(fit.area_sr, 0.1 * cone) << fit.area_sr << " vs " << cone;
  // The band itself (120 x 4 degrees with the margin) is about 0.146 sr.
  EXPECT_LT(fit.area_sr, 0.25);
}

TEST(SwingPolygonTest, StarShapeAndDeterminism) {
  // Five lobes: a non-convex star the polygon can follow.
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<glm::dvec3> star;
  for (int i = 0; i < 4000; ++i) {
    const double az = 360 * unit(rng);
    const double reach = 15 + 35 * std::pow(std::cos(2.5 * az * kDeg), 8);
    star.push_back(Dir(reach * std::sqrt(unit(rng)), az));
  }
  const PolygonFit a = FitAndCheck(star, 16, 2.0);
  const PolygonFit b = FitAndCheck(star, 16, 2.0);
  ASSERT_EQ(a.polygon.vertices.size(), b.polygon.vertices.size());
  for (size_t k = 0; k < a.polygon.vertices.size(); ++k) {
    EXPECT_EQ(a.polygon.vertices[k].polar_deg, b.polygon.vertices[k].polar_deg);
    EXPECT_EQ(a.polygon.vertices[k].azimuth_deg,
              b.polygon.vertices[k].azimuth_deg);
  }
  // Well below the cone of 52 degrees holding it.
  EXPECT_LT(a.area_sr, 0.6 * ConeArea(52 * kDeg));
}

TEST(SwingPolygonTest, FewPointsAndDegenerateInputs) {
  // Every direction at +z: a polygon at the smallest polar angles.
  const PolygonFit z = FitAndCheck({{0, 0, 1}, {0, 0, 1}}, 3, 0.0);
  EXPECT_LT(z.area_sr, 1e-6);
  // One direction, with a margin.
  FitAndCheck({Dir(20, 45)}, 4, 3.0);
  // No directions at all.
  FitAndCheck({}, 8, 0.0);
  // Beyond 179 degrees: left out and counted.
  PolygonFitOptions options;
  options.vertices = 8;
  const PolygonFit far = FitSwingPolygon(
      std::vector<glm::dvec3>{Dir(179.5, 0), Dir(10, 0)}, options);
  EXPECT_EQ(far.unreachable, 1u);
}

}  // namespace
}  // namespace jointlimits::fit
