#include "validate.h"

#include <cmath>
#include <cstdint>
#include <set>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace jointlimits::internal {
namespace {

std::string Deg(double v) { return absl::StrFormat("%g", v); }

/// The smallest polar angle of a vertex and the smallest ellipse half angle,
/// in degrees. Below it a float32 limit degenerates: an ellipse's 1/a^2
/// overflows (a < ~1e-17 deg) and a polygon's vertices round onto +z
/// (polar < ~1e-36 deg), which gave non-finite clamps (fuzz finding
/// 2026-12-12). 0.001 deg is still ~140 times the angular resolution of a
/// float32 unit quaternion (2 * 2^-24 rad = 7e-6 deg), so a limit this tight
/// is a lock, not a rounding artifact.
constexpr double kMinAngleDeg = 1e-3;

absl::Status JointError(const std::string& joint, const std::string& what) {
  return absl::InvalidArgumentError(
      absl::StrCat("joint \"", joint, "\": ", what));
}

absl::Status CheckFrame(const std::string& joint, const char* field,
                        const WireQuat& q) {
  const double c[4] = {q.x, q.y, q.z, q.w};
  for (double v : c) {
    if (!std::isfinite(v)) {
      return JointError(joint,
                        absl::StrCat(field, ": component is not finite"));
    }
  }
  const double n =
      std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
  if (std::abs(n - 1.0) > 1e-3) {
    return JointError(joint, absl::StrFormat("%s: norm is %g, must be a unit "
                                             "quaternion (within 1e-3 of 1)",
                                             field, n));
  }
  return absl::OkStatus();
}

/// Azimuth gap from a to b, counter-clockwise, in [0, 360).
double CcwGap(double a, double b) {
  double g = std::fmod(b - a, 360.0);
  if (g < 0) g += 360.0;
  return g;
}

absl::Status CheckPolygon(const std::string& joint, const SwingPolygon& p) {
  const size_t n = p.vertices.size();
  if (n < 3) {
    return JointError(
        joint, absl::StrCat("polygon: has ", n, " vertices, needs at least 3"));
  }
  if (n > kMaxPolygonVertices) {
    return JointError(joint,
                      absl::StrCat("polygon: has ", n, " vertices, at most ",
                                   kMaxPolygonVertices, " allowed"));
  }
  for (size_t i = 0; i < n; ++i) {
    const KeyOrientation& v = p.vertices[i];
    if (!std::isfinite(v.polar_deg)) {
      return JointError(
          joint, absl::StrCat("vertex ", i, ": polar_deg is not finite"));
    }
    if (!std::isfinite(v.azimuth_deg)) {
      return JointError(
          joint, absl::StrCat("vertex ", i, ": azimuth_deg is not finite"));
    }
    if (!(v.polar_deg >= kMinAngleDeg && v.polar_deg < 180.0)) {
      return JointError(
          joint, absl::StrCat("vertex ", i, ": polar_deg is ", Deg(v.polar_deg),
                              ", must be in [", Deg(kMinAngleDeg), ", 180)"));
    }
  }
  double total = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const size_t j = (i + 1) % n;
    const double gap =
        CcwGap(p.vertices[i].azimuth_deg, p.vertices[j].azimuth_deg);
    if (!(gap > 0.0 && gap < 180.0)) {
      return JointError(
          joint, absl::StrCat("vertex ", i, ": azimuth gap to vertex ", j,
                              " is ", Deg(gap),
                              " deg, must be in (0, 180) "
                              "(vertices go counter-clockwise seen from +z)"));
    }
    total += gap;
  }
  const int64_t turns = std::lround(total / 360.0);
  if (turns != 1) {
    return JointError(joint,
                      absl::StrCat("polygon: vertices wind ", turns,
                                   " times around +z, must wind exactly once"));
  }
  return absl::OkStatus();
}

absl::Status CheckEllipse(const std::string& joint, const SwingEllipse& e) {
  const std::pair<const char*, double> fields[] = {
      {"half_angle_x_deg", e.half_angle_x_deg},
      {"half_angle_y_deg", e.half_angle_y_deg}};
  for (const auto& [name, v] : fields) {
    if (!std::isfinite(v)) {
      return JointError(joint,
                        absl::StrCat("ellipse: ", name, " is not finite"));
    }
    if (!(v >= kMinAngleDeg && v < 180.0)) {
      return JointError(
          joint, absl::StrCat("ellipse: ", name, " is ", Deg(v),
                              ", must be in [", Deg(kMinAngleDeg), ", 180)"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckTwist(const std::string& joint, const TwistRange& t) {
  const std::pair<const char*, double> fields[] = {{"min_deg", t.min_deg},
                                                   {"max_deg", t.max_deg}};
  for (const auto& [name, v] : fields) {
    if (!std::isfinite(v)) {
      return JointError(joint, absl::StrCat("twist: ", name, " is not finite"));
    }
    if (v < -180.0 || v > 180.0) {
      return JointError(joint, absl::StrCat("twist: ", name, " is ", Deg(v),
                                            ", must be in [-180, 180]"));
    }
  }
  if (t.min_deg > t.max_deg) {
    return JointError(
        joint, absl::StrCat("twist: min_deg ", Deg(t.min_deg),
                            " is greater than max_deg ", Deg(t.max_deg)));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateJoint(const JointLimitSpec& j) {
  if (auto s = CheckFrame(j.joint, "parent_frame", j.parent_frame); !s.ok()) {
    return s;
  }
  if (auto s = CheckFrame(j.joint, "child_frame", j.child_frame); !s.ok()) {
    return s;
  }
  if (const auto* p = std::get_if<SwingPolygon>(&j.swing)) {
    if (auto s = CheckPolygon(j.joint, *p); !s.ok()) return s;
  } else if (const auto* e = std::get_if<SwingEllipse>(&j.swing)) {
    if (auto s = CheckEllipse(j.joint, *e); !s.ok()) return s;
  }
  if (j.twist.has_value()) {
    if (auto s = CheckTwist(j.joint, *j.twist); !s.ok()) return s;
  }
  if (!std::isfinite(j.max_speed_deg_s)) {
    return JointError(j.joint, "max_speed_deg_s is not finite");
  }
  if (j.max_speed_deg_s < 0.0) {
    return JointError(
        j.joint, absl::StrCat("max_speed_deg_s is ", Deg(j.max_speed_deg_s),
                              ", must be >= 0 (0: no speed limit)"));
  }
  return absl::OkStatus();
}

absl::Status ValidateSet(const LimitSetSpec& spec) {
  if (spec.joints.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("limit set \"", spec.name,
                     "\": joints: is empty, needs at "
                     "least one joint"));
  }
  if (spec.joints.size() > kMaxJointsPerSet) {
    return absl::InvalidArgumentError(absl::StrCat(
        "limit set \"", spec.name, "\": joints: has ", spec.joints.size(),
        " joints, at most ", kMaxJointsPerSet, " allowed"));
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < spec.joints.size(); ++i) {
    const std::string& name = spec.joints[i].joint;
    if (name.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("limit set \"", spec.name,
                                                     "\": joints[", i,
                                                     "]: joint name is empty"));
    }
    if (name.size() > 128) {
      return absl::InvalidArgumentError(
          absl::StrCat("limit set \"", spec.name, "\": joints[", i,
                       "]: joint name is longer than 128 bytes"));
    }
    if (!seen.insert(name).second) {
      return JointError(
          name, absl::StrCat("joint: name is used twice (joints[", i, "])"));
    }
    if (auto s = ValidateJoint(spec.joints[i]); !s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace jointlimits::internal
