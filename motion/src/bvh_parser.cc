// The BVH reader: a tokenizer with line numbers for the hierarchy, a line
// reader for the motion data, every problem an error naming file and line.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "jointlimits/motion/bvh.h"
#include "jointlimits/motion/quat.h"

namespace jointlimits::motion {
namespace {

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' ||
         c == '\v';
}
bool IsLineSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

/// A token as it appears in messages: quoted, at most 32 characters, control
/// characters escaped, so a hostile file cannot flood or garble the output.
std::string Quoted(absl::string_view token) {
  constexpr size_t kMax = 32;
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c < 0x20 || c >= 0x7f) {
      absl::StrAppend(&out, "\\x", absl::Hex(c, absl::kZeroPad2));
    } else {
      out.push_back(static_cast<char>(c));
    }
  }
  if (token.size() > kMax) out += "...";
  out += "'";
  return out;
}

/// Parses one number; the whole token must be a finite decimal number (a
/// leading '+' is allowed). Returns a problem description, or empty.
std::string ParseNumber(absl::string_view token, double* value) {
  absl::string_view digits = token;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  const char* first = digits.data();
  const char* last = digits.data() + digits.size();
  auto [ptr, ec] = std::from_chars(first, last, *value);
  if (ec == std::errc::result_out_of_range) {
    return absl::StrCat("value ", Quoted(token), " is out of range");
  }
  if (ec != std::errc() || ptr != last || digits.empty()) {
    return absl::StrCat("value ", Quoted(token), " is not a number");
  }
  if (!std::isfinite(*value)) {
    return absl::StrCat("value ", Quoted(token), " is not finite");
  }
  return {};
}

struct ChannelNameEntry {
  absl::string_view name;
  Channel channel;
};
constexpr std::array<ChannelNameEntry, 6> kChannelNames = {{
    {"Xposition", Channel::kXposition},
    {"Yposition", Channel::kYposition},
    {"Zposition", Channel::kZposition},
    {"Xrotation", Channel::kXrotation},
    {"Yrotation", Channel::kYrotation},
    {"Zrotation", Channel::kZrotation},
}};

bool IsRotation(Channel c) {
  return c == Channel::kXrotation || c == Channel::kYrotation ||
         c == Channel::kZrotation;
}
int Axis(Channel c) {
  switch (c) {
    case Channel::kXposition:
    case Channel::kXrotation:
      return 0;
    case Channel::kYposition:
    case Channel::kYrotation:
      return 1;
    case Channel::kZposition:
    case Channel::kZrotation:
      return 2;
  }
  return 0;
}

/// How one joint's values become its rotation and position.
struct JointPlan {
  int rotation_slot = -1;
  int position_slot = -1;
  std::array<int, 3> rotation_values{};  // value index, in composition order
  std::array<int, 3> rotation_axes{};
  std::array<int, 3> position_values{};  // value index of x, y, z
};

class Parser {
 public:
  Parser(absl::string_view text, absl::string_view source,
         const BvhLimits& limits)
      : text_(text), source_(source), limits_(limits) {}

  absl::StatusOr<BvhClip> Run() {
    clip_.source = std::string{source_};
    Token t = Next();
    if (t.text != "HIERARCHY") {
      return Error(t.line,
                   t.text.empty()
                       ? std::string("the file is empty: expected HIERARCHY")
                       : absl::StrCat("not a BVH file: expected HIERARCHY, "
                                      "found ",
                                      Quoted(t.text)));
    }
    while (true) {
      t = Next();
      if (t.text == "ROOT") {
        if (absl::Status s = ParseJoint(-1, t.line); !s.ok()) return s;
      } else if (t.text == "MOTION") {
        break;
      } else if (t.text.empty()) {
        return Error(t.line,
                     clip_.joints.empty()
                         ? "the file ends before any ROOT (truncated file?)"
                         : "no MOTION section: the file ends after the "
                           "hierarchy (truncated file?)");
      } else if (t.text == "}") {
        return Error(t.line, "unbalanced braces: '}' without a matching '{'");
      } else {
        return Error(t.line, absl::StrCat("expected ROOT or MOTION, found ",
                                          Quoted(t.text)));
      }
    }
    if (clip_.joints.empty()) {
      return Error(t.line, "MOTION before any ROOT: the hierarchy is empty");
    }
    return ParseMotion();
  }

