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
#include "google/protobuf/util/json_util.h"
#include "server/log_format.h"
#include "server/names.h"
#include "spdlog/spdlog.h"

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

/// Reads a whole file of at most kMaxLimitSetFileBytes.
absl::StatusOr<std::string> ReadSmallFile(const std::string& path) {
  // O_NONBLOCK: a FIFO swapped in after the caller's check must not block.
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return ErrnoStatus(errno, "open");
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return absl::InvalidArgumentError("not a regular file");
  }
  std::string data;
  char buf[64 * 1024];
  while (true) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      return ErrnoStatus(err, "read");
    }
    if (n == 0) break;
    if (data.size() + static_cast<size_t>(n) > kMaxLimitSetFileBytes) {
      ::close(fd);
      return absl::OutOfRangeError(
          absl::StrCat("larger than ", kMaxLimitSetFileBytes, " bytes"));
    }
    data.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  return data;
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

absl::StatusOr<v1::LimitSet> ParseLimitSetJson(absl::string_view json) {
  v1::LimitSet set;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  auto status = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &set, options);
  if (!status.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "not a LimitSet in protobuf JSON: ", std::string(status.message())));
  }
  return set;
}

std::string LimitSetToJson(const v1::LimitSet& set) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  // A LimitSet has no field JSON cannot print; the status is always OK.
  (void)google::protobuf::util::MessageToJsonString(set, &out, options);
  if (out.empty() || out.back() != '\n') out.push_back('\n');
  return out;
}

absl::StatusOr<v1::LimitSet> ReadLimitSetFile(const std::string& path,
                                              bool name_from_file_name) {
  const std::string file_name = fs::path(path).filename().string();
  if (!absl::EndsWith(file_name, kJsonSuffix)) {
    return absl::InvalidArgumentError("not a .json file");
  }
  const std::string stem =
      file_name.substr(0, file_name.size() - kJsonSuffix.size());
  std::error_code type_ec;
  if (!fs::is_regular_file(path, type_ec)) {
    return absl::InvalidArgumentError("not a regular file");
  }
  if (name_from_file_name && !IsValidLimitSetName(stem)) {
    return CheckLimitSetName(stem, "file name");
  }
  absl::StatusOr<std::string> data = ReadSmallFile(path);
  if (!data.ok()) return data.status();
  absl::StatusOr<v1::LimitSet> set = ParseLimitSetJson(*data);
  if (!set.ok()) return set.status();
  if (set->name().empty()) {
    if (!IsValidLimitSetName(stem)) {
      return absl::InvalidArgumentError(
          "the set has no name and the file name is not a valid one");
    }
    set->set_name(stem);
  } else if (name_from_file_name && set->name() != stem) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the set is named \"", set->name(), "\" but the file is ", file_name));
  }
  return set;
}

LimitSetDirContents ReadLimitSetDir(const std::string& dir,
                                    bool name_from_file_name) {
  LimitSetDirContents contents;
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) {
    spdlog::error("store: cannot list directory {}: {}", dir, ec.message());
    contents.readable = false;
    return contents;
  }
  std::vector<fs::path> paths;
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) {
      spdlog::error("store: listing directory {}: {}", dir, ec.message());
      contents.readable = false;
      break;
    }
    const std::string file_name = it->path().filename().string();
    if (absl::StartsWith(file_name, ".")) continue;  // lock, marker, temps
    if (!absl::EndsWith(file_name, kJsonSuffix)) continue;
    paths.push_back(it->path());
  }
  std::sort(paths.begin(), paths.end());
  for (const fs::path& path : paths) {
    ++contents.json_files_seen;
    absl::StatusOr<v1::LimitSet> set =
        ReadLimitSetFile(path.string(), name_from_file_name);
    if (!set.ok()) {
      ++contents.damaged;
      // The message may quote the file's bytes (the JSON parser's does).
      spdlog::error("store: skipping damaged limit-set file {}: {}",
                    LogPath(path.string()), LogText(set.status().message()));
      continue;
    }
    contents.files.push_back(LimitSetFile{path.string(), *std::move(set)});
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
  int lock_fd = ::openat(dir_fd, std::string(kLockFile).c_str(),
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

LimitSetDirContents Store::LoadAll() {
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
  return ReadLimitSetDir(dir_, /*name_from_file_name=*/true);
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
  if (!IsValidLimitSetName(set.name())) {
    return CheckLimitSetName(set.name(), "limit_set.name");
  }
  return WriteFileAtomically(absl::StrCat(set.name(), kJsonSuffix),
                             LimitSetToJson(set));
}

absl::Status Store::Remove(absl::string_view name) {
  if (!IsValidLimitSetName(name)) return CheckLimitSetName(name, "name");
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
  return ::faccessat(dir_fd_, std::string(kSeededMarker).c_str(), F_OK, 0) == 0;
}

absl::Status Store::MarkSeeded() {
  return WriteFileAtomically(std::string(kSeededMarker), "seeded\n");
}

}  // namespace jointlimits::server
