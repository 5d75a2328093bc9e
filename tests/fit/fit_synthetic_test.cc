// Clips synthesised from a known limit (rotations sampled inside it, half of
// them within half a degree of its boundary) are fitted back: the fitted
// set's area and boundary match the known one within stated tolerances,
// every training sample is inside (checked with the core), fresh samples
// from the same limit are too, twists all round the circle get no twist
// limit, and the fit is deterministic.
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "fit_test_support.h"
#include "gtest/gtest.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/fit/fit.h"
#include "jointlimits/fit/report_json.h"
#include "jointlimits/fit/swing_polygon.h"
#include "jointlimits/reference/reference.h"
#include "nlohmann/json.hpp"

namespace jointlimits::fit {
namespace {

using testing::ArmClip;
using testing::SampleInside;
using testing::Statuses;
namespace ref = ::jointlimits::reference;

/// The fitted swing boundary lies within this of the known one, radially,
/// at every azimuth (the known polygon is non-convex, with 8 vertices; the
/// fit has 16).
constexpr double kBoundaryToleranceDeg = 1.5;
/// The fitted polygon's area is within this fraction of the known one.
constexpr double kAreaTolerance = 0.05;
/// The fitted twist range's ends lie within this of the known ones.
constexpr double kTwistToleranceDeg = 1.0;

WireQuat Wire(const ref::Quat& q) {
  return {static_cast<float>(q.x), static_cast<float>(q.y),
          static_cast<float>(q.z), static_cast<float>(q.w)};
}

// A shoulder-like limit: an irregular, non-convex star of 8 key
// orientations, a twist range off centre, frames turned arbitrarily.
JointLimitSpec KnownArm(const ref::Vec3& bone) {
  JointLimitSpec limit;
  limit.joint = "arm";
  limit.parent_frame = Wire(
      ref::FromAxisAngleDeg(ref::Normalized(ref::Vec3{0.3, -0.5, 0.8}), 70.0));
  // The child frame takes +z to the bone, then turns 25 degrees about it.
  const ref::Vec3 b = ref::Normalized(bone);
  const ref::Vec3 axis = ref::Cross({0, 0, 1}, b);
  const double angle = ref::AngleBetweenDeg({0, 0, 1}, b);
  const ref::Quat to_bone =
      ref::Norm(axis) < 1e-12
          ? ref::Quat{}
          : ref::FromAxisAngleDeg(ref::Normalized(axis), angle);
  limit.child_frame =
      Wire(ref::Multiply(to_bone, ref::FromAxisAngleDeg({0, 0, 1}, 25.0)));
  SwingPolygon polygon;
  const double polar[8] = {55, 35, 22, 45, 65, 30, 28, 48};
  const double azimuth[8] = {-170, -120, -60, -20, 30, 80, 120, 150};
  for (int k = 0; k < 8; ++k) {
    polygon.vertices.push_back({polar[k], azimuth[k]});
  }
  limit.swing = polygon;
  limit.twist = TwistRange{-30.0, 50.0};
  return limit;
}

// The direction with swing (psi, alpha) in `limit`'s constraint frame, as a
// rotation of the joint (twist `t`).
ref::Quat JointRotationAt(const JointLimitSpec& limit, double psi, double alpha,
                          double t) {
  return ref::JointRotation(limit,
                            ref::Multiply(ref::SwingFromPolar(psi, alpha),
                                          ref::FromAxisAngleDeg({0, 0, 1}, t)));
}

struct Synthetic {
  JointLimitSpec known;
  std::vector<ref::Quat> training;
  FitResult fit;
};

Synthetic FitKnown(const ref::Vec3& bone, double margin_deg, uint64_t seed) {
  Synthetic s;
  s.known = KnownArm(bone);
  std::mt19937_64 rng(seed);
  s.training = SampleInside(s.known, 6000, 0.5, rng);
  const std::vector<motion::BvhClip> clips = {
      ArmClip("synthetic.bvh", bone, s.training)};
  FitOptions options;
  options.name = "synthetic";
  options.vertices = 16;
  options.margin_deg = margin_deg;
  absl::StatusOr<FitResult> fit = FitLimitSet(clips, options);
  EXPECT_TRUE(fit.ok()) << fit.status();
  if (fit.ok()) s.fit = *std::move(fit);
  return s;
}

TEST(FitSyntheticTest, FitsAKnownLimitBack) {
  for (const ref::Vec3& bone :
       {ref::Vec3{0, 1, 0}, ref::Vec3{0.4, -0.2, 1.0}, ref::Vec3{-1, 0, 0}}) {
    SCOPED_TRACE(::testing::Message()
                 << "bone " << bone.x << "," << bone.y << "," << bone.z);
    const Synthetic s = FitKnown(bone, 0.0, 99);
    ASSERT_EQ(s.fit.limit_set.joints.size(), 1u);  // only the arm moves
    const JointLimitSpec& fitted = s.fit.limit_set.joints[0];
    const JointFitReport& report = s.fit.report.joints[0];
    EXPECT_EQ(fitted.joint, "arm");
    EXPECT_EQ(report.bone_source, BoneSource::kChild);

    // Area.
    const double known_area =
        PolygonArea(std::get<SwingPolygon>(s.known.swing));
    EXPECT_NEAR(report.polygon_area_sr / known_area, 1.0, kAreaTolerance)
        << report.polygon_area_sr << " vs " << known_area;
    EXPECT_LT(report.polygon_area_sr, report.cone_area_sr);

    // Every training sample inside, by the core.
    for (uint8_t st : Statuses(s.fit.limit_set, "arm", s.training)) {
      ASSERT_EQ(st & kStatusOutside, 0);
    }
    EXPECT_EQ(report.inside_fraction, 1.0);

    // Boundary: at 720 azimuths of the known frame, a swing
    // kBoundaryToleranceDeg inside the known boundary is inside the fitted
    // set and one as far outside is outside (swing bit; twist 10, inside).
    std::vector<ref::Quat> in, out;
    for (int k = 0; k < 720; ++k) {
      const double alpha = -180.0 + 0.5 * k;
      const double f = ref::BoundaryPolarDeg(s.known.swing, alpha);
      in.push_back(
          JointRotationAt(s.known, f - kBoundaryToleranceDeg, alpha, 10.0));
      out.push_back(
          JointRotationAt(s.known, f + kBoundaryToleranceDeg, alpha, 10.0));
    }
    const std::vector<uint8_t> st_in = Statuses(s.fit.limit_set, "arm", in);
    const std::vector<uint8_t> st_out = Statuses(s.fit.limit_set, "arm", out);
    for (int k = 0; k < 720; ++k) {
      EXPECT_EQ(st_in[k] & kStatusSwingOutside, 0) << "azimuth " << 0.5 * k;
      EXPECT_NE(st_out[k] & kStatusSwingOutside, 0) << "azimuth " << 0.5 * k;
    }

    // Twist: near the swing centre, the known range's ends within
    // kTwistToleranceDeg.
    std::vector<ref::Quat> twists;
    for (double t : {-30.0 + kTwistToleranceDeg, 50.0 - kTwistToleranceDeg,
                     -30.0 - kTwistToleranceDeg, 50.0 + kTwistToleranceDeg}) {
      twists.push_back(JointRotationAt(s.known, 10.0, 60.0, t));
    }
    const std::vector<uint8_t> st_t = Statuses(s.fit.limit_set, "arm", twists);
    EXPECT_EQ(st_t[0] & kStatusTwistOutside, 0);
    EXPECT_EQ(st_t[1] & kStatusTwistOutside, 0);
    EXPECT_NE(st_t[2] & kStatusTwistOutside, 0);
    EXPECT_NE(st_t[3] & kStatusTwistOutside, 0);
    ASSERT_TRUE(fitted.twist.has_value());
    EXPECT_NEAR(fitted.twist->max_deg - fitted.twist->min_deg, 80.0,
                2 * kTwistToleranceDeg);
    // The twist range is centred by the child frame.
    EXPECT_NEAR(fitted.twist->min_deg, -fitted.twist->max_deg, 1e-9);

    // Held out: fresh samples of the same limit are inside (all but those
    // of the half-degree band the training samples happened to miss).
    std::mt19937_64 rng(1234);
    const std::vector<ref::Quat> fresh = SampleInside(s.known, 4000, 0.5, rng);
    size_t inside = 0;
    for (uint8_t st : Statuses(s.fit.limit_set, "arm", fresh)) {
      inside += (st & kStatusOutside) == 0;
    }
    EXPECT_GE(inside, 0.99 * fresh.size()) << inside;
  }
}

TEST(FitSyntheticTest, MarginWidensAndFreshSamplesStayInside) {
  const ref::Vec3 bone{0, 1, 0};
  const Synthetic s = FitKnown(bone, 3.0, 7);
  const JointFitReport& report = s.fit.report.joints[0];
  const double known_area = PolygonArea(std::get<SwingPolygon>(s.known.swing));
  EXPECT_GT(report.polygon_area_sr, known_area);
  std::mt19937_64 rng(77);
  const std::vector<ref::Quat> fresh = SampleInside(s.known, 4000, 0.5, rng);
  for (uint8_t st : Statuses(s.fit.limit_set, "arm", fresh)) {
    EXPECT_EQ(st & kStatusOutside, 0);
  }
  // 3 degrees outside the known boundary is still inside (the margin); 5
  // is outside.
  std::vector<ref::Quat> probes;
  for (int k = 0; k < 360; ++k) {
    const double f = ref::BoundaryPolarDeg(s.known.swing, k - 180.0);
    probes.push_back(JointRotationAt(s.known, f + 2.5, k - 180.0, 10.0));
    probes.push_back(JointRotationAt(s.known, f + 5.5, k - 180.0, 10.0));
  }
  const std::vector<uint8_t> st = Statuses(s.fit.limit_set, "arm", probes);
  size_t near_in = 0, far_out = 0;
  for (int k = 0; k < 360; ++k) {
    near_in += (st[2 * k] & kStatusSwingOutside) == 0;
    far_out += (st[2 * k + 1] & kStatusSwingOutside) != 0;
  }
  EXPECT_GE(near_in, 350u);
  EXPECT_GE(far_out, 350u);
}

TEST(FitSyntheticTest, CoverageLeavesOutliersOut) {
  const ref::Vec3 bone{0, 0, 1};
  const JointLimitSpec known = KnownArm(bone);
  std::mt19937_64 rng(3);
  std::vector<ref::Quat> training = SampleInside(known, 5000, 0.5, rng);
  // 1 % glitches: swings 100 degrees out, twists 150 degrees off.
  for (int i = 0; i < 50; ++i) {
    training.push_back(JointRotationAt(known, 100.0, 7.2 * i, 150.0));
  }
  const std::vector<motion::BvhClip> clips = {
      ArmClip("glitchy.bvh", bone, training)};
  FitOptions all, most;
  all.vertices = most.vertices = 16;
  all.margin_deg = most.margin_deg = 0.0;
  most.coverage = 0.98;
  absl::StatusOr<FitResult> fit_all = FitLimitSet(clips, all);
  absl::StatusOr<FitResult> fit_most = FitLimitSet(clips, most);
  ASSERT_TRUE(fit_all.ok()) << fit_all.status();
  ASSERT_TRUE(fit_most.ok()) << fit_most.status();
  const double known_area = PolygonArea(std::get<SwingPolygon>(known.swing));
  const JointFitReport& a = fit_all->report.joints[0];
  const JointFitReport& m = fit_most->report.joints[0];
  EXPECT_EQ(a.inside_fraction, 1.0);
  EXPECT_GT(a.polygon_area_sr, 2 * known_area);  // the glitches pull it out
  EXPECT_LT(m.polygon_area_sr, 1.05 * known_area)
      << "shift " << m.centre_shift_deg << " cone " << m.cone_half_angle_deg
      << " all: shift " << a.centre_shift_deg << " cone "
      << a.cone_half_angle_deg;
  EXPECT_GE(m.inside_fraction, 0.95);
  EXPECT_LT(m.inside_fraction, 1.0);
  EXPECT_GE(m.swing_inside_fraction, 0.98);
  EXPECT_GE(m.twist_inside_fraction, 0.98);
}

// Twists all round the circle: no twist limit, and the report says why.
// Twists over [-170, 170] (an arc of 340 degrees) are limited with a 5-degree
// margin (to +-175) and not with a 12-degree one (the arc would pass 360).
TEST(FitSyntheticTest, TwistsAllRoundGetNoTwistLimit) {
  const ref::Vec3 bone{0, 1, 0};
  struct Case {
    std::optional<TwistRange> twist;
    double margin_deg;
    bool limited;
  };
  for (const Case& c : {Case{std::nullopt, 5.0, false},
                        Case{TwistRange{-170.0, 170.0}, 5.0, true},
                        Case{TwistRange{-170.0, 170.0}, 12.0, false}}) {
    SCOPED_TRACE(::testing::Message() << "margin " << c.margin_deg
                                      << " twist limited " << c.limited);
    JointLimitSpec known = KnownArm(bone);
    known.twist = c.twist;
    std::mt19937_64 rng(11);
    const std::vector<ref::Quat> training = SampleInside(known, 4000, 0.5, rng);
    FitOptions options;
    options.margin_deg = c.margin_deg;
    const std::vector<motion::BvhClip> clips = {
        ArmClip("spin.bvh", bone, training)};
    absl::StatusOr<FitResult> fit = FitLimitSet(clips, options);
    ASSERT_TRUE(fit.ok()) << fit.status();
    ASSERT_EQ(fit->limit_set.joints.size(), 1u);
    const JointLimitSpec& fitted = fit->limit_set.joints[0];
    const JointFitReport& report = fit->report.joints[0];
    EXPECT_EQ(fitted.twist.has_value(), c.limited);
    EXPECT_EQ(report.twist_limited, c.limited);
    EXPECT_EQ(report.inside_fraction, 1.0);
    for (uint8_t st : Statuses(fit->limit_set, "arm", training)) {
      ASSERT_EQ(st & kStatusOutside, 0);
    }
    const nlohmann::json json =
        nlohmann::json::parse(FitReportToJson(fit->report, "spin"));
    const nlohmann::json& twist = json["joints"][0]["twist"];
    EXPECT_EQ(twist["limited"], c.limited);
    if (c.limited) {
      EXPECT_NEAR(fitted.twist->max_deg, 170.0 + c.margin_deg, 0.5);
      EXPECT_NEAR(fitted.twist->min_deg, -fitted.twist->max_deg, 1e-9);
      EXPECT_EQ(twist["max_deg"], fitted.twist->max_deg);
      EXPECT_FALSE(twist.contains("reason"));
    } else {
      EXPECT_NE(twist.value("reason", "").find("whole circle"),
                std::string::npos)
          << twist.dump();
      EXPECT_FALSE(twist.contains("max_deg"));
    }
  }
}

TEST(FitSyntheticTest, Deterministic) {
  const Synthetic a = FitKnown({0.2, 1, 0.3}, 2.0, 5);
  const Synthetic b = FitKnown({0.2, 1, 0.3}, 2.0, 5);
  ASSERT_EQ(a.fit.limit_set.joints.size(), b.fit.limit_set.joints.size());
  for (size_t j = 0; j < a.fit.limit_set.joints.size(); ++j) {
    const JointLimitSpec& x = a.fit.limit_set.joints[j];
    const JointLimitSpec& y = b.fit.limit_set.joints[j];
    EXPECT_EQ(x.parent_frame.x, y.parent_frame.x);
    EXPECT_EQ(x.parent_frame.w, y.parent_frame.w);
    EXPECT_EQ(x.child_frame.y, y.child_frame.y);
    EXPECT_EQ(x.child_frame.z, y.child_frame.z);
    const auto& px = std::get<SwingPolygon>(x.swing).vertices;
    const auto& py = std::get<SwingPolygon>(y.swing).vertices;
    ASSERT_EQ(px.size(), py.size());
    for (size_t k = 0; k < px.size(); ++k) {
      EXPECT_EQ(px[k].polar_deg, py[k].polar_deg);
      EXPECT_EQ(px[k].azimuth_deg, py[k].azimuth_deg);
    }
    EXPECT_EQ(x.twist->min_deg, y.twist->min_deg);
  }
}

}  // namespace
}  // namespace jointlimits::fit
