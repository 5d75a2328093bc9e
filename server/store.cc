#include "server/store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/log_format.h"
#include "spdlog/spdlog.h"
#include "wire/names.h"

namespace jointlimits::server {
namespace {

namespace fs = std::filesystem;

constexpr absl::string_view kJsonSuffix = ".json";
constexpr absl::string_view kLockFile = ".lock";
constexpr absl::string_view kSeededMarker = ".seeded";
constexpr absl::string_view kTempInfix = ".tmp-";

std::string ErrnoText(int err) { return std::strerror(err); }

absl::Status ErrnoStatus(int err, absl::string_view what) {
  return absl::InternalError(absl::StrCat(what, ": ", ErrnoText(err)));
}

absl::Status WriteAll(int fd, absl::string_view data) {
  while (!data.empty()) {
    ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus(errno, "write");
    }
    data.remove_prefix(static_cast<size_t>(n));
  }
  return absl::OkStatus();
}

bool IsTempFileName(absl::string_view name) {
  return absl::StartsWith(name, ".") && absl::StrContains(name, kTempInfix);
}

}  // namespace

wire::LimitSetDirContents ReadLimitSetDirLogged(const std::string& dir,
                                                wire::FileNaming naming) {
  wire::LimitSetDirContents contents = wire::ReadLimitSetDir(dir, naming);
  if (!contents.readable) spdlog::error("store: {}", contents.error);
  for (const wire::DamagedFile& file : contents.damaged) {
    // The message may quote the file's bytes (the JSON parser's does).
    spdlog::error("store: skipping damaged limit-set file {}: {}",
                  LogPath(file.path), LogText(file.status.message()));
  }
  return contents;
}

absl::StatusOr<std::unique_ptr<Store>> Store::Open(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot create data directory ", dir, ": ", ec.message()));
  }
  int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) {
    return absl::FailedPreconditionError(absl::StrCat(
        "cannot open data directory ", dir, ": ", ErrnoText(errno)));
  }
  int lock_fd = ::openat(dir_fd, std::string{kLockFile}.c_str(),
                         O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd < 0) {
    int err = errno;
    ::close(dir_fd);
    return absl::FailedPreconditionError(absl::StrCat(
        "cannot create ", dir, "/", kLockFile, ": ", ErrnoText(err)));
  }
  if (::flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
    int err = errno;
    ::close(lock_fd);
    ::close(dir_fd);
    if (err == EWOULDBLOCK) {
      return absl::FailedPreconditionError(absl::StrCat(
          "data directory ", dir, " is in use by another jointlimits-server (",
          dir, "/", kLockFile, " is locked)"));
    }
    return absl::FailedPreconditionError(absl::StrCat(
        "cannot lock ", dir, "/", kLockFile, ": ", ErrnoText(err)));
  }
  return std::unique_ptr<Store>(new Store(dir, dir_fd, lock_fd));
}

Store::Store(std::string dir, int dir_fd, int lock_fd)
    : dir_(std::move(dir)), dir_fd_(dir_fd), lock_fd_(lock_fd) {}

Store::~Store() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the flock
  if (dir_fd_ >= 0) ::close(dir_fd_);
}

std::string Store::PathFor(absl::string_view name) const {
  return (fs::path(dir_) / absl::StrCat(name, kJsonSuffix)).string();
}

wire::LimitSetDirContents Store::LoadAll() {
  std::error_code ec;
  for (fs::directory_iterator it(dir_, ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::string file_name = it->path().filename().string();
    if (!IsTempFileName(file_name)) continue;
    if (::unlinkat(dir_fd_, file_name.c_str(), 0) == 0) {
      spdlog::info("store: removed {} left by an interrupted write",
                   LogPath(it->path().string()));
    } else {
      spdlog::warn("store: cannot remove {}: {}", LogPath(it->path().string()),
                   ErrnoText(errno));
    }
  }
  return ReadLimitSetDirLogged(dir_, wire::FileNaming::kNamesTheSet);
}

absl::Status Store::WriteFileAtomically(const std::string& file_name,
                                        absl::string_view contents) {
  const std::string temp = absl::StrCat(".", file_name, kTempInfix, ::getpid(),
                                        "-", temp_counter_++);
  const std::string path = (fs::path(dir_) / file_name).string();
  auto fail = [&](int err, absl::string_view step) {
    ::unlinkat(dir_fd_, temp.c_str(), 0);
    return absl::InternalError(absl::StrCat("store: writing ", path, ": ", step,
                                            ": ", ErrnoText(err)));
  };
  int fd = ::openat(dir_fd_, temp.c_str(),
                    O_WRONLY | O_CREAT | O_EXCL | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail(errno, "create temporary file");
  if (absl::Status s = WriteAll(fd, contents); !s.ok()) {
    ::close(fd);
    ::unlinkat(dir_fd_, temp.c_str(), 0);
    return absl::InternalError(
        absl::StrCat("store: writing ", path, ": ", s.message()));
  }
  if (::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    return fail(err, "fsync");
  }
  if (::close(fd) != 0) return fail(errno, "close");
  if (::renameat(dir_fd_, temp.c_str(), dir_fd_, file_name.c_str()) != 0) {
    return fail(errno, "rename");
  }
  if (::fsync(dir_fd_) != 0) {
    // The rename happened; only its durability is in doubt.
    return absl::InternalError(
        absl::StrCat("store: writing ", path,
                     ": fsync of the directory: ", ErrnoText(errno)));
  }
  return absl::OkStatus();
}

absl::Status Store::Write(const v1::LimitSet& set) {
  if (!wire::IsValidLimitSetName(set.name())) {
    return wire::CheckLimitSetName(set.name(), "limit_set.name");
  }
  return WriteFileAtomically(absl::StrCat(set.name(), kJsonSuffix),
                             wire::LimitSetToJson(set));
}

absl::Status Store::Remove(absl::string_view name) {
  if (!wire::IsValidLimitSetName(name)) {
    return wire::CheckLimitSetName(name, "name");
  }
  const std::string file_name = absl::StrCat(name, kJsonSuffix);
  if (::unlinkat(dir_fd_, file_name.c_str(), 0) != 0 && errno != ENOENT) {
    return absl::InternalError(absl::StrCat("store: removing ", PathFor(name),
                                            ": ", ErrnoText(errno)));
  }
  if (::fsync(dir_fd_) != 0) {
    return absl::InternalError(
        absl::StrCat("store: removing ", PathFor(name),
                     ": fsync of the directory: ", ErrnoText(errno)));
  }
  return absl::OkStatus();
}

bool Store::WasSeeded() const {
  return ::faccessat(dir_fd_, std::string{kSeededMarker}.c_str(), F_OK, 0) == 0;
}

absl::Status Store::MarkSeeded() {
  return WriteFileAtomically(std::string{kSeededMarker}, "seeded\n");
}

}  // namespace jointlimits::server