 private:
  struct Token {
    absl::string_view text;  // empty at the end of the file
    int line;
  };

  Token Next() {
    while (pos_ < text_.size() && IsSpace(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ == text_.size()) return {{}, line_};
    const size_t start = pos_;
    if (text_[pos_] == '{' || text_[pos_] == '}') {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !IsSpace(text_[pos_]) &&
             text_[pos_] != '{' && text_[pos_] != '}') {
        ++pos_;
      }
    }
    return {text_.substr(start, pos_ - start), line_};
  }

  absl::Status Error(int line, absl::string_view problem) const {
    return absl::InvalidArgumentError(
        absl::StrCat(source_, ":", line, ": ", problem));
  }
  absl::Status LimitError(int line, absl::string_view problem) const {
    return absl::ResourceExhaustedError(
        absl::StrCat(source_, ":", line, ": ", problem));
  }

  absl::Status Expect(absl::string_view want, absl::string_view context) {
    Token t = Next();
    if (t.text == want) return absl::OkStatus();
    if (t.text.empty()) {
      return Error(t.line, absl::StrCat("the file ends where ", Quoted(want),
                                        " was expected ", context,
                                        " (truncated file?)"));
    }
    return Error(t.line, absl::StrCat("expected ", Quoted(want), " ", context,
                                      ", found ", Quoted(t.text)));
  }

  absl::Status ReadVec3(Vec3d* v, absl::string_view context) {
    for (int i = 0; i < 3; ++i) {
      Token t = Next();
      if (t.text.empty()) {
        return Error(t.line, absl::StrCat("the file ends inside the OFFSET ",
                                          context, " (truncated file?)"));
      }
      std::string problem = ParseNumber(t.text, &(*v)[i]);
      if (!problem.empty()) {
        return Error(t.line, absl::StrCat("OFFSET ", context, ": ", problem));
      }
    }
    return absl::OkStatus();
  }

