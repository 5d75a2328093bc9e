#include "cli/import_command.h"

#include <iostream>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "cli/command_support.h"
#include "cli/exit_codes.h"
#include "cli/pose_csv.h"
#include "jointlimits/client/client.h"

namespace jointlimits::cli {

std::string FormatClipPoseCsv(const motion::BvhClip& clip,
                              const std::vector<int>& slots) {
  std::string out = "frame,joint,x,y,z,w\n";
  out.reserve(out.size() + clip.frame_count * slots.size() * 48);
  for (size_t f = 0; f < clip.frame_count; ++f) {
    const std::string frame = absl::StrCat(f);
    for (int s : slots) {
      const std::span<const float, 4> q = clip.Rotation(f, s);
      absl::StrAppend(&out, frame, ",",
                      clip.joints[clip.rotation_joints[s]].name, ",",
                      FormatFloat(q[0]), ",", FormatFloat(q[1]), ",",
                      FormatFloat(q[2]), ",", FormatFloat(q[3]), "\n");
    }
  }
  return out;
}

ImportCommand::ImportCommand(CLI::App* app) {
  cmd_ = app->add_subcommand(
      "import",
      "Write a BVH clip's local joint rotations as a pose CSV "
      "(frame,joint,x,y,z,w) for check and clamp");
  cmd_->add_option("CLIP", bvh_, "The BVH file")->required();
  cmd_->add_option("--out", out_, "The pose CSV to write ('-': stdout)")
      ->required();
  auto* joints = cmd_->add_option(
      "--joints", joints_,
      "Comma-separated joints to write, in this order (default: every joint "
      "with rotation channels, in file order)");
  auto* limits = cmd_->add_option(
      "--limits", limits_,
      "Write only the joints of this limit-set file, in its order (the ones "
      "the clip lacks are left out), so that check --in takes the CSV");
  joints->excludes(limits);
  limits->excludes(joints);
}

int ImportCommand::Run() const {
  absl::StatusOr<motion::BvhClip> clip = motion::ReadBvhFile(bvh_);
  if (!clip.ok()) return CommandError(kExitInput, clip.status().message());
  std::vector<int> slots;
  std::vector<std::string> left_out;
  if (!joints_.empty() || !limits_.empty()) {
    std::vector<std::string> names;
    if (!limits_.empty()) {
      absl::StatusOr<v1::LimitSet> set = client::ReadLimitSetFile(limits_);
      if (!set.ok()) return CommandError(kExitInput, set.status().message());
      for (const v1::JointLimit& j : set->joints()) names.push_back(j.joint());
    } else {
      for (absl::string_view n : absl::StrSplit(joints_, ',')) {
        n = absl::StripAsciiWhitespace(n);
        if (!n.empty()) names.emplace_back(n);
      }
    }
    for (const std::string& name : names) {
      const int index = clip->FindJoint(name);
      const int slot = index < 0 ? -1 : clip->joints[index].rotation_slot;
      if (slot >= 0) {
        slots.push_back(slot);
      } else if (limits_.empty()) {
        return CommandError(kExitInput,
                            absl::StrCat(bvh_, ": no joint \"", name,
                                         "\" with rotation channels"));
      } else {
        left_out.push_back(name);
      }
    }
  } else {
    for (size_t s = 0; s < clip->rotation_joints.size(); ++s) {
      slots.push_back(static_cast<int>(s));
    }
  }
  absl::Status written = WriteTextFile(out_, FormatClipPoseCsv(*clip, slots));
  if (!written.ok()) return CommandError(kExitOutput, written.message());
  std::ostream& summary = out_ == "-" ? std::cerr : std::cout;
  summary << absl::StrFormat(
      "import: %s: %d joints (%d with rotation channels), %d frames of %g s; "
      "wrote %d rows to %s\n",
      bvh_, clip->joints.size(), clip->rotation_joints.size(),
      clip->frame_count, clip->frame_time_s, clip->frame_count * slots.size(),
      out_ == "-" ? "<stdout>" : out_);
  if (!left_out.empty()) {
    summary << "not in the clip (left out): " << absl::StrJoin(left_out, ", ")
            << "\n";
  }
  return kExitOk;
}

}  // namespace jointlimits::cli
