// The limit-set file format: the protobuf JSON mapping of LimitSet (the
// server's store, its seed and read-only directories, the examples, the CLI),
// read and written in one place.
#ifndef JOINTLIMITS_WIRE_LIMIT_SET_FILE_H_
#define JOINTLIMITS_WIRE_LIMIT_SET_FILE_H_

#include <cstddef>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "jointlimits/v1/jointlimits.pb.h"

namespace jointlimits::wire {

/// The largest limit-set file read.
inline constexpr size_t kMaxLimitSetFileBytes = 64u << 20;

/// Parses a LimitSet from its JSON mapping (lowerCamelCase or the original
/// field names); an unknown field is INVALID_ARGUMENT saying why.
absl::StatusOr<v1::LimitSet> ParseLimitSetJson(absl::string_view json);

/// The JSON mapping of `set`: indented, lowerCamelCase names, ending in a
/// newline.
std::string LimitSetToJson(const v1::LimitSet& set);

/// What a file's name says about the set it holds.
enum class FileNaming {
  /// Nothing: any file (a pipe too), the set exactly as written.
  kContentOnly,
  /// A regular `<stem>.json` file; an empty set name is filled in from
  /// `stem` when that is a valid name (and is an error otherwise).
  kFillsEmptyName,
  /// A regular `<name>.json` file with `name` valid; the set's name must be
  /// empty (then filled in) or equal to it.
  kNamesTheSet,
};

/// Reads one limit-set file (following symlinks; at most
/// kMaxLimitSetFileBytes) and parses it. The error says why the file was not
/// taken, without the path (callers name it): NOT_FOUND or PERMISSION_DENIED
/// when it cannot be opened, INVALID_ARGUMENT when it is not a limit set.
absl::StatusOr<v1::LimitSet> ReadLimitSetFile(const std::string& path,
                                              FileNaming naming);

/// A limit-set file that was read and parsed (not yet compiled).
struct LimitSetFile {
  std::string path;
  v1::LimitSet set;
};

/// A `*.json` file that could not be read or parsed; left untouched.
struct DamagedFile {
  std::string path;
  absl::Status status;
};

/// What reading a directory of limit-set files found.
struct LimitSetDirContents {
  /// False when the directory itself could not be listed (fully).
  bool readable = true;
  /// Why it could not be listed, when !readable.
  std::string error;
  /// Files that parsed, sorted by path.
  std::vector<LimitSetFile> files;
  /// `*.json` files seen, parsed or not.
  size_t json_files_seen = 0;
  /// Files that could not be read or parsed, sorted by path.
  std::vector<DamagedFile> damaged;
};

/// Reads every `*.json` file of `dir` (not recursively; names starting with a
/// dot are skipped), each with ReadLimitSetFile(path, naming). Never modifies
/// a file.
LimitSetDirContents ReadLimitSetDir(const std::string& dir, FileNaming naming);

}  // namespace jointlimits::wire

#endif  // JOINTLIMITS_WIRE_LIMIT_SET_FILE_H_
