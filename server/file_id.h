// What identifies one version of a file, so watchers reread only what changed.
#ifndef JOINTLIMITS_SERVER_FILE_ID_H_
#define JOINTLIMITS_SERVER_FILE_ID_H_

#include <sys/stat.h>

#include <cstdint>
#include <optional>
#include <string>

namespace jointlimits::server {

/// Device, inode, size and modification time. A Kubernetes ConfigMap or
/// Secret update swaps a symlink to a new directory, so every file it changes
/// gets a new inode; an in-place edit changes the size or the mtime.
struct FileId {
  uint64_t dev = 0;
  uint64_t ino = 0;
  uint64_t size = 0;
  int64_t mtime_ns = 0;
  bool operator==(const FileId&) const = default;
};

/// The identity in `st`.
FileId FileIdOf(const struct stat& st);

/// stat(2) of `path`, following symlinks; std::nullopt (errno set) when it
/// fails.
std::optional<FileId> StatFileId(const std::string& path);

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_FILE_ID_H_