  // After ROOT or JOINT: NAME '{' body '}'.
  absl::Status ParseJoint(int parent, int keyword_line) {
    Token name = Next();
    if (name.text.empty() || name.text == "{" || name.text == "}") {
      return Error(name.line, "a ROOT or JOINT without a name");
    }
    if (clip_.joints.size() >= limits_.max_joints) {
      return LimitError(name.line,
                        absl::StrCat("more than ", limits_.max_joints,
                                     " joints (the joint limit)"));
    }
    auto [it, inserted] =
        names_.try_emplace(std::string{name.text}, keyword_line);
    if (!inserted) {
      return Error(keyword_line,
                   absl::StrCat("duplicate joint name ", Quoted(name.text),
                                " (first at line ", it->second, ")"));
    }
    const int index = static_cast<int>(clip_.joints.size());
    {
      BvhJoint joint;
      joint.name = std::string{name.text};
      joint.parent = parent;
      joint.line = keyword_line;
      clip_.joints.push_back(std::move(joint));
    }
    if (parent >= 0) clip_.joints[parent].children.push_back(index);
    const std::string context = absl::StrCat("of joint ", Quoted(name.text));
    if (absl::Status s = Expect("{", context); !s.ok()) return s;
    const int open_line = line_;
    bool has_offset = false, has_channels = false;
    while (true) {
      Token t = Next();
      if (t.text == "}") break;
      if (t.text.empty()) {
        return Error(
            t.line,
            absl::StrCat("the file ends inside joint ", Quoted(name.text),
                         " opened at line ", open_line,
                         " (unbalanced braces or truncated file)"));
      }
      if (t.text == "OFFSET") {
        if (has_offset) {
          return Error(t.line, absl::StrCat("a second OFFSET ", context));
        }
        has_offset = true;
        Vec3d offset;
        if (absl::Status s = ReadVec3(&offset, context); !s.ok()) return s;
        clip_.joints[index].offset = offset;
      } else if (t.text == "CHANNELS") {
        if (has_channels) {
          return Error(t.line, absl::StrCat("a second CHANNELS ", context));
        }
        has_channels = true;
        if (absl::Status s = ParseChannels(index, context); !s.ok()) return s;
      } else if (t.text == "JOINT") {
        if (absl::Status s = ParseJoint(index, t.line); !s.ok()) return s;
      } else if (t.text == "End") {
        if (absl::Status s = Expect("Site", "after 'End'"); !s.ok()) return s;
        const std::string site_context =
            absl::StrCat("of the End Site of ", Quoted(name.text));
        if (absl::Status s = Expect("{", site_context); !s.ok()) return s;
        if (absl::Status s = Expect("OFFSET", site_context); !s.ok()) return s;
        Vec3d offset;
        if (absl::Status s = ReadVec3(&offset, site_context); !s.ok()) {
          return s;
        }
        clip_.joints[index].end_sites.push_back(offset);
        if (absl::Status s = Expect("}", site_context); !s.ok()) return s;
      } else if (t.text == "MOTION" || t.text == "ROOT") {
        return Error(t.line, absl::StrCat("unbalanced braces: ", t.text,
                                          " inside joint ", Quoted(name.text),
                                          " opened at line ", open_line,
                                          " (a '}' is missing)"));
      } else {
        return Error(t.line,
                     absl::StrCat("unexpected ", Quoted(t.text), " in joint ",
                                  Quoted(name.text),
                                  " (expected OFFSET, CHANNELS, JOINT, End "
                                  "Site or '}')"));
      }
    }
    if (!has_offset) {
      return Error(keyword_line,
                   absl::StrCat("joint ", Quoted(name.text), " has no OFFSET"));
    }
    if (!has_channels) {
      return Error(keyword_line, absl::StrCat("joint ", Quoted(name.text),
                                              " has no CHANNELS"));
    }
    return absl::OkStatus();
  }

  absl::Status ParseChannels(int index, const std::string& context) {
    Token count = Next();
    double n = 0;
    if (!ParseNumber(count.text, &n).empty() || (n != 3 && n != 6)) {
      return Error(count.line,
                   absl::StrCat("CHANNELS ", context, ": the count is ",
                                Quoted(count.text), ", must be 3 or 6"));
    }
    BvhJoint& joint = clip_.joints[index];
    JointPlan plan;
    std::array<bool, 6> seen{};
    int rotations = 0, positions = 0;
    for (int i = 0; i < static_cast<int>(n); ++i) {
      Token t = Next();
      if (t.text.empty()) {
        return Error(t.line, absl::StrCat("the file ends inside CHANNELS ",
                                          context, " (truncated file?)"));
      }
      const ChannelNameEntry* entry = nullptr;
      for (const ChannelNameEntry& e : kChannelNames) {
        if (absl::EqualsIgnoreCase(e.name, t.text)) entry = &e;
      }
      if (entry == nullptr) {
        return Error(t.line, absl::StrCat("unknown channel ", Quoted(t.text),
                                          " ", context,
                                          " (expected Xposition, Yposition, "
                                          "Zposition, Xrotation, Yrotation or "
                                          "Zrotation)"));
      }
      const size_t c = static_cast<size_t>(entry->channel);
      if (seen[c]) {
        return Error(t.line, absl::StrCat("channel ", entry->name,
                                          " listed twice ", context));
      }
      seen[c] = true;
      const int value = static_cast<int>(clip_.channel_count) + i;
      if (IsRotation(entry->channel)) {
        plan.rotation_values[rotations] = value;
        plan.rotation_axes[rotations] = Axis(entry->channel);
        ++rotations;
      } else {
        plan.position_values[Axis(entry->channel)] = value;
        ++positions;
      }
      joint.channels.push_back(entry->channel);
    }
    if (rotations != 0 && rotations != 3) {
      return Error(count.line,
                   absl::StrCat("CHANNELS ", context, ": ", rotations,
                                " rotation channels, must be 0 or 3"));
    }
    if (positions != 0 && positions != 3) {
      return Error(count.line,
                   absl::StrCat("CHANNELS ", context, ": ", positions,
                                " position channels, must be 0 or 3"));
    }
    joint.first_value = clip_.channel_count;
    clip_.channel_count += static_cast<size_t>(n);
    if (rotations == 3) {
      joint.rotation_slot = static_cast<int>(clip_.rotation_joints.size());
      plan.rotation_slot = joint.rotation_slot;
      clip_.rotation_joints.push_back(index);
    }
    if (positions == 3) {
      joint.position_slot = static_cast<int>(clip_.position_joints.size());
      plan.position_slot = joint.position_slot;
      clip_.position_joints.push_back(index);
    }
    plans_.push_back(plan);
    return absl::OkStatus();
  }

