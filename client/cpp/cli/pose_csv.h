// The CLI's CSV files of poses and results.
//
// Input (`--in`): one rotation per row, columns `frame,joint,x,y,z,w`. A
// header row naming the columns is optional (a first row with fields named
// `frame` and `joint` is one); with one, columns are found by name, in any
// order, and any other columns are ignored (so a result file can be fed back
// in); without one, the six columns come in that order. `frame` is any label
// (rows with the same label form one frame, frames in order of first
// appearance); `joint` is a joint's name in the set or its 0-based index.
// Blank lines and lines starting with '#' are skipped; fields may be
// double-quoted. Joints a frame does not list are evaluated as the identity
// and not written out.
//
// Output (`--out`): the input rows in input order, columns
// `frame,joint,x,y,z,w,status,swing_excess_deg,twist_excess_deg`, where x..w
// are the input rotation (check) or the clamped one (clamp), status is the
// core's status byte as a decimal number, and the excess angles are degrees.
#ifndef JOINTLIMITS_CLIENT_CLI_POSE_CSV_H_
#define JOINTLIMITS_CLIENT_CLI_POSE_CSV_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace jointlimits::cli {

struct PoseRow {
  std::string frame;   // the label as written
  std::string joint;   // as written: a name or an index
  size_t frame_index;  // into PoseTable::frames
  size_t joint_index;  // into the set's joints
  int line;            // 1-based line in the input
};

struct PoseTable {
  std::vector<std::string> frames;  // labels, in order of first appearance
  size_t joint_count = 0;
  std::vector<PoseRow> rows;  // in input order
  /// frames.size() x joint_count x 4 floats (x, y, z, w); joints a frame
  /// does not list hold the identity.
  std::vector<float> rotations;
  /// One timestamp per frame, microseconds (a BVH clip's, from its Frame
  /// Time): the speed rule then runs. Empty for a pose CSV.
  std::vector<int64_t> frame_time_us;
};

/// Parses `text` (the contents of `source`, named in errors as
/// `source:LINE: ...`). INVALID_ARGUMENT for every problem.
absl::StatusOr<PoseTable> ParsePoseCsv(absl::string_view text,
                                       const std::vector<std::string>& joints,
                                       absl::string_view source);

/// Reads `path` ("-": standard input) and parses it. NOT_FOUND when it cannot
/// be opened.
absl::StatusOr<PoseTable> ReadPoseCsv(const std::string& path,
                                      const std::vector<std::string>& joints);

/// The result of evaluating a PoseTable: arrays over every (frame, joint).
struct PoseResults {
  std::vector<uint8_t> status;          // frames x joints
  std::vector<float> swing_excess_deg;  // frames x joints
  std::vector<float> twist_excess_deg;  // frames x joints
  /// frames x joints x 4: the clamped rotations (clamp), or empty to write
  /// the input rotations (check).
  std::vector<float> rotations;
  /// frames x joints: degrees per second over the joint's max_speed_deg_s
  /// (with PoseTable::frame_time_us; else empty).
  std::vector<float> speed_excess_deg_s;
};

/// The result CSV text.
std::string FormatResultCsv(const PoseTable& table, const PoseResults& results);

/// Writes `text` to `path` ("-": standard output): into a temporary file
/// beside it, renamed over `path` once complete. Any failure is
/// PERMISSION_DENIED naming the path.
absl::Status WriteTextFile(const std::string& path, absl::string_view text);

/// Shortest text that reads back as the same float ("nan", "inf", "-inf"
/// for the non-finite).
std::string FormatFloat(float value);

}  // namespace jointlimits::cli

#endif  // JOINTLIMITS_CLIENT_CLI_POSE_CSV_H_
