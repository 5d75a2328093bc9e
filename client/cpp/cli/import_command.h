// `jointlimits import CLIP.bvh --out poses.csv [--joints A,B | --limits
// set.json]`: a BVH clip's local joint rotations as the pose CSV of check
// and clamp (frame,joint,x,y,z,w; frame the 0-based frame index, joint the
// BVH joint name, one row per frame and joint with rotation channels; with
// --joints or --limits only those joints, in that order).
#ifndef JOINTLIMITS_CLIENT_CLI_IMPORT_COMMAND_H_
#define JOINTLIMITS_CLIENT_CLI_IMPORT_COMMAND_H_

#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "jointlimits/motion/bvh.h"

namespace jointlimits::cli {

/// The pose CSV text of every frame of `clip`, for the rotation slots
/// `slots` (in that order).
std::string FormatClipPoseCsv(const motion::BvhClip& clip,
                              const std::vector<int>& slots);

class ImportCommand {
 public:
  /// Adds the `import` subcommand and its flags to `app`.
  explicit ImportCommand(CLI::App* app);
  /// Whether the command line chose this command.
  bool chosen() const { return cmd_->parsed(); }
  int Run() const;

 private:
  CLI::App* cmd_;
  std::string bvh_;
  std::string out_;
  std::string joints_;
  std::string limits_;
};

}  // namespace jointlimits::cli

#endif  // JOINTLIMITS_CLIENT_CLI_IMPORT_COMMAND_H_
