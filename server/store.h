// The durable store: one file `<name>.json` per limit set (the protobuf JSON
// mapping of LimitSet, version included) in the data directory.
#ifndef JOINTLIMITS_SERVER_STORE_H_
#define JOINTLIMITS_SERVER_STORE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "jointlimits/v1/jointlimits.pb.h"

namespace jointlimits::server {

/// A limit-set file read from disk.
struct LimitSetFile {
  std::string path;
  v1::LimitSet set;
};

/// What reading a directory of limit-set files found.
struct LimitSetDirContents {
  /// False when the directory itself could not be read (logged).
  bool readable = true;
  /// Files that parsed (not yet compiled).
  std::vector<LimitSetFile> files;
  /// `*.json` files seen, parsed or not.
  size_t json_files_seen = 0;
  /// Files that could not be read or parsed; each was logged with its path
  /// and left untouched.
  size_t damaged = 0;
};

/// The largest limit-set file read.
inline constexpr size_t kMaxLimitSetFileBytes = 64u << 20;

/// Parses a LimitSet from its JSON mapping; INVALID_ARGUMENT saying why.
absl::StatusOr<v1::LimitSet> ParseLimitSetJson(absl::string_view json);
/// The JSON mapping of `set`, indented, ending in a newline.
std::string LimitSetToJson(const v1::LimitSet& set);

/// Reads one limit-set file `<stem>.json` (following symlinks; at most
/// kMaxLimitSetFileBytes) and parses it. With `name_from_file_name`, `stem`
/// must be a valid name and the set's name empty (then filled in) or equal to
/// it; otherwise an empty name is filled in from `stem` when valid. The error
/// says why the file was not taken.
absl::StatusOr<v1::LimitSet> ReadLimitSetFile(const std::string& path,
                                              bool name_from_file_name);

/// Reads every `*.json` file of `dir` (not recursively). Damaged or unreadable
/// files are logged with their path and counted, never modified. With
/// `name_from_file_name`, the file name must be `<valid name>.json` and the
/// set's name must be empty or equal to it (an empty name is filled in);
/// otherwise an empty name is filled in from the file name when valid.
LimitSetDirContents ReadLimitSetDir(const std::string& dir,
                                    bool name_from_file_name);

/// The data directory. Open() creates it if missing and holds an exclusive
/// lock on `<dir>/.lock` for the life of the Store, so two servers never share
/// one store.
class Store {
 public:
  static absl::StatusOr<std::unique_ptr<Store>> Open(const std::string& dir);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const std::string& dir() const { return dir_; }
  /// `<dir>/<name>.json`.
  std::string PathFor(absl::string_view name) const;

  /// Removes temporary files left by an interrupted write, then reads every
  /// set file (see ReadLimitSetDir).
  LimitSetDirContents LoadAll();

  /// Writes `set` to `<name>.json` atomically and durably: a temporary file
  /// in the same directory, fsync, rename over the old file, fsync of the
  /// directory. On failure the old file is intact. `set.name()` must be valid.
  absl::Status Write(const v1::LimitSet& set);
  /// Removes `<name>.json` durably (unlink, fsync of the directory).
  absl::Status Remove(absl::string_view name);

  /// Whether the store was ever seeded (a `.seeded` marker exists).
  bool WasSeeded() const;
  /// Records durably that the store was seeded.
  absl::Status MarkSeeded();

 private:
  Store(std::string dir, int dir_fd, int lock_fd);
  absl::Status WriteFileAtomically(const std::string& file_name,
                                   absl::string_view contents);

  std::string dir_;
  int dir_fd_ = -1;
  int lock_fd_ = -1;
  uint64_t temp_counter_ = 0;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_STORE_H_
