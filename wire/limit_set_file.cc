#include "wire/limit_set_file.h"

#include <fcntl.h>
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
#include "wire/names.h"

namespace jointlimits::wire {
namespace {

namespace fs = std::filesystem;

constexpr absl::string_view kJsonSuffix = ".json";

/// NOT_FOUND and PERMISSION_DENIED where errno says so, INTERNAL otherwise.
absl::Status ErrnoStatus(int err, absl::string_view what) {
  const std::string message = absl::StrCat(what, ": ", std::strerror(err));
  switch (err) {
    case ENOENT:
    case ENOTDIR:
      return absl::NotFoundError(message);
    case EACCES:
    case EPERM:
      return absl::PermissionDeniedError(message);
    default:
      return absl::InternalError(message);
  }
}

/// Reads a whole file of at most kMaxLimitSetFileBytes; with `regular_only`,
/// anything but a regular file is refused without blocking on it.
absl::StatusOr<std::string> ReadSmallFile(const std::string& path,
                                          bool regular_only) {
  // O_NONBLOCK: a FIFO swapped in after the caller's check must not block.
  const int flags = O_RDONLY | O_CLOEXEC | (regular_only ? O_NONBLOCK : 0);
  int fd = ::open(path.c_str(), flags);
  if (fd < 0) return ErrnoStatus(errno, "open");
  struct stat st;
  if (regular_only && (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode))) {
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

}  // namespace

absl::StatusOr<v1::LimitSet> ParseLimitSetJson(absl::string_view json) {
  v1::LimitSet set;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  auto status = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &set, options);
  if (!status.ok()) {
    const std::string why(status.message());
    return absl::InvalidArgumentError(
        absl::StrCat("not a LimitSet in protobuf JSON: ", why));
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
                                              FileNaming naming) {
  if (naming == FileNaming::kContentOnly) {
    absl::StatusOr<std::string> data =
        ReadSmallFile(path, /*regular_only=*/false);
    if (!data.ok()) return data.status();
    return ParseLimitSetJson(*data);
  }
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
  const bool names_the_set = naming == FileNaming::kNamesTheSet;
  if (names_the_set && !IsValidLimitSetName(stem)) {
    return CheckLimitSetName(stem, "file name");
  }
  absl::StatusOr<std::string> data = ReadSmallFile(path, /*regular_only=*/true);
  if (!data.ok()) return data.status();
  absl::StatusOr<v1::LimitSet> set = ParseLimitSetJson(*data);
  if (!set.ok()) return set.status();
  if (set->name().empty()) {
    if (!IsValidLimitSetName(stem)) {
      return absl::InvalidArgumentError(
          "the set has no name and the file name is not a valid one");
    }
    set->set_name(stem);
  } else if (names_the_set && set->name() != stem) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the set is named \"", set->name(), "\" but the file is ", file_name));
  }
  return set;
}

LimitSetDirContents ReadLimitSetDir(const std::string& dir, FileNaming naming) {
  LimitSetDirContents contents;
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) {
    contents.readable = false;
    contents.error =
        absl::StrCat("cannot list directory ", dir, ": ", ec.message());
    return contents;
  }
  std::vector<fs::path> paths;
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) {
      contents.readable = false;
      contents.error =
          absl::StrCat("listing directory ", dir, ": ", ec.message());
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
    absl::StatusOr<v1::LimitSet> set = ReadLimitSetFile(path.string(), naming);
    if (!set.ok()) {
      contents.damaged.push_back(DamagedFile{path.string(), set.status()});
      continue;
    }
    contents.files.push_back(LimitSetFile{path.string(), *std::move(set)});
  }
  return contents;
}

}  // namespace jointlimits::wire
