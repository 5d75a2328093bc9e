// FitJoint and FitLimitSet (fit/fit.h).
#include "jointlimits/fit/fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "glm/glm.hpp"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/fit/speed_fit.h"
#include "jointlimits/fit/sphere_stats.h"
#include "jointlimits/fit/swing_polygon.h"
#include "jointlimits/motion/quat.h"

namespace jointlimits::fit {
namespace {

using motion::kDegPerRad;
using motion::kRadPerDeg;

constexpr double kPi = std::numbers::pi;
const glm::dvec3 kZ(0.0, 0.0, 1.0);

/// Sectors of azimuth over which coverage < 1 trims the farthest swings.
constexpr int kTrimSectors = 36;
/// The first internal safety margin, and how many times it may grow x4.
constexpr double kFirstSafetyDeg = 0.001;
constexpr int kSafetyTries = 6;
/// The twist-compact centre stays within this fraction of the swing cap's
/// radius of the swing centre.
constexpr double kTwistSearchFraction = 0.5;
/// What a degree of the centre's move costs, in degrees of twist arc.
constexpr double kShiftCost = 0.25;

glm::dquat RotationZ(double angle_rad) {
  return motion::AxisRotation(2, angle_rad);
}

double PolarOf(const glm::dvec3& d) {
  return std::atan2(std::hypot(d.x, d.y), d.z);
}

WireQuat ToWire(const glm::dquat& q) {
  const std::array<double, 4> xyzw = motion::ToXyzw(glm::normalize(q));
  return {static_cast<float>(xyzw[0]), static_cast<float>(xyzw[1]),
          static_cast<float>(xyzw[2]), static_cast<float>(xyzw[3])};
}

/// P: +z on `centre`, +x along the principal axis of the directions' spread
/// (their azimuthal equidistant projection about the centre), pointing to
/// the farther end.
glm::dquat ParentFrame(const glm::dvec3& centre,
                       std::span<const glm::dvec3> directions) {
  const glm::dquat p0 = motion::DirectRotation(kZ, centre);
  const glm::dquat inv = glm::conjugate(p0);
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  std::vector<std::array<double, 2>> xy;
  xy.reserve(directions.size());
  for (const glm::dvec3& d : directions) {
    const glm::dvec3 a = inv * d;
    const double psi = PolarOf(a);
    const double r = std::hypot(a.x, a.y);
    const double x = r > 0.0 ? psi * a.x / r : 0.0;
    const double y = r > 0.0 ? psi * a.y / r : 0.0;
    xy.push_back({x, y});
    sxx += x * x;
    syy += y * y;
    sxy += x * y;
  }
  double theta = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  double hi = 0.0, lo = 0.0;
  for (const auto& [x, y] : xy) {
    const double t = x * std::cos(theta) + y * std::sin(theta);
    hi = std::max(hi, t);
    lo = std::min(lo, t);
  }
  if (-lo > hi) theta += kPi;
  return p0 * RotationZ(theta);
}

/// The swings coverage keeps: the ceil(coverage * n) least outlying, a
/// swing's outlyingness its polar angle over the typical reach in its
/// direction (the 90th percentile of the polar angles in its 10-degree
/// sector of azimuth and the two beside it). Trimming by that ratio rather
/// than by polar angle alone keeps the far ends of long regions (a knee's
/// arc) and drops isolated glitches wherever they are.
std::vector<size_t> HeldSwings(std::span<const glm::dvec3> swings,
                               double coverage) {
  const size_t n = swings.size();
  std::vector<size_t> held(n);
  for (size_t i = 0; i < n; ++i) held[i] = i;
  if (coverage >= 1.0 || n == 0) return held;
  std::vector<int> sector(n);
  std::vector<double> polar(n);
  std::array<std::vector<double>, kTrimSectors> by_sector;
  for (size_t i = 0; i < n; ++i) {
    const glm::dvec3& a = swings[i];
    double az = std::atan2(a.y, a.x);
    if (az < 0.0) az += 2.0 * kPi;
    sector[i] = std::min(kTrimSectors - 1,
                         static_cast<int>(az / (2.0 * kPi) * kTrimSectors));
    polar[i] = PolarOf(a);
    by_sector[sector[i]].push_back(polar[i]);
  }
  std::array<double, kTrimSectors> reach{};
  for (int s = 0; s < kTrimSectors; ++s) {
    std::vector<double> near;
    for (int d = -1; d <= 1; ++d) {
      const auto& v = by_sector[(s + d + kTrimSectors) % kTrimSectors];
      near.insert(near.end(), v.begin(), v.end());
    }
    if (near.empty()) continue;
    const size_t k = static_cast<size_t>(0.9 * (near.size() - 1));
    std::nth_element(near.begin(), near.begin() + k, near.end());
    reach[s] = std::max(near[k], 1e-6);
  }
  std::vector<std::pair<double, size_t>> score(n);
  for (size_t i = 0; i < n; ++i) {
    score[i] = {polar[i] / reach[sector[i]], i};
  }
  std::sort(score.begin(), score.end());
  const size_t keep = std::clamp<size_t>(
      static_cast<size_t>(std::ceil(coverage * static_cast<double>(n) - 1e-9)),
      1, n);
  held.clear();
  for (size_t k = 0; k < keep; ++k) held.push_back(score[k].second);
  std::sort(held.begin(), held.end());
  return held;
}

/// Twist angles (radians) of the samples in a constraint frame with +z on
/// `centre` and the child frame's +z on the bone (rolls left at zero: they
/// only shift every twist by one angle).
std::vector<double> Twists(const glm::dvec3& centre, const JointMotion& m) {
  const glm::dquat parent_inv =
      glm::conjugate(motion::DirectRotation(kZ, centre));
  const glm::dquat child = motion::DirectRotation(kZ, m.bone);
  std::vector<double> twists(m.rotations.size());
  for (size_t i = 0; i < m.rotations.size(); ++i) {
    glm::dquat qc = parent_inv * m.rotations[i] * child;
    if (qc.w < 0.0 || (qc.w == 0.0 && qc.z < 0.0)) qc = -qc;
    twists[i] = 2.0 * std::atan2(qc.z, qc.w);
  }
  return twists;
}

/// Twist depends on the reference axis: measured about another +z, the
/// same rotations have twists shifted by an amount that varies with the
/// swing (the holonomy of the path from one reference to the other). The
/// arc holding the twists is narrowest about the axis the motion's twist
/// is least coupled to its swing. Moving the centre off the swings costs
/// too (the polygon is drawn about it), so the centre moves only as far as
/// each degree of it narrows the twist arc by more than kShiftCost degrees:
/// a pattern search (8 bearings, steps halved from a quarter of the cap
/// radius down to 0.02 degrees) minimizes width + kShiftCost shift within
/// `max_shift_rad`. On real
/// joints the centre rarely moves; on motion whose twist is uncoupled about
/// some axis (a limit set's own frame) it finds that axis.
glm::dvec3 TwistCompactCentre(const glm::dvec3& start, double max_shift_rad,
                              const JointMotion& m, double coverage) {
  auto width = [&](const glm::dvec3& c) {
    return ShortestArc(Twists(c, m), coverage).width_rad +
           kShiftCost * motion::AngleBetween(c, start);
  };
  glm::dvec3 best = start;
  double best_width = width(start);
  double step = std::clamp(0.25 * max_shift_rad / kTwistSearchFraction,
                           0.5 * kRadPerDeg, 10.0 * kRadPerDeg);
  while (step >= 0.02 * kRadPerDeg && max_shift_rad > 0.0) {
    const glm::dquat frame = motion::DirectRotation(kZ, best);
    glm::dvec3 candidate_best = best;
    double candidate_width = best_width;
    for (int k = 0; k < 8; ++k) {
      const double bearing = k * kPi / 4.0;
      const glm::dvec3 axis(-std::sin(bearing), std::cos(bearing), 0.0);
      const glm::dvec3 c = frame * (glm::angleAxis(step, axis) * kZ);
      if (motion::AngleBetween(c, start) > max_shift_rad) continue;
      const double w = width(c);
      if (w < candidate_width - 1e-9) {
        candidate_width = w;
        candidate_best = c;
      }
    }
    if (candidate_width < best_width) {
      best = glm::normalize(candidate_best);
      best_width = candidate_width;
    } else {
      step *= 0.5;
    }
  }
  return best;
}

struct Verdict {
  size_t inside = 0, swing_inside = 0, twist_inside = 0;
};

absl::StatusOr<Verdict> Evaluate(const JointLimitSpec& limit,
                                 const std::vector<float>& rotations) {
  LimitSetSpec spec;
  spec.name = "fit";
  spec.joints.push_back(limit);
  absl::StatusOr<std::shared_ptr<const CompiledLimitSet>> compiled =
      CompiledLimitSet::Compile(spec);
  if (!compiled.ok()) {
    return absl::InternalError(
        absl::StrCat("the fitted limit of joint \"", limit.joint,
                     "\" does not compile: ", compiled.status().message()));
  }
  const size_t n = rotations.size() / 4;
  std::vector<uint8_t> status(n);
  EvalInput in;
  in.rotations = rotations.data();
  in.frame_count = n;
  EvalOutput out;
  out.status = status.data();
  (*compiled)->Evaluate(in, out);
  Verdict v;
  for (uint8_t s : status) {
    if ((s & kStatusOutside) == 0) ++v.inside;
    if ((s & kStatusSwingOutside) == 0) ++v.swing_inside;
    if ((s & kStatusTwistOutside) == 0) ++v.twist_inside;
  }
  return v;
}

}  // namespace

absl::Status ValidateFitOptions(const FitOptions& options) {
  if (options.vertices < 3 ||
      options.vertices > static_cast<int>(kMaxPolygonVertices)) {
    return absl::InvalidArgumentError(
        absl::StrCat("vertices is ", options.vertices, ", must be in [3, ",
                     kMaxPolygonVertices, "]"));
  }
  if (!(options.coverage > 0.0 && options.coverage <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("coverage is ", options.coverage, ", must be in (0, 1]"));
  }
  if (!(options.margin_deg >= 0.0 && options.margin_deg < 90.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "margin_deg is ", options.margin_deg, ", must be in [0, 90)"));
  }
  if (!(options.speed_coverage > 0.0 && options.speed_coverage <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "speed_coverage is ", options.speed_coverage, ", must be in (0, 1]"));
  }
  if (!(options.speed_margin >= 0.0 && options.speed_margin <= 100.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "speed_margin is ", options.speed_margin, ", must be in [0, 100]"));
  }
  return absl::OkStatus();
}

