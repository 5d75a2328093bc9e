#include "cli/pose_csv.h"

#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <unordered_map>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace jointlimits::cli {
namespace {

constexpr std::array<absl::string_view, 6> kInputColumns = {
    "frame", "joint", "x", "y", "z", "w"};

// Splits one CSV line; fields may be double-quoted ("" inside is a quote).
absl::StatusOr<std::vector<std::string>> SplitCsvLine(absl::string_view line) {
  std::vector<std::string> fields;
  std::string field;
  size_t i = 0;
  bool in_field_start = true;
  while (true) {
    if (in_field_start && i < line.size() && line[i] == '"') {
      ++i;
      while (true) {
        if (i >= line.size()) {
          return absl::InvalidArgumentError("unterminated quoted field");
        }
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            field.push_back('"');
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        field.push_back(line[i++]);
      }
      // Only whitespace may follow a closing quote.
      while (i < line.size() && line[i] != ',') {
        if (!absl::ascii_isspace(static_cast<unsigned char>(line[i]))) {
          return absl::InvalidArgumentError("text after a closing quote");
        }
        ++i;
      }
      in_field_start = false;
      continue;
    }
    if (i >= line.size() || line[i] == ',') {
      fields.push_back(std::string(absl::StripAsciiWhitespace(field)));
      field.clear();
      if (i >= line.size()) break;
      ++i;
      in_field_start = true;
      continue;
    }
    if (in_field_start &&
        absl::ascii_isspace(static_cast<unsigned char>(line[i]))) {
      ++i;  // leading space before a possible quote
      continue;
    }
    in_field_start = false;
    field.push_back(line[i++]);
  }
  return fields;
}

bool ParseFloat(const std::string& text, float* out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const float value = std::strtof(text.c_str(), &end);
  if (end != text.c_str() + text.size()) return false;
  // Overflow to +-inf is an error; an explicit "inf" is allowed.
  if (errno == ERANGE && std::isinf(value)) return false;
  *out = value;
  return true;
}

bool ParseIndex(const std::string& text, size_t* out) {
  if (text.empty() || text.size() > 9) return false;
  size_t value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + static_cast<size_t>(c - '0');
  }
  *out = value;
  return true;
}

std::string QuoteIfNeeded(const std::string& field) {
  if (field.find_first_of(",\"\n\r") == std::string::npos &&
      (field.empty() ||
       (!absl::ascii_isspace(static_cast<unsigned char>(field.front())) &&
        !absl::ascii_isspace(static_cast<unsigned char>(field.back()))))) {
    return field;
  }
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
  return out;
}

}  // namespace

std::string FormatFloat(float value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  if (ec != std::errc()) {
    std::snprintf(buf, sizeof(buf), "%.9g", static_cast<double>(value));
    return buf;
  }
  return std::string(buf, end);
}