  absl::StatusOr<BvhClip> ParseMotion() {
    Token t = Next();
    if (t.text != "Frames:") {
      return Error(t.line, t.text.empty()
                               ? std::string("the file ends after MOTION "
                                             "(truncated file?)")
                               : absl::StrCat("expected 'Frames:' after "
                                              "MOTION, found ",
                                              Quoted(t.text)));
    }
    Token count = Next();
    double frames = 0;
    if (!ParseNumber(count.text, &frames).empty() || frames < 0 ||
        frames != std::floor(frames)) {
      return Error(count.line, absl::StrCat("Frames is ", Quoted(count.text),
                                            ", must be a whole number >= 0"));
    }
    if (frames > static_cast<double>(limits_.max_frames)) {
      return LimitError(count.line, absl::StrCat("Frames is ", count.text,
                                                 ", more than the frame limit ",
                                                 limits_.max_frames));
    }
    const size_t frame_count = static_cast<size_t>(frames);
    if (absl::Status s = Expect("Frame", "after Frames"); !s.ok()) return s;
    if (absl::Status s = Expect("Time:", "after 'Frame'"); !s.ok()) return s;
    Token time = Next();
    double frame_time = 0;
    std::string problem = ParseNumber(time.text, &frame_time);
    if (time.text.empty() || !problem.empty() || !(frame_time > 0)) {
      return Error(time.line,
                   absl::StrCat("Frame Time is ", Quoted(time.text),
                                ", must be a number of seconds > 0"));
    }
    clip_.frame_time_s = frame_time;
    // The rest of the Frame Time line must be blank.
    while (pos_ < text_.size() && IsLineSpace(text_[pos_])) ++pos_;
    if (pos_ < text_.size() && text_[pos_] != '\n') {
      return Error(line_, "unexpected text after Frame Time");
    }
    // Every value takes at least two bytes (a digit and a separator): no
    // more frames than the rest of the file can hold are reserved up front,
    // whatever Frames claims; the arrays grow with the frames read.
    const size_t remaining = text_.size() - pos_;
    const size_t room = (remaining + 1) / (2 * clip_.channel_count);
    clip_.frame_count = frame_count;
    const size_t rotation_count = clip_.rotation_joints.size();
    const size_t position_count = clip_.position_joints.size();
    clip_.rotations.reserve(std::min(frame_count, room) * rotation_count * 4);
    clip_.positions.reserve(std::min(frame_count, room) * position_count * 3);
    std::vector<double> values(clip_.channel_count);

    size_t frame = 0;
    while (true) {
      // Move to the start of the next line.
      if (pos_ < text_.size()) {
        ++pos_;  // the '\n'
        ++line_;
      }
      if (pos_ >= text_.size()) break;
      const size_t eol = std::min(text_.find('\n', pos_), text_.size());
      absl::string_view line = text_.substr(pos_, eol - pos_);
      pos_ = eol;
      size_t i = 0;
      while (i < line.size() && IsLineSpace(line[i])) ++i;
      if (i == line.size()) continue;  // blank line
      if (frame == frame_count) {
        return Error(line_, absl::StrCat("more frame lines than Frames (",
                                         frame_count, ")"));
      }
      size_t n = 0;
      while (i < line.size()) {
        size_t j = i;
        while (j < line.size() && !IsLineSpace(line[j])) ++j;
        if (n < values.size()) {
          std::string bad = ParseNumber(line.substr(i, j - i), &values[n]);
          if (!bad.empty()) {
            return Error(
                line_, absl::StrCat("frame ", frame, ": value ", n, ": ", bad));
          }
        }
        ++n;
        i = j;
        while (i < line.size() && IsLineSpace(line[i])) ++i;
      }
      if (n != values.size()) {
        const bool last = eol >= text_.size();
        return Error(
            line_, absl::StrCat(
                       "frame ", frame, " has ", n, " values, expected ",
                       values.size(), " (one per channel of the hierarchy)",
                       last && n < values.size() ? " (truncated file?)" : ""));
      }
      StoreFrame(frame, values);
      ++frame;
    }
    if (frame != frame_count) {
      return Error(line_, absl::StrCat("the file ends after ", frame,
                                       " frames, but Frames is ", frame_count,
                                       " (truncated file?)"));
    }
    return std::move(clip_);
  }