namespace {

/// The limit fitted with +z on `centre`: frames, polygon, twist range, and
/// the core's verdict on every training sample (the safety margin grown
/// until every one is inside at coverage 1).
absl::StatusOr<JointFit> FitAbout(const glm::dvec3& centre,
                                  const JointMotion& motion,
                                  std::span<const glm::dvec3> directions,
                                  std::span<const glm::dvec3> kept,
                                  const std::vector<float>& samples,
                                  const FitOptions& options) {
  const size_t n = directions.size();
  JointFit fit;
  JointFitReport& report = fit.report;
  report.centre = centre;
  const glm::dquat parent = ParentFrame(centre, kept);
  const glm::dquat parent_inv = glm::conjugate(parent);
  std::vector<glm::dvec3> swings(n);
  for (size_t i = 0; i < n; ++i) swings[i] = parent_inv * directions[i];
  std::vector<glm::dvec3> held_swings;
  double farthest = 0.0;
  for (size_t i : HeldSwings(swings, options.coverage)) {
    held_swings.push_back(swings[i]);
    farthest = std::max(farthest, PolarOf(swings[i]));
  }

  // Twist about the bone; the child frame's roll centres its arc on 0.
  const glm::dquat child0 = motion::DirectRotation(kZ, motion.bone);
  std::vector<double> twists(n);
  for (size_t i = 0; i < n; ++i) {
    glm::dquat qc = parent_inv * motion.rotations[i] * child0;
    if (qc.w < 0.0 || (qc.w == 0.0 && qc.z < 0.0)) qc = -qc;
    twists[i] = 2.0 * std::atan2(qc.z, qc.w);
  }
  const Arc arc = ShortestArc(twists, options.coverage);
  const glm::dquat child = child0 * RotationZ(-arc.centre_rad);
  report.twist_observed_arc_deg = arc.width_rad * kDegPerRad;

  double safety_deg = kFirstSafetyDeg;
  for (int attempt = 0; attempt < kSafetyTries; ++attempt, safety_deg *= 4) {
    const double margin_rad = (options.margin_deg + safety_deg) * kRadPerDeg;
    PolygonFitOptions polygon_options;
    polygon_options.vertices = options.vertices;
    polygon_options.margin_rad = margin_rad;
    const PolygonFit polygon = FitSwingPolygon(held_swings, polygon_options);

    JointLimitSpec& limit = fit.limit;
    limit = JointLimitSpec{};
    limit.joint = motion.joint;
    limit.parent_frame = ToWire(parent);
    limit.child_frame = ToWire(child);
    limit.swing = polygon.polygon;
    const double half_twist = 0.5 * arc.width_rad + margin_rad;
    report.twist_limited = half_twist < kPi;
    if (report.twist_limited) {
      limit.twist =
          TwistRange{-half_twist * kDegPerRad, half_twist * kDegPerRad};
      report.twist_min_deg = -half_twist * kDegPerRad;
      report.twist_max_deg = half_twist * kDegPerRad;
    } else {
      report.twist_min_deg = -180.0;
      report.twist_max_deg = 180.0;
    }
    report.polygon_area_sr = PolygonArea(polygon.polygon);
    report.vertices = static_cast<int>(polygon.polygon.vertices.size());
    report.unreachable_swings = polygon.unreachable;
    report.cone_half_angle_deg =
        std::min(180.0, (farthest + margin_rad) * kDegPerRad);
    report.cone_area_sr = ConeArea(report.cone_half_angle_deg * kRadPerDeg);
    report.safety_deg = safety_deg;

    absl::StatusOr<Verdict> verdict = Evaluate(limit, samples);
    if (!verdict.ok()) return verdict.status();
    report.inside_fraction = static_cast<double>(verdict->inside) / n;
    report.swing_inside_fraction =
        static_cast<double>(verdict->swing_inside) / n;
    report.twist_inside_fraction =
        static_cast<double>(verdict->twist_inside) / n;
    if (options.coverage < 1.0 || verdict->inside == n ||
        polygon.unreachable > 0) {
      break;
    }
  }
  return fit;
}

/// The size of a fitted limit in SO(3), roughly: swing area times twist
/// width.
double Volume(const JointFitReport& r) {
  return r.polygon_area_sr * (r.twist_max_deg - r.twist_min_deg);
}

}  // namespace

