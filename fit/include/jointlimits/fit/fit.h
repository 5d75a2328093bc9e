// Fitting a limit set to motion capture: per joint, constraint frames, a
// swing polygon and a twist range that hold the observed motion.
//
/// For a joint with local rotations q_i and bone direction b (its child's
/// OFFSET, joint_motion.h), the core evaluates q_c = P^-1 q C. The fit picks:
///   C: +z along the bone (C z = b, the direct rotation), turned about z so
///      that the observed twists centre on 0;
///   P: +z on the centre of the observed swing directions d_i = q_i b (in
///      the parent's frame): the centre of the smallest cap holding them,
///      or, when it gives the smaller limit (polygon area x twist width),
///      a centre moved by at most half the cap's radius to where the arc
///      holding the twists is narrower (twist measured about different
///      axes differs by a swing-dependent amount); +x along the principal
///      axis of the swings (the long axis of the region). So
///      a'_i = P^-1 d_i lies around +z and a star-shaped polygon about +z
///      can hold it;
///   swing: a polygon of N vertices holding the swings (all of them, or the
///      `coverage` fraction least outlying: polar angle over the typical
///      reach in that direction) with `margin` around each
///      (swing_polygon.h);
///   twist: the shortest arc holding the `coverage` fraction of the
///      twists, widened by the margin at both ends; none when that reaches
///      around the circle.
/// Every fitted joint is then evaluated by the core on every training
/// sample; at coverage 1 a sample the float32 evaluation puts just outside
/// widens the internal safety margin (from 0.001 degrees, x4 a try) and
/// the joint is refitted, so that all of them are inside.
#ifndef JOINTLIMITS_FIT_FIT_H_
#define JOINTLIMITS_FIT_FIT_H_

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "glm/vec3.hpp"
#include "jointlimits/core/limit_spec.h"
#include "jointlimits/fit/joint_motion.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::fit {

struct FitOptions {
  /// The limit set's name.
  std::string name = "fitted";
  /// Joints to fit, in this order; empty: the default selection
  /// (GatherJointMotion).
  std::vector<std::string> joints;
  /// Key orientations of each swing polygon.
  int vertices = 12;
  /// Fraction of the samples the swing and twist limits each hold, (0, 1].
  double coverage = 1.0;
  /// Angular margin (degrees) around every held swing and at both ends of
  /// the twist arc.
  double margin_deg = 5.0;
  /// Also fit each joint's max_speed_deg_s (speed_fit.h): the
  /// `speed_coverage` quantile of the speeds observed frame to frame, in
  /// (0, 1], times (1 + speed_margin), speed_margin >= 0. The defaults, twice
  /// the 99th percentile, keep a capture glitch (a joint of the CMU clips
  /// jumps at 10000 deg/s once) out of the limit, so that a 90-degree jump in
  /// one 60 Hz frame is still too fast, while the other clips of the same
  /// subject raise alarms on 0.07 % of their joint-frames (the measurement:
  /// client/cpp/tests/speed_motion_test.cc).
  bool speed = false;
  double speed_coverage = 0.99;
  double speed_margin = 1.0;
};

/// Checks the options: INVALID_ARGUMENT naming the field.
absl::Status ValidateFitOptions(const FitOptions& options);

struct JointFitReport {
  std::string joint;
  std::string parent;
  size_t samples = 0;
  size_t clips = 0;  ///< clips that have the joint
  /// Fractions of the training samples the core finds inside (swing and
  /// twist both; each alone).
  double inside_fraction = 0.0;
  double swing_inside_fraction = 0.0;
  double twist_inside_fraction = 0.0;
  /// The swing polygon's area and that of the smallest circular cone about
  /// the same centre holding the same swings with the same margin.
  double polygon_area_sr = 0.0;
  double cone_area_sr = 0.0;
  double cone_half_angle_deg = 0.0;
  int vertices = 0;
  /// Swings the polygon cannot hold (beyond 179 degrees from the centre).
  size_t unreachable_swings = 0;
  bool twist_limited = false;
  double twist_min_deg = -180.0;  ///< the limit, after centring
  double twist_max_deg = 180.0;
  /// Width of the shortest arc holding the fraction, before the margin.
  double twist_observed_arc_deg = 0.0;
  BoneSource bone_source = BoneSource::kNone;
  glm::dvec3 bone{0.0, 0.0, 1.0};    ///< in the joint's frame
  glm::dvec3 centre{0.0, 0.0, 1.0};  ///< in the parent's frame
  /// Angle from the centre of the smallest cap holding the swings to the
  /// chosen centre (moved to where the twists are most compact).
  double centre_shift_deg = 0.0;
  double bone_spread_deg = 0.0;
  double motion_range_deg = 0.0;
  /// The internal margin added to hold every sample after float32 rounding.
  double safety_deg = 0.0;
  /// With FitOptions::speed: the fitted max_speed_deg_s (else 0), the
  /// speed quantile it came from, the fastest speed observed, and the frame
  /// pairs measured.
  double max_speed_deg_s = 0.0;
  double speed_quantile_deg_s = 0.0;
  double speed_observed_max_deg_s = 0.0;
  size_t speed_pairs = 0;
};

struct FitClipInfo {
  std::string source;
  size_t frames = 0;
  double frame_time_s = 0.0;
};

struct FitReport {
  FitOptions options;
  std::vector<FitClipInfo> clips;
  std::vector<JointFitReport> joints;  ///< in the limit set's order
  std::vector<SkippedJoint> skipped;
};

struct FitResult {
  LimitSetSpec limit_set;
  FitReport report;
};

/// Fits one joint (FitOptions::name and joints unused).
struct JointFit {
  JointLimitSpec limit;
  JointFitReport report;
};
absl::StatusOr<JointFit> FitJoint(const JointMotion& motion,
                                  const FitOptions& options);

/// GatherJointMotion, then FitJoint for each joint. INVALID_ARGUMENT for bad
/// options, no clips, no joint to fit, or GatherJointMotion's errors.
absl::StatusOr<FitResult> FitLimitSet(std::span<const motion::BvhClip> clips,
                                      const FitOptions& options);

}  // namespace jointlimits::fit

#endif  // JOINTLIMITS_FIT_FIT_H_
