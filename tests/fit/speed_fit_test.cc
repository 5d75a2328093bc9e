// Speed limits fitted to motion (jointlimits/fit/speed_fit.h): the speeds
// measured frame to frame within each clip, their quantile and margin.
#include "jointlimits/fit/speed_fit.h"

#include <cmath>

#include "gtest/gtest.h"
#include "jointlimits/fit/fit.h"
#include "jointlimits/motion/quat.h"

namespace jointlimits::fit {
namespace {

glm::dquat AboutX(double deg) {
  return glm::angleAxis(glm::radians(deg), glm::dvec3(1, 0, 0));
}

/// Two clips: 10 frames at 100 Hz turning 1, 2, ..., 9 deg per frame, then
/// 5 frames at 50 Hz turning 4 deg per frame (200 deg/s), -q on odd frames.
JointMotion TwoClips() {
  JointMotion m;
  m.joint = "elbow";
  double deg = 0.0;
  for (int f = 0; f < 10; ++f) {
    deg += f;
    m.rotations.push_back(AboutX(deg));
  }
  m.runs.push_back({0, 0, 10, 0.01});
  for (int f = 0; f < 5; ++f) {
    glm::dquat q = AboutX(30.0 + 4.0 * f);
    if (f % 2) q = -q;
    m.rotations.push_back(q);
  }
  m.runs.push_back({1, 10, 5, 0.02});
  return m;
}

TEST(SpeedFitTest, SpeedsAreMeasuredWithinEachClip) {
  const std::vector<double> s = ObservedSpeeds(TwoClips());
  ASSERT_EQ(s.size(), 9u + 4u);  // no pair across the two clips
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(s[i], 100.0 * (i + 1), 1e-6) << i;
  for (int i = 9; i < 13; ++i) EXPECT_NEAR(s[i], 200.0, 1e-6) << i;
}

TEST(SpeedFitTest, TheLimitIsTheQuantileTimesOnePlusTheMargin) {
  // Sorted: 100, 200 x 5, 300, ..., 900 (13 speeds).
  SpeedFit all = FitSpeed(TwoClips(), 1.0, 0.0);
  EXPECT_NEAR(all.max_speed_deg_s, 900.0, 1e-6);
  EXPECT_NEAR(all.observed_max_deg_s, 900.0, 1e-6);
  EXPECT_EQ(all.pairs, 13u);
  // ceil(0.5 * 13) = 7th: 200, 200, 200, 200, 200 are 2nd..6th; 7th = 300.
  SpeedFit half = FitSpeed(TwoClips(), 0.5, 0.25);
  EXPECT_NEAR(half.quantile_deg_s, 300.0, 1e-6);
  EXPECT_NEAR(half.max_speed_deg_s, 375.0, 1e-6);
  // A joint that never moves still gets a (positive) limit.
  JointMotion still;
  still.rotations.assign(20, AboutX(10.0));
  still.runs.push_back({0, 0, 20, 1.0 / 60});
  EXPECT_EQ(FitSpeed(still, 0.99, 1.0).max_speed_deg_s, kMinFittedSpeedDegS);
}

TEST(SpeedFitTest, OptionsAreValidated) {
  FitOptions o;
  o.speed_coverage = 0.0;
  EXPECT_NE(ValidateFitOptions(o).message().find("speed_coverage"),
            std::string::npos);
  o.speed_coverage = 0.99;
  o.speed_margin = -0.1;
  EXPECT_NE(ValidateFitOptions(o).message().find("speed_margin"),
            std::string::npos);
  o.speed_margin = 1.0;
  EXPECT_TRUE(ValidateFitOptions(o).ok());
}

}  // namespace
}  // namespace jointlimits::fit
