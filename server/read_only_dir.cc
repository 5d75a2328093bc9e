#include "server/read_only_dir.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/util/message_differencer.h"
#include "server/catalog.h"
#include "server/log_format.h"
#include "server/store.h"
#include "spdlog/spdlog.h"
#include "wire/limit_set_file.h"
#include "wire/names.h"

namespace jointlimits::server {
namespace {

namespace fs = std::filesystem;

constexpr absl::string_view kJsonSuffix = ".json";

/// For the log: what happens to a set whose new file was not taken.
std::string StillServing(const LimitSetEntry* served) {
  if (served == nullptr) return "the set is not served";
  return absl::StrCat("still serving version ", served->version());
}

}  // namespace

ReadOnlyDir::ReadOnlyDir(std::string dir, Registry* registry,
                         const ServerLimits& limits)
    : dir_(std::move(dir)), registry_(registry), limits_(limits) {}

absl::Status ReadOnlyDir::Load() {
  absl::MutexLock lock(&mu_);
  size_t changes = 0, rejected = 0;
  if (!PollLocked(&changes, &rejected)) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot list the read-only directory ", dir_));
  }
  return absl::OkStatus();
}

ReadOnlyDir::PollResult ReadOnlyDir::PollFiles() {
  absl::MutexLock lock(&mu_);
  PollResult result;
  size_t rejected = 0;
  const bool listed = PollLocked(&result.changes, &rejected);
  result.ok = listed && rejected == 0;
  return result;
}

bool ReadOnlyDir::PollLocked(size_t* changes, size_t* rejected) {
  *changes = 0;
  *rejected = 0;
  std::vector<std::string> file_names;
  std::error_code ec;
  for (fs::directory_iterator it(dir_, ec), end; !ec && it != end;
       it.increment(ec)) {
    std::string file_name = it->path().filename().string();
    // `..data` and `..<timestamp>` of a ConfigMap, editors' temporary files.
    if (absl::StartsWith(file_name, ".")) continue;
    if (!absl::EndsWith(file_name, kJsonSuffix)) continue;
    file_names.push_back(std::move(file_name));
  }
  if (ec) {
    if (!listing_failed_) {
      spdlog::error(
          "read-only: cannot list {}: {}; still serving the {} limit sets "
          "loaded",
          dir_, ec.message(), registry_->Current()->sets.size());
    }
    listing_failed_ = true;
    return false;
  }
  if (listing_failed_) spdlog::info("read-only: {} can be listed again", dir_);
  listing_failed_ = false;
  std::sort(file_names.begin(), file_names.end());

  const std::shared_ptr<const RegistrySnapshot> current = registry_->Current();
  std::vector<std::shared_ptr<const LimitSetEntry>> next;
  absl::flat_hash_set<std::string> next_names;
  absl::flat_hash_map<std::string, FileId> examined;
  absl::flat_hash_set<std::string> logged;
  for (const std::string& file_name : file_names) {
    const std::string path = (fs::path(dir_) / file_name).string();
    const std::string name =
        file_name.substr(0, file_name.size() - kJsonSuffix.size());
    auto served_it = current->sets.end();
    if (wire::IsValidLimitSetName(name)) served_it = current->sets.find(name);
    const LimitSetEntry* served =
        served_it == current->sets.end() ? nullptr : served_it->second.get();
    auto take = [&](std::shared_ptr<const LimitSetEntry> entry) {
      next_names.insert(entry->name());
      next.push_back(std::move(entry));
    };
    // The new file was not taken: the version served before stays.
    auto keep = [&] {
      if (served != nullptr) take(served_it->second);
    };

    if (next.size() >= limits_.max_limit_sets) {
      if (!logged_.contains(file_name)) {
        spdlog::error(
            "read-only: skipping {}: at most {} limit sets are served "
            "(--max-limit-sets)",
            LogPath(path), limits_.max_limit_sets);
      }
      logged.insert(file_name);
      continue;  // a set served before goes (counted with the removals)
    }
    const std::optional<FileId> id = StatFileId(path);
    if (!id.has_value()) {
      if (!logged_.contains(file_name)) {
        spdlog::error("read-only: cannot stat {}: {}; {}", LogPath(path),
                      std::strerror(errno), StillServing(served));
      }
      logged.insert(file_name);
      keep();
      continue;
    }
    examined[file_name] = *id;
    if (auto before = examined_.find(file_name);
        before != examined_.end() && before->second == *id) {
      keep();  // unchanged since last examined
      continue;
    }

    absl::StatusOr<v1::LimitSet> set =
        wire::ReadLimitSetFile(path, wire::FileNaming::kNamesTheSet);
    if (!set.ok()) {
      spdlog::error("read-only: skipping invalid limit-set file {}: {}; {}",
                    LogPath(path), LogText(set.status().message()),
                    StillServing(served));
      ++*rejected;
      keep();
      continue;
    }
    const uint64_t file_version = set->version();
    set->clear_version();
    if (served != nullptr &&
        (file_version == 0 || file_version == served->version())) {
      v1::LimitSet served_content = served->proto;
      served_content.clear_version();
      if (google::protobuf::util::MessageDifferencer::Equals(*set,
                                                             served_content)) {
        keep();  // touched or moved, but the same set
        continue;
      }
    }
    uint64_t version = file_version;
    if (file_version == 0) {
      version = served == nullptr ? 1 : served->version() + 1;
    } else if (served != nullptr && file_version <= served->version()) {
      spdlog::error(
          "read-only: skipping {}: it changed but its version, {}, is not "
          "above the version served; a file with a version must raise it on "
          "every change; {}",
          LogPath(path), file_version, StillServing(served));
      ++*rejected;
      keep();
      continue;
    }
    set->set_version(version);
    absl::StatusOr<std::shared_ptr<LimitSetEntry>> entry =
        CompileEntry(*std::move(set), limits_);
    if (!entry.ok()) {
      spdlog::error("read-only: skipping invalid limit-set file {}: {}; {}",
                    LogPath(path), LogText(entry.status().message()),
                    StillServing(served));
      ++*rejected;
      keep();
      continue;
    }
    spdlog::info("read-only: serving limit set \"{}\" version {} from {}",
                 (*entry)->name(), version, path);
    take(*std::move(entry));
    ++*changes;
  }
  for (const auto& [name, entry] : current->sets) {
    if (next_names.contains(name)) continue;
    spdlog::info(
        "read-only: no longer serving limit set \"{}\" (version {}): its "
        "file is gone or over --max-limit-sets",
        name, entry->version());
    ++*changes;
  }
  examined_ = std::move(examined);
  logged_ = std::move(logged);
  if (*changes > 0) {
    registry_->ReplaceAll(std::move(next));
    spdlog::info("read-only: serving {} limit sets from {}",
                 registry_->Current()->sets.size(), dir_);
  }
  return true;
}

}  // namespace jointlimits::server
