#include "cli/check_bvh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "jointlimits/core/evaluate.h"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::cli {

absl::StatusOr<PoseTable> ReadBvhPoses(const std::string& path,
                                       const std::vector<std::string>& joints,
                                       std::vector<std::string>* absent) {
  absl::StatusOr<motion::BvhClip> clip = motion::ReadBvhFile(path);
  if (!clip.ok()) return clip.status();
  std::vector<std::string> missing;
  PoseTable table;
  table.joint_count = joints.size();
  table.rotations = motion::RotationsForJoints(*clip, joints, &missing);
  const absl::flat_hash_set<std::string> gone(missing.begin(), missing.end());
  table.frames.reserve(clip->frame_count);
  for (size_t f = 0; f < clip->frame_count; ++f) {
    table.frames.push_back(absl::StrCat(f));
  }
  table.rows.reserve(clip->frame_count * (joints.size() - gone.size()));
  for (size_t f = 0; f < clip->frame_count; ++f) {
    for (size_t j = 0; j < joints.size(); ++j) {
      if (gone.contains(joints[j])) continue;
      table.rows.push_back({table.frames[f], joints[j], f, j, 0});
    }
  }
  // The speed rule's timestamps: frame f at f x Frame Time.
  table.frame_time_us.reserve(clip->frame_count);
  for (size_t f = 0; f < clip->frame_count; ++f) {
    table.frame_time_us.push_back(
        std::llround(static_cast<double>(f) * clip->frame_time_s * 1e6));
  }
  if (absent != nullptr) *absent = std::move(missing);
  return table;
}

std::string FormatBvhCheckSummary(const PoseTable& table,
                                  const PoseResults& results,
                                  const std::vector<std::string>& joints,
                                  const std::vector<std::string>& absent) {
  const absl::flat_hash_set<std::string> gone(absent.begin(), absent.end());
  const size_t jc = table.joint_count;
  const bool speed = !results.speed_excess_deg_s.empty();
  std::string out = absl::StrFormat("%-28s %14s %20s %20s %13s", "joint",
                                    "frames_outside", "max_swing_excess_deg",
                                    "max_twist_excess_deg", "first_outside");
  if (speed) {
    absl::StrAppendFormat(&out, " %15s %22s %14s", "frames_too_fast",
                          "max_speed_excess_deg_s", "first_too_fast");
  }
  out += "\n";
  for (size_t j = 0; j < joints.size(); ++j) {
    if (gone.contains(joints[j])) continue;
    size_t outside = 0;
    float swing = 0.0f, twist = 0.0f;
    int64_t first = -1;
    for (size_t f = 0; f < table.frames.size(); ++f) {
      const size_t i = f * jc + j;
      if (results.status[i] & (kStatusOutside | kStatusInvalidInput)) {
        ++outside;
        if (first < 0) first = static_cast<int64_t>(f);
      }
      swing = std::max(swing, results.swing_excess_deg[i]);
      twist = std::max(twist, results.twist_excess_deg[i]);
    }
    absl::StrAppendFormat(&out, "%-28s %14d %20.3f %20.3f %13s", joints[j],
                          outside, swing, twist,
                          first < 0 ? std::string("-") : absl::StrCat(first));
    if (speed) {
      size_t fast = 0;
      float excess = 0.0f;
      int64_t first_fast = -1;
      for (size_t f = 0; f < table.frames.size(); ++f) {
        const size_t i = f * jc + j;
        if (results.status[i] & kStatusTooFast) {
          ++fast;
          if (first_fast < 0) first_fast = static_cast<int64_t>(f);
        }
        excess = std::max(excess, results.speed_excess_deg_s[i]);
      }
      absl::StrAppendFormat(
          &out, " %15d %22.1f %14s", fast, excess,
          first_fast < 0 ? std::string("-") : absl::StrCat(first_fast));
    }
    out += "\n";
  }
  if (!absent.empty()) {
    absl::StrAppend(&out, "not in the clip (not evaluated): ",
                    absl::StrJoin(absent, ", "), "\n");
  }
  return out;
}

}  // namespace jointlimits::cli