absl::StatusOr<PoseTable> ParsePoseCsv(absl::string_view text,
                                       const std::vector<std::string>& joints,
                                       absl::string_view source) {
  PoseTable table;
  table.joint_count = joints.size();
  std::unordered_map<std::string, size_t> joint_by_name;
  for (size_t j = 0; j < joints.size(); ++j) {
    joint_by_name.emplace(joints[j], j);
  }
  std::unordered_map<std::string, size_t> frame_by_label;
  // Which (frame, joint) pairs were seen, and on which line.
  std::vector<int> seen;  // frames x joints, 0: not seen
  std::array<size_t, 6> column = {0, 1, 2, 3, 4, 5};
  size_t min_fields = 6;
  bool first_content_line = true;

  auto error = [&](int line, const std::string& what) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, ":", line, ": ", what));
  };

  int line_no = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t end = text.find('\n', pos);
    if (end == absl::string_view::npos) end = text.size();
    absl::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    absl::string_view stripped = absl::StripAsciiWhitespace(line);
    if (stripped.empty() || stripped.front() == '#') {
      if (end == text.size()) break;
      continue;
    }
    auto fields = SplitCsvLine(line);
    if (!fields.ok()) {
      return error(line_no, std::string{fields.status().message()});
    }

    if (first_content_line) {
      first_content_line = false;
      bool has_frame = false, has_joint = false;
      for (const std::string& f : *fields) {
        const std::string lower = absl::AsciiStrToLower(f);
        has_frame = has_frame || lower == "frame";
        has_joint = has_joint || lower == "joint";
      }
      if (has_frame && has_joint) {
        // A header: find each column by name.
        size_t max_index = 0;
        for (size_t c = 0; c < kInputColumns.size(); ++c) {
          bool found = false;
          for (size_t f = 0; f < fields->size(); ++f) {
            if (absl::AsciiStrToLower((*fields)[f]) == kInputColumns[c]) {
              column[c] = f;
              found = true;
              break;
            }
          }
          if (!found) {
            return error(
                line_no,
                absl::StrCat("header has no column \"", kInputColumns[c],
                             "\" (want frame,joint,x,y,z,w)"));
          }
          max_index = std::max(max_index, column[c]);
        }
        min_fields = max_index + 1;
        if (end == text.size()) break;
        continue;
      }
    }

    if (fields->size() < min_fields) {
      return error(line_no,
                   absl::StrCat("has ", fields->size(), " fields, want ",
                                min_fields, " (frame,joint,x,y,z,w)"));
    }
    const std::string& frame = (*fields)[column[0]];
    const std::string& joint = (*fields)[column[1]];
    if (frame.empty()) return error(line_no, "empty frame label");

    size_t joint_index = 0;
    if (auto it = joint_by_name.find(joint); it != joint_by_name.end()) {
      joint_index = it->second;
    } else if (ParseIndex(joint, &joint_index)) {
      if (joint_index >= joints.size()) {
        return error(line_no, absl::StrCat("joint index ", joint_index,
                                           " is out of range (the set has ",
                                           joints.size(), " joints)"));
      }
    } else {
      return error(line_no, absl::StrCat("joint \"", joint,
                                         "\" is not in the set (joints: ",
                                         absl::StrJoin(joints, ", "), ")"));
    }

    float q[4];
    for (int k = 0; k < 4; ++k) {
      const std::string& value = (*fields)[column[2 + k]];
      if (!ParseFloat(value, &q[k])) {
        return error(line_no,
                     absl::StrCat("column ", kInputColumns[2 + k], ": \"",
                                  value, "\" is not a number"));
      }
    }

    auto [frame_it, inserted] =
        frame_by_label.emplace(frame, table.frames.size());
    if (inserted) {
      table.frames.push_back(frame);
      seen.resize(seen.size() + joints.size(), 0);
      const size_t base = table.rotations.size();
      table.rotations.resize(base + joints.size() * 4, 0.0f);
      for (size_t j = 0; j < joints.size(); ++j) {
        table.rotations[base + j * 4 + 3] = 1.0f;  // identity
      }
    }
    const size_t frame_index = frame_it->second;
    int& seen_line = seen[frame_index * joints.size() + joint_index];
    if (seen_line != 0) {
      return error(line_no,
                   absl::StrCat("frame \"", frame, "\" lists joint \"",
                                joints[joint_index], "\" again (first on line ",
                                seen_line, ")"));
    }
    seen_line = line_no;
    float* dst =
        &table.rotations[(frame_index * joints.size() + joint_index) * 4];
    for (int k = 0; k < 4; ++k) dst[k] = q[k];
    table.rows.push_back(
        PoseRow{frame, joint, frame_index, joint_index, line_no});
    if (end == text.size()) break;
  }
  if (table.rows.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, ": no rotations (want rows frame,joint,x,y,z,w)"));
  }
  return table;
}

absl::StatusOr<PoseTable> ReadPoseCsv(const std::string& path,
                                      const std::vector<std::string>& joints) {
  std::ostringstream text;
  if (path == "-") {
    text << std::cin.rdbuf();
    return ParsePoseCsv(text.str(), joints, "<stdin>");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::NotFoundError(absl::StrCat(
        path, ": cannot open for reading: ", std::strerror(errno)));
  }
  text << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat(path, ": read error"));
  return ParsePoseCsv(text.str(), joints, path);
}

std::string FormatResultCsv(const PoseTable& table,
                            const PoseResults& results) {
  std::string out =
      "frame,joint,x,y,z,w,status,swing_excess_deg,twist_excess_deg\n";
  const std::vector<float>& rotations =
      results.rotations.empty() ? table.rotations : results.rotations;
  for (const PoseRow& row : table.rows) {
    const size_t i = row.frame_index * table.joint_count + row.joint_index;
    const float* q = &rotations[i * 4];
    absl::StrAppend(&out, QuoteIfNeeded(row.frame), ",",
                    QuoteIfNeeded(row.joint), ",", FormatFloat(q[0]), ",",
                    FormatFloat(q[1]), ",", FormatFloat(q[2]), ",",
                    FormatFloat(q[3]), ",", static_cast<int>(results.status[i]),
                    ",", FormatFloat(results.swing_excess_deg[i]), ",",
                    FormatFloat(results.twist_excess_deg[i]), "\n");
  }
  return out;
}

absl::Status WriteTextFile(const std::string& path, absl::string_view text) {
  if (path == "-") {
    std::cout.write(text.data(), static_cast<std::streamsize>(text.size()));
    std::cout.flush();
    if (!std::cout) return absl::PermissionDeniedError("<stdout>: write error");
    return absl::OkStatus();
  }
  const std::string tmp = absl::StrCat(path, ".tmp.", ::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      return absl::PermissionDeniedError(absl::StrCat(
          path, ": cannot open for writing: ", std::strerror(errno)));
    }
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      std::remove(tmp.c_str());
      return absl::PermissionDeniedError(absl::StrCat(path, ": write error"));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    return absl::PermissionDeniedError(
        absl::StrCat(path, ": cannot write: ", std::strerror(err)));
  }
  return absl::OkStatus();
}

}  // namespace jointlimits::cli
