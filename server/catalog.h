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
#include "server/registry.h"
#include "server/store.h"

namespace jointlimits::server {

/// Validates and compiles `set` (its name included) into a registry entry,
/// not yet published (so still mutable).
/// INVALID_ARGUMENT with the core's message (or the name's) when invalid.
absl::StatusOr<std::shared_ptr<LimitSetEntry>> CompileEntry(v1::LimitSet set);

/// Puts and deletes go through the Catalog: checked, compiled, written to the
/// store and only then published in the registry, so an answered write is on
/// disk. Reads go straight to the registry.
class Catalog {
 public:
  /// Both must outlive the Catalog.
  Catalog(Store* store, Registry* registry);

  /// Loads every valid set of the store into the registry (damaged files are
  /// logged and skipped). When the store has no set files and was never
  /// seeded, and `seed_dir` is not empty, the valid sets of `seed_dir` are
  /// stored as version 1 first. Fails only if the store cannot be written
  /// while seeding.
  absl::Status LoadAtStartup(const std::string& seed_dir);

  /// Creates or replaces a set: version 1 on creation, +1 on every replace.
  /// A nonzero `expected_version` other than the current one (0 when absent)
  /// fails with FAILED_PRECONDITION and changes nothing. Returns the set as
  /// stored.
  absl::StatusOr<v1::LimitSet> Put(const v1::LimitSet& set,
                                   uint64_t expected_version);

  /// Deletes a set; NOT_FOUND when absent, FAILED_PRECONDITION on a nonzero
  /// `expected_version` mismatch. Returns the deleted version.
  absl::StatusOr<uint64_t> Delete(absl::string_view name,
                                  uint64_t expected_version);

  const Registry& registry() const { return *registry_; }

 private:
  Store* store_;
  Registry* registry_;
  absl::Mutex write_mu_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_CATALOG_H_