absl::StatusOr<JointFit> FitJoint(const JointMotion& motion,
                                  const FitOptions& options) {
  if (absl::Status s = ValidateFitOptions(options); !s.ok()) return s;
  const size_t n = motion.rotations.size();
  if (n == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("joint \"", motion.joint, "\" has no samples"));
  }
  // Swing directions of the bone in the parent's frame.
  std::vector<glm::dvec3> directions(n);
  for (size_t i = 0; i < n; ++i) {
    directions[i] = glm::normalize(motion.rotations[i] * motion.bone);
  }
  std::vector<float> samples(n * 4);
  for (size_t i = 0; i < n; ++i) {
    const std::array<double, 4> q = motion::ToXyzw(motion.rotations[i]);
    for (int k = 0; k < 4; ++k) samples[i * 4 + k] = static_cast<float>(q[k]);
  }
  // The centre of the smallest cap holding the swings (at coverage < 1,
  // the held ones, chosen about the first centre).
  glm::dvec3 centre = SmallestCapCentre(directions);
  std::vector<glm::dvec3> swings(n);
  const glm::dquat inv = glm::conjugate(ParentFrame(centre, directions));
  for (size_t i = 0; i < n; ++i) swings[i] = inv * directions[i];
  std::vector<glm::dvec3> kept;
  for (size_t i : HeldSwings(swings, options.coverage)) {
    kept.push_back(directions[i]);
  }
  if (options.coverage < 1.0) centre = SmallestCapCentre(kept);
  double cap = 0.0;
  for (const glm::dvec3& d : kept) {
    cap = std::max(cap, motion::AngleBetween(centre, d));
  }
  absl::StatusOr<JointFit> fit =
      FitAbout(centre, motion, directions, kept, samples, options);
  if (!fit.ok()) return fit.status();
  // The twist-compact centre, kept if it gives the smaller limit.
  const glm::dvec3 compact = TwistCompactCentre(
      centre, kTwistSearchFraction * cap, motion, options.coverage);
  if (motion::AngleBetween(compact, centre) > 0.0) {
    absl::StatusOr<JointFit> other =
        FitAbout(compact, motion, directions, kept, samples, options);
    if (!other.ok()) return other.status();
    if (Volume(other->report) < Volume(fit->report)) {
      other->report.centre_shift_deg =
          motion::AngleBetween(compact, centre) * kDegPerRad;
      fit = std::move(other);
    }
  }
  JointFitReport& report = fit->report;
  report.joint = motion.joint;
  report.parent = motion.parent;
  report.samples = n;
  report.clips = motion.runs.size();
  report.bone = motion.bone;
  report.bone_source = motion.bone_source;
  report.bone_spread_deg = motion.bone_spread_rad * kDegPerRad;
  report.motion_range_deg = motion.motion_range_rad * kDegPerRad;
  if (options.speed) {
    const SpeedFit speed =
        FitSpeed(motion, options.speed_coverage, options.speed_margin);
    fit->limit.max_speed_deg_s = speed.max_speed_deg_s;
    report.max_speed_deg_s = speed.max_speed_deg_s;
    report.speed_quantile_deg_s = speed.quantile_deg_s;
    report.speed_observed_max_deg_s = speed.observed_max_deg_s;
    report.speed_pairs = speed.pairs;
  }
  return fit;
}

