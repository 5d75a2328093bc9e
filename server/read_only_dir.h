// Read-only mode (`--read-only-dir DIR`): the limit sets are the files of a
// directory the server never writes, e.g. a mounted Kubernetes ConfigMap,
// reloaded when they change.
#ifndef JOINTLIMITS_SERVER_READ_ONLY_DIR_H_
#define JOINTLIMITS_SERVER_READ_ONLY_DIR_H_

#include <cstddef>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "server/file_id.h"
#include "server/limits.h"
#include "server/registry.h"

namespace jointlimits::server {

/// Every `<name>.json` in the directory (not recursively; names starting
/// with `.`, such as a ConfigMap's `..data`, are skipped) is the set `name`,
/// in the protobuf JSON mapping of LimitSet, its name empty or `name`.
///
/// Poll() stats every file (following symlinks, so a ConfigMap's `..data`
/// swap shows as new inodes) and rereads only those whose device, inode, size
/// or mtime changed. All the changes one poll finds are published as one
/// registry snapshot. Versions: a file without `version` is served as version
/// 1, and +1 every time its content changes; a file with a `version` is
/// served with that version, which must then grow whenever the file changes
/// (so replicas that load the same files report the same versions). A file
/// that cannot be read, parsed or compiled, or whose version does not grow,
/// is logged once with its path and skipped: the version served before (if
/// any) stays. A file that is gone takes its set with it; a directory that
/// cannot be listed changes nothing.
class ReadOnlyDir {
 public:
  /// `registry` must outlive this, and have no other writer.
  ReadOnlyDir(std::string dir, Registry* registry, const ServerLimits& limits);

  /// The first load; FAILED_PRECONDITION when the directory cannot be
  /// listed (the server does not start).
  absl::Status Load();
  /// Reloads what changed; returns how many sets were added, replaced or
  /// removed.
  size_t Poll() { return PollFiles().changes; }
  struct PollResult {
    size_t changes = 0;
    /// False when the directory could not be listed or a changed file could
    /// not be taken (unreadable, invalid, version not raised).
    bool ok = true;
  };
  PollResult PollFiles();

  const std::string& dir() const { return dir_; }

 private:
  /// Poll's work; false when the directory could not be listed.
  bool PollLocked(size_t* changes, size_t* rejected)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::string dir_;
  Registry* const registry_;
  const ServerLimits limits_;
  absl::Mutex mu_;
  /// File name -> the identity it had when last examined (taken or not).
  absl::flat_hash_map<std::string, FileId> examined_ ABSL_GUARDED_BY(mu_);
  /// Files that could not be stat'ed, or were over --max-limit-sets, and
  /// were logged as such (so once).
  absl::flat_hash_set<std::string> logged_ ABSL_GUARDED_BY(mu_);
  bool listing_failed_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_READ_ONLY_DIR_H_
