// The durable store: one file `<name>.json` per limit set (the limit-set file
// format of wire/limit_set_file.h, version included) in the data directory.
#ifndef JOINTLIMITS_SERVER_STORE_H_
#define JOINTLIMITS_SERVER_STORE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "jointlimits/v1/jointlimits.pb.h"
#include "wire/limit_set_file.h"

namespace jointlimits::server {

/// wire::ReadLimitSetDir, logging what it could not read: the directory
/// itself, and each damaged file with its path and why (escaped, one line).
wire::LimitSetDirContents ReadLimitSetDirLogged(const std::string& dir,
                                                wire::FileNaming naming);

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
  /// set file (see ReadLimitSetDirLogged).
  wire::LimitSetDirContents LoadAll();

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
