// The versioned, durable collection of limit sets: the store on disk and the
// registry in memory, changed together under one writer lock.
#ifndef JOINTLIMITS_SERVER_CATALOG_H_
#define JOINTLIMITS_SERVER_CATALOG_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "jointlimits/v1/jointlimits.pb.h"
#include "server/limits.h"
#include "server/registry.h"
#include "server/store.h"

namespace jointlimits::server {

/// INVALID_ARGUMENT naming the limit (and its flag) when `set` has more
/// joints, or a joint's polygon more vertices, than `limits` allow.
absl::Status CheckSetLimits(const v1::LimitSet& set,
                            const ServerLimits& limits);

/// Validates (CheckSetLimits first, so an oversized set is never converted)
/// and compiles `set` (its name included) into a registry entry, not yet
/// published (so still mutable). INVALID_ARGUMENT with the core's message (or
/// the name's, or the limit's) when invalid.
absl::StatusOr<std::shared_ptr<LimitSetEntry>> CompileEntry(
    v1::LimitSet set, const ServerLimits& limits = {});

/// Puts and deletes go through the Catalog: checked, compiled, written to the
/// store and only then published in the registry, so an answered write is on
/// disk. Reads go straight to the registry.
class Catalog {
 public:
  /// Both must outlive the Catalog. A null `store` makes the catalog
  /// read-only: Put and Delete fail with FAILED_PRECONDITION naming
  /// `read_only_dir`, and the registry is filled by a ReadOnlyDir.
  Catalog(Store* store, Registry* registry, const ServerLimits& limits = {},
          std::string read_only_dir = "");

  /// Loads every valid set of the store into the registry (damaged files are
  /// logged and skipped). When the store has no set files and was never
  /// seeded, and `seed_dir` is not empty, the valid sets of `seed_dir` are
  /// stored as version 1 first. Fails only if the store cannot be written
  /// while seeding.
  absl::Status LoadAtStartup(const std::string& seed_dir);

  /// Creates or replaces a set: version 1 on creation, +1 on every replace.
  /// A nonzero `expected_version` other than the current one (0 when absent)
  /// fails with FAILED_PRECONDITION and changes nothing; so does a read-only
  /// catalog. Creating a set beyond limits.max_limit_sets is
  /// RESOURCE_EXHAUSTED. Returns the set as stored.
  absl::StatusOr<v1::LimitSet> Put(const v1::LimitSet& set,
                                   uint64_t expected_version);

  /// Deletes a set; NOT_FOUND when absent, FAILED_PRECONDITION on a nonzero
  /// `expected_version` mismatch. Returns the deleted version.
  absl::StatusOr<uint64_t> Delete(absl::string_view name,
                                  uint64_t expected_version);

  const Registry& registry() const { return *registry_; }
  bool read_only() const { return store_ == nullptr; }

 private:
  /// FAILED_PRECONDITION for a write to a read-only catalog.
  absl::Status ReadOnlyError() const;

  Store* store_;
  Registry* registry_;
  const ServerLimits limits_;
  const std::string read_only_dir_;
  absl::Mutex write_mu_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_CATALOG_H_
