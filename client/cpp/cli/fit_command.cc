#include "cli/fit_command.h"

#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "cli/command_support.h"
#include "cli/exit_codes.h"
#include "cli/pose_csv.h"
#include "jointlimits/fit/report_json.h"
#include "jointlimits/motion/bvh.h"
#include "wire/convert.h"
#include "wire/limit_set_file.h"
#include "wire/names.h"

namespace jointlimits::cli {
namespace {

std::string TwistText(const fit::JointFitReport& j) {
  if (!j.twist_limited) return "none";
  return absl::StrFormat("[%.1f, %.1f]", j.twist_min_deg, j.twist_max_deg);
}

}  // namespace

FitCommand::FitCommand(CLI::App* app) {
  cmd_ = app->add_subcommand(
      "fit",
      "Fit a limit set to BVH clips: per joint, constraint frames, a swing "
      "polygon and a twist range holding the observed motion");
  cmd_->add_option("CLIPS", clips_, "BVH files, matched joint by joint by name")
      ->required();
  cmd_->add_option("--out", out_,
                   "The limit-set file to write (protobuf JSON of LimitSet)")
      ->required();
  cmd_->add_option("--name", options_.name,
                   "The set's name (default: the --out file's name without "
                   "its extension)");
  cmd_->add_option("--joints", joints_,
                   "Comma-separated joints to fit, in this order (default: "
                   "every joint with rotation channels that moves and is not "
                   "a root of any clip)");
  cmd_->add_option("--vertices", options_.vertices,
                   "Key orientations per swing polygon")
      ->check(CLI::Range(3, 1024))
      ->capture_default_str();
  cmd_->add_option("--coverage", options_.coverage,
                   "Fraction of the samples each limit holds, in (0, 1]")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  cmd_->add_option("--margin-deg", options_.margin_deg,
                   "Margin in degrees around every held swing and at both "
                   "ends of the twist range")
      ->check(CLI::Range(0.0, 89.0))
      ->capture_default_str();
  cmd_->add_flag("--speed", options_.speed,
                 "Also fit each joint's max_speed_deg_s from the speeds "
                 "observed frame to frame (at each clip's Frame Time)");
  cmd_->add_option("--speed-coverage", options_.speed_coverage,
                   "With --speed: the quantile F of the observed speeds the "
                   "limit starts from, in (0, 1] (1: the fastest)")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  cmd_->add_option("--speed-margin", options_.speed_margin,
                   "With --speed: the limit is the F quantile x (1 + M)")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  cmd_->add_option("--report", report_,
                   "Also write a JSON report: per joint samples, fraction "
                   "inside, polygon and cone areas, twist range");
}

int FitCommand::Run() const {
  fit::FitOptions options = options_;
  if (!cmd_->get_option("--name")->count()) {
    options.name = std::filesystem::path(out_).stem().string();
    if (!wire::IsValidLimitSetName(options.name)) {
      return CommandError(
          kExitUsage,
          absl::StrCat("the --out file's name \"", options.name,
                       "\" is not a valid set name "
                       "([A-Za-z0-9][A-Za-z0-9_.-]{0,127}): give --name"));
    }
  } else if (!wire::IsValidLimitSetName(options.name)) {
    return CommandError(kExitUsage,
                        absl::StrCat("--name \"", options.name,
                                     "\" must match [A-Za-z0-9][A-Za-z0-9_.-]"
                                     "{0,127}"));
  }
  if (!joints_.empty()) {
    options.joints = absl::StrSplit(joints_, ',', absl::SkipWhitespace());
    for (std::string& j : options.joints) {
      j = std::string(absl::StripAsciiWhitespace(j));
    }
  }
  std::vector<motion::BvhClip> clips;
  size_t frames = 0;
  for (const std::string& path : clips_) {
    absl::StatusOr<motion::BvhClip> clip = motion::ReadBvhFile(path);
    if (!clip.ok()) return CommandError(kExitInput, clip.status().message());
    frames += clip->frame_count;
    clips.push_back(*std::move(clip));
  }
  absl::StatusOr<fit::FitResult> result = fit::FitLimitSet(clips, options);
  if (!result.ok()) return CommandError(kExitInput, result.status().message());

  absl::Status written = WriteTextFile(
      out_, wire::LimitSetToJson(wire::FromLimitSetSpec(result->limit_set)));
  if (!written.ok()) return CommandError(kExitOutput, written.message());
  if (!report_.empty()) {
    written = WriteTextFile(report_,
                            fit::FitReportToJson(result->report, options.name));
    if (!written.ok()) return CommandError(kExitOutput, written.message());
  }
  std::ostream& out = out_ == "-" ? std::cerr : std::cout;
  out << absl::StrFormat(
      "fit: %d clip(s), %d frames: %d joints fitted, %d skipped%s; wrote %s "
      "(set \"%s\")\n",
      clips.size(), frames, result->report.joints.size(),
      result->report.skipped.size(),
      report_.empty() ? "" : absl::StrCat(" (reasons in ", report_, ")"),
      out_ == "-" ? "<stdout>" : out_, options.name);
  out << absl::StrFormat(
      "%-28s %8s %7s %10s %10s %6s  %-16s%s\n", "joint", "samples", "inside",
      "polygon_sr", "cone_sr", "ratio", "twist_deg",
      options.speed ? " max_speed_deg_s (observed max)" : "");
  for (const fit::JointFitReport& j : result->report.joints) {
    out << absl::StrFormat(
        "%-28s %8d %7.4f %10.4f %10.4f %6.3f  %-16s%s\n", j.joint, j.samples,
        j.inside_fraction, j.polygon_area_sr, j.cone_area_sr,
        j.cone_area_sr > 0 ? j.polygon_area_sr / j.cone_area_sr : 0.0,
        TwistText(j),
        options.speed ? absl::StrFormat(" %15.1f (%.1f)", j.max_speed_deg_s,
                                        j.speed_observed_max_deg_s)
                      : "");
  }
  return kExitOk;
}

}  // namespace jointlimits::cli
