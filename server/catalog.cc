#include "server/catalog.h"

#include <utility>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "server/log_format.h"
#include "spdlog/spdlog.h"
#include "wire/convert.h"
#include "wire/names.h"

namespace jointlimits::server {

absl::Status CheckSetLimits(const v1::LimitSet& set,
                            const ServerLimits& limits) {
  const size_t joints = static_cast<size_t>(set.joints_size());
  if (joints > limits.max_joints_per_set) {
    return absl::InvalidArgumentError(
        absl::StrCat("limit_set.joints: ", joints, " joints, at most ",
                     limits.max_joints_per_set,
                     " allowed per limit set (--max-joints-per-set)"));
  }
  for (int i = 0; i < set.joints_size(); ++i) {
    const v1::JointLimit& joint = set.joints(i);
    const size_t vertices =
        static_cast<size_t>(joint.polygon().vertices_size());
    if (vertices > limits.max_polygon_vertices) {
      constexpr size_t kShown = 64;
      return absl::InvalidArgumentError(absl::StrCat(
          "limit_set.joints[", i, "] (joint \"",
          absl::CHexEscape(absl::string_view(joint.joint()).substr(0, kShown)),
          "\"): polygon of ", vertices, " vertices, at most ",
          limits.max_polygon_vertices,
          " allowed per polygon (--max-polygon-vertices)"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<LimitSetEntry>> CompileEntry(
    v1::LimitSet set, const ServerLimits& limits) {
  if (absl::Status s = wire::CheckLimitSetName(set.name(), "limit_set.name");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckSetLimits(set, limits); !s.ok()) return s;
  absl::StatusOr<std::shared_ptr<const CompiledLimitSet>> compiled =
      CompiledLimitSet::Compile(wire::ToLimitSetSpec(set));
  if (!compiled.ok()) {
    // The core's message names the joint, the field and the problem.
    return absl::InvalidArgumentError(compiled.status().message());
  }
  auto entry = std::make_shared<LimitSetEntry>();
  entry->compiled = *std::move(compiled);
  entry->proto = std::move(set);
  return entry;
}

Catalog::Catalog(Store* store, Registry* registry, const ServerLimits& limits,
                 std::string read_only_dir)
    : store_(store),
      registry_(registry),
      limits_(limits),
      read_only_dir_(std::move(read_only_dir)) {}

absl::Status Catalog::ReadOnlyError() const {
  return absl::FailedPreconditionError(
      absl::StrCat("the server is read-only: it serves the limit-set files of ",
                   read_only_dir_, " (--read-only-dir); change them there"));
}

absl::Status Catalog::LoadAtStartup(const std::string& seed_dir) {
  if (read_only()) return ReadOnlyError();
  absl::MutexLock lock(&write_mu_);
  wire::LimitSetDirContents contents = store_->LoadAll();
  if (!contents.readable) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot read the data directory ", store_->dir()));
  }
  if (contents.json_files_seen == 0 && !seed_dir.empty() &&
      !store_->WasSeeded()) {
    wire::LimitSetDirContents seeds =
        ReadLimitSetDirLogged(seed_dir, wire::FileNaming::kFillsEmptyName);
    size_t seeded = 0;
    for (wire::LimitSetFile& file : seeds.files) {
      file.set.set_version(1);
      if (registry_->Current()->sets.size() >= limits_.max_limit_sets) {
        spdlog::error(
            "seed: skipping {}: the store holds {} limit sets, the most "
            "allowed (--max-limit-sets)",
            LogPath(file.path), limits_.max_limit_sets);
        continue;
      }
      if (registry_->Current()->Find(file.set.name()) != nullptr) {
        spdlog::error(
            "seed: skipping {}: a set named \"{}\" was already seeded",
            LogPath(file.path), file.set.name());
        continue;
      }
      absl::StatusOr<std::shared_ptr<LimitSetEntry>> entry =
          CompileEntry(file.set, limits_);
      if (!entry.ok()) {
        spdlog::error("seed: skipping invalid limit-set file {}: {}",
                      LogPath(file.path), LogText(entry.status().message()));
        continue;
      }
      if (absl::Status s = store_->Write((*entry)->proto); !s.ok()) return s;
      registry_->Upsert(*std::move(entry));
      ++seeded;
      spdlog::info("seed: stored limit set \"{}\" from {}", file.set.name(),
                   file.path);
    }
    // An unreadable seed directory is not a seeding: a later start with a
    // readable one still seeds.
    if (seeds.readable) {
      if (absl::Status s = store_->MarkSeeded(); !s.ok()) return s;
    }
    spdlog::info("seed: stored {} limit sets from {}", seeded, seed_dir);
    return absl::OkStatus();
  }
  std::vector<std::shared_ptr<const LimitSetEntry>> loaded;
  loaded.reserve(contents.files.size());
  for (wire::LimitSetFile& file : contents.files) {
    if (file.set.version() == 0) {
      spdlog::warn("store: {} has no version; serving it as version 1",
                   file.path);
      file.set.set_version(1);
    }
    absl::StatusOr<std::shared_ptr<LimitSetEntry>> entry =
        CompileEntry(std::move(file.set), limits_);
    if (!entry.ok()) {
      spdlog::error("store: skipping invalid limit-set file {}: {}",
                    LogPath(file.path), LogText(entry.status().message()));
      continue;
    }
    spdlog::debug("store: loaded \"{}\" version {} from {}", (*entry)->name(),
                  (*entry)->version(), file.path);
    loaded.push_back(*std::move(entry));
  }
  if (loaded.size() > limits_.max_limit_sets) {
    // Stored sets are never dropped; new ones are refused until under.
    spdlog::warn(
        "store: holds {} limit sets, more than --max-limit-sets ({}); Puts "
        "of new sets will fail until some are deleted",
        loaded.size(), limits_.max_limit_sets);
  }
  registry_->UpsertAll(std::move(loaded));
  return absl::OkStatus();
}

absl::StatusOr<v1::LimitSet> Catalog::Put(const v1::LimitSet& set,
                                          uint64_t expected_version) {
  if (read_only()) return ReadOnlyError();
  // Validate and compile outside the lock: it is the expensive part.
  v1::LimitSet stored = set;
  stored.clear_version();
  absl::StatusOr<std::shared_ptr<LimitSetEntry>> entry =
      CompileEntry(std::move(stored), limits_);
  if (!entry.ok()) return entry.status();

  absl::MutexLock lock(&write_mu_);
  std::shared_ptr<const RegistrySnapshot> snapshot = registry_->Current();
  const LimitSetEntry* current = snapshot->Find(set.name());
  const uint64_t current_version = current ? current->version() : 0;
  if (current == nullptr && snapshot->sets.size() >= limits_.max_limit_sets) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "limit sets: the store holds ", snapshot->sets.size(),
        " limit sets, at most ", limits_.max_limit_sets,
        " allowed (--max-limit-sets); delete one or replace an existing set"));
  }
  if (expected_version != 0 && expected_version != current_version) {
    return absl::FailedPreconditionError(
        current == nullptr
            ? absl::StrCat("expected_version: limit set \"", set.name(),
                           "\" does not exist, expected version ",
                           expected_version)
            : absl::StrCat("expected_version: limit set \"", set.name(),
                           "\" has version ", current_version, ", expected ",
                           expected_version));
  }
  // The entry is not shared yet: give it its version before publishing.
  (*entry)->proto.set_version(current_version + 1);
  if (absl::Status s = store_->Write((*entry)->proto); !s.ok()) return s;
  registry_->Upsert(*entry);
  return (*entry)->proto;
}

absl::StatusOr<uint64_t> Catalog::Delete(absl::string_view name,
                                         uint64_t expected_version) {
  if (read_only()) return ReadOnlyError();
  if (absl::Status s = wire::CheckLimitSetName(name, "name"); !s.ok()) return s;
  absl::MutexLock lock(&write_mu_);
  const LimitSetEntry* current = registry_->Current()->Find(name);
  if (current == nullptr) {
    return absl::NotFoundError(
        absl::StrCat("name: limit set \"", name, "\" not found"));
  }
  const uint64_t version = current->version();
  if (expected_version != 0 && expected_version != version) {
    return absl::FailedPreconditionError(
        absl::StrCat("expected_version: limit set \"", name, "\" has version ",
                     version, ", expected ", expected_version));
  }
  if (absl::Status s = store_->Remove(name); !s.ok()) return s;
  registry_->Erase(name);
  return version;
}

}  // namespace jointlimits::server
