// FitReportToJson (fit/report_json.h).
#include "jointlimits/fit/report_json.h"

#include <string>

#include "nlohmann/json.hpp"

namespace jointlimits::fit {
namespace {

nlohmann::json Vec(const glm::dvec3& v) {
  return nlohmann::json::array({v.x, v.y, v.z});
}

nlohmann::json JointJson(const JointFitReport& j) {
  nlohmann::json twist;
  twist["limited"] = j.twist_limited;
  twist["observed_arc_deg"] = j.twist_observed_arc_deg;
  if (j.twist_limited) {
    twist["min_deg"] = j.twist_min_deg;
    twist["max_deg"] = j.twist_max_deg;
  } else {
    twist["reason"] =
        "the arc holding the observed twists, with the margin, covers the "
        "whole circle";
  }
  nlohmann::json swing = {
      {"vertices", j.vertices},
      {"polygon_area_sr", j.polygon_area_sr},
      {"cone_area_sr", j.cone_area_sr},
      {"cone_half_angle_deg", j.cone_half_angle_deg},
      {"polygon_over_cone",
       j.cone_area_sr > 0 ? j.polygon_area_sr / j.cone_area_sr : 0.0},
      {"centre_in_parent", Vec(j.centre)},
      {"centre_shift_deg", j.centre_shift_deg},
  };
  if (j.unreachable_swings > 0) {
    swing["unreachable_swings"] = j.unreachable_swings;
  }
  nlohmann::json out = {
      {"joint", j.joint},
      {"parent", j.parent},
      {"samples", j.samples},
      {"clips", j.clips},
      {"inside_fraction", j.inside_fraction},
      {"swing_inside_fraction", j.swing_inside_fraction},
      {"twist_inside_fraction", j.twist_inside_fraction},
      {"swing", swing},
      {"twist", twist},
      {"bone",
       {{"source", BoneSourceName(j.bone_source)},
        {"direction", Vec(j.bone)},
        {"spread_deg", j.bone_spread_deg}}},
      {"motion_range_deg", j.motion_range_deg},
      {"safety_margin_deg", j.safety_deg},
  };
  if (j.max_speed_deg_s > 0.0) {
    out["speed"] = {{"max_speed_deg_s", j.max_speed_deg_s},
                    {"quantile_deg_s", j.speed_quantile_deg_s},
                    {"observed_max_deg_s", j.speed_observed_max_deg_s},
                    {"frame_pairs", j.speed_pairs}};
  }
  return out;
}

}  // namespace

std::string FitReportToJson(const FitReport& report, const std::string& name) {
  nlohmann::json out;
  out["limit_set"] = name;
  out["options"] = {{"vertices", report.options.vertices},
                    {"coverage", report.options.coverage},
                    {"margin_deg", report.options.margin_deg}};
  if (report.options.speed) {
    out["options"]["speed_coverage"] = report.options.speed_coverage;
    out["options"]["speed_margin"] = report.options.speed_margin;
  }
  out["clips"] = nlohmann::json::array();
  for (const FitClipInfo& c : report.clips) {
    out["clips"].push_back({{"file", c.source},
                            {"frames", c.frames},
                            {"frame_time_s", c.frame_time_s}});
  }
  out["joints"] = nlohmann::json::array();
  for (const JointFitReport& j : report.joints) {
    out["joints"].push_back(JointJson(j));
  }
  out["skipped"] = nlohmann::json::array();
  for (const SkippedJoint& s : report.skipped) {
    out["skipped"].push_back({{"joint", s.joint}, {"reason", s.reason}});
  }
  return out.dump(2) + "\n";
}

}  // namespace jointlimits::fit
