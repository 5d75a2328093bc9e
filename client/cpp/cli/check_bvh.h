// `jointlimits check --bvh CLIP.bvh (--set NAME | --limits set.json)
// [--out result.csv]`: a BVH clip's local rotations evaluated like a pose
// CSV, with a per-joint summary.
#ifndef JOINTLIMITS_CLIENT_CLI_CHECK_BVH_H_
#define JOINTLIMITS_CLIENT_CLI_CHECK_BVH_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "cli/pose_csv.h"

namespace jointlimits::cli {

/// The rotations of `path`'s joints named in `joints` (a limit set's order)
/// as a pose table: frame labels "0", "1", ..., one row per frame and joint
/// the clip has with rotation channels, and frame f's time f x Frame Time
/// (for the speed rule). The set's joints the clip lacks are the identity and
/// listed in `*absent`.
absl::StatusOr<PoseTable> ReadBvhPoses(const std::string& path,
                                       const std::vector<std::string>& joints,
                                       std::vector<std::string>* absent);

/// Per joint of `joints`: frames outside, largest swing and twist excess,
/// first frame outside (and, with speed results, frames too fast, largest
/// speed excess, first frame too fast); then the joints the clip lacks.
std::string FormatBvhCheckSummary(const PoseTable& table,
                                  const PoseResults& results,
                                  const std::vector<std::string>& joints,
                                  const std::vector<std::string>& absent);

}  // namespace jointlimits::cli

#endif  // JOINTLIMITS_CLIENT_CLI_CHECK_BVH_H_
