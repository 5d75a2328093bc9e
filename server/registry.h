// The in-memory registry of compiled limit sets: immutable snapshots swapped
// atomically, so readers never wait for writers.
#ifndef JOINTLIMITS_SERVER_REGISTRY_H_
#define JOINTLIMITS_SERVER_REGISTRY_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/string_view.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "jointlimits/v1/jointlimits.pb.h"

namespace jointlimits::server {

struct EntryMetrics;  // server/metrics.h

/// One version of one limit set, immutable once published (but for the
/// handle on its metric counters, set once on its first batch).
struct LimitSetEntry {
  /// What Evaluate runs.
  std::shared_ptr<const CompiledLimitSet> compiled;
  /// The set as stored and served by Get/List: name and version set.
  v1::LimitSet proto;
  /// Its counters, made by Metrics (server/metrics.h) on the first batch
  /// evaluated against it, so that later batches find them with one atomic
  /// load; null before, and when metrics are off.
  mutable std::atomic<const EntryMetrics*> metrics{nullptr};
  /// Owns *metrics (written once, under Metrics' lock, before `metrics`).
  mutable std::shared_ptr<const void> metrics_owner;

  const std::string& name() const { return proto.name(); }
  uint64_t version() const { return proto.version(); }
};

/// Every limit set at one moment. Immutable once published.
struct RegistrySnapshot {
  /// Increases by one with every published snapshot.
  uint64_t generation = 0;
  absl::flat_hash_map<std::string, std::shared_ptr<const LimitSetEntry>> sets;

  /// The entry named `name`, or nullptr. Does not allocate.
  const LimitSetEntry* Find(absl::string_view name) const;
  /// Every entry, sorted by name.
  std::vector<std::shared_ptr<const LimitSetEntry>> SortedEntries() const;
};

/// Holds the current snapshot. Readers load it with one atomic operation (or,
/// through SnapshotCache, with one atomic integer load when nothing changed);
/// writers build a new snapshot and swap it in. Writers must be serialized by
/// the caller (Catalog does).
class Registry {
 public:
  Registry();
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;

  /// The current snapshot; never null.
  std::shared_ptr<const RegistrySnapshot> Current() const {
    return current_.load(std::memory_order_acquire);
  }
  /// The generation of the current snapshot.
  uint64_t generation() const {
    return generation_.load(std::memory_order_acquire);
  }

  /// Publishes a snapshot with `entry` added or replacing its namesake.
  void Upsert(std::shared_ptr<const LimitSetEntry> entry);
  /// Publishes one snapshot with every entry of `entries` added.
  void UpsertAll(std::vector<std::shared_ptr<const LimitSetEntry>> entries);
  /// Publishes a snapshot without the set `name` (if it was there).
  void Erase(absl::string_view name);
  /// Publishes a snapshot holding exactly `entries` (one per name).
  void ReplaceAll(std::vector<std::shared_ptr<const LimitSetEntry>> entries);

 private:
  void Publish(std::shared_ptr<RegistrySnapshot> next);

  std::atomic<std::shared_ptr<const RegistrySnapshot>> current_;
  std::atomic<uint64_t> generation_{0};
};

/// A reader's handle on the registry (one per stream, not shared between
/// threads): Get() reloads the snapshot only when the registry's generation
/// moved, and otherwise costs one atomic load. The snapshot returned stays
/// valid until the next Get().
class SnapshotCache {
 public:
  explicit SnapshotCache(const Registry* registry)
      : registry_(registry), snapshot_(registry->Current()) {}

  const RegistrySnapshot& Get() {
    if (registry_->generation() != snapshot_->generation) {
      snapshot_ = registry_->Current();
    }
    return *snapshot_;
  }

 private:
  const Registry* registry_;
  std::shared_ptr<const RegistrySnapshot> snapshot_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_REGISTRY_H_