absl::StatusOr<FitResult> FitLimitSet(std::span<const motion::BvhClip> clips,
                                      const FitOptions& options) {
  if (absl::Status s = ValidateFitOptions(options); !s.ok()) return s;
  if (clips.empty()) return absl::InvalidArgumentError("no clips to fit");
  FitResult result;
  result.report.options = options;
  for (const motion::BvhClip& clip : clips) {
    result.report.clips.push_back(
        {clip.source, clip.frame_count, clip.frame_time_s});
  }
  absl::StatusOr<std::vector<JointMotion>> motions =
      GatherJointMotion(clips, options.joints, &result.report.skipped);
  if (!motions.ok()) return motions.status();
  if (motions->empty()) {
    return absl::InvalidArgumentError(
        "no joint to fit: every joint is a root, has no rotation channels or "
        "does not move");
  }
  if (motions->size() > kMaxJointsPerSet) {
    return absl::InvalidArgumentError(absl::StrCat(
        motions->size(), " joints to fit, more than a limit set holds (",
        kMaxJointsPerSet, "); choose some with --joints"));
  }
  result.limit_set.name = options.name;
  for (const JointMotion& m : *motions) {
    absl::StatusOr<JointFit> joint = FitJoint(m, options);
    if (!joint.ok()) return joint.status();
    result.limit_set.joints.push_back(std::move(joint->limit));
    result.report.joints.push_back(std::move(joint->report));
  }
  return result;
}

}  // namespace jointlimits::fit
