// `jointlimits fit CLIP.bvh [CLIP.bvh ...] --out set.json`: a limit set
// fitted to motion capture (jointlimits/fit/fit.h gives the method), with a
// per-joint summary on stdout and optionally a JSON report.
#ifndef JOINTLIMITS_CLIENT_CLI_FIT_COMMAND_H_
#define JOINTLIMITS_CLIENT_CLI_FIT_COMMAND_H_

#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "jointlimits/fit/fit.h"

namespace jointlimits::cli {

class FitCommand {
 public:
  /// Adds the `fit` subcommand and its flags to `app`.
  explicit FitCommand(CLI::App* app);
  bool chosen() const { return cmd_->parsed(); }
  int Run() const;

 private:
  CLI::App* cmd_;
  std::vector<std::string> clips_;
  std::string out_;
  std::string report_;
  std::string joints_;
  fit::FitOptions options_;
};

}  // namespace jointlimits::cli

#endif  // JOINTLIMITS_CLIENT_CLI_FIT_COMMAND_H_