  void StoreFrame(size_t frame, const std::vector<double>& values) {
    const size_t rotation_count = clip_.rotation_joints.size();
    const size_t position_count = clip_.position_joints.size();
    clip_.rotations.resize((frame + 1) * rotation_count * 4);
    clip_.positions.resize((frame + 1) * position_count * 3);
    float* rotations = clip_.rotations.data() + frame * rotation_count * 4;
    float* positions = clip_.positions.data() + frame * position_count * 3;
    for (const JointPlan& plan : plans_) {
      if (plan.rotation_slot >= 0) {
        // R = R_c1 R_c2 R_c3 for channels listed c1 c2 c3: the Hamilton
        // product q1 q2 q3, in double precision.
        glm::dquat q =
            AxisRotation(plan.rotation_axes[0],
                         values[plan.rotation_values[0]] * kRadPerDeg);
        for (int k = 1; k < 3; ++k) {
          q = q * AxisRotation(plan.rotation_axes[k],
                               values[plan.rotation_values[k]] * kRadPerDeg);
        }
        const std::array<double, 4> xyzw = ToXyzw(q);
        float* out = rotations + plan.rotation_slot * 4;
        for (int k = 0; k < 4; ++k) out[k] = static_cast<float>(xyzw[k]);
      }
      if (plan.position_slot >= 0) {
        float* out = positions + plan.position_slot * 3;
        for (int k = 0; k < 3; ++k) {
          out[k] = static_cast<float>(values[plan.position_values[k]]);
        }
      }
    }
  }

  absl::string_view text_;
  absl::string_view source_;
  BvhLimits limits_;
  size_t pos_ = 0;
  int line_ = 1;
  BvhClip clip_;
  std::vector<JointPlan> plans_;                 // one per joint, in file order
  absl::flat_hash_map<std::string, int> names_;  // name -> line
};

}  // namespace

absl::StatusOr<BvhClip> ParseBvh(absl::string_view text,
                                 absl::string_view source,
                                 const BvhLimits& limits) {
  if (text.size() > limits.max_file_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat(source, ": ", text.size(),
                     " bytes, more than the file "
                     "size limit of ",
                     limits.max_file_bytes, " bytes"));
  }
  return Parser(text, source, limits).Run();
}

absl::StatusOr<BvhClip> ReadBvhFile(const std::string& path,
                                    const BvhLimits& limits) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot open the file"));
  }
  const std::streamoff size = in.tellg();
  if (size < 0) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot read the file"));
  }
  if (static_cast<size_t>(size) > limits.max_file_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat(path, ": ", size,
                     " bytes, more than the file size "
                     "limit of ",
                     limits.max_file_bytes, " bytes"));
  }
  std::string text(static_cast<size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(text.data(), size)) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot read the file"));
  }
  return ParseBvh(text, path, limits);
}

}  // namespace jointlimits::motion
