#include "server/registry.h"

#include <algorithm>
#include <utility>

namespace jointlimits::server {

const LimitSetEntry* RegistrySnapshot::Find(absl::string_view name) const {
  auto it = sets.find(name);
  return it == sets.end() ? nullptr : it->second.get();
}

std::vector<std::shared_ptr<const LimitSetEntry>>
RegistrySnapshot::SortedEntries() const {
  std::vector<std::shared_ptr<const LimitSetEntry>> out;
  out.reserve(sets.size());
  for (const auto& [name, entry] : sets) out.push_back(entry);
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a->name() < b->name(); });
  return out;
}

Registry::Registry() : current_(std::make_shared<const RegistrySnapshot>()) {}

void Registry::Upsert(std::shared_ptr<const LimitSetEntry> entry) {
  auto next = std::make_shared<RegistrySnapshot>(*Current());
  next->sets.insert_or_assign(entry->name(), std::move(entry));
  Publish(std::move(next));
}

void Registry::UpsertAll(
    std::vector<std::shared_ptr<const LimitSetEntry>> entries) {
  auto next = std::make_shared<RegistrySnapshot>(*Current());
  for (auto& entry : entries) {
    next->sets.insert_or_assign(entry->name(), std::move(entry));
  }
  Publish(std::move(next));
}

void Registry::Erase(absl::string_view name) {
  auto next = std::make_shared<RegistrySnapshot>(*Current());
  next->sets.erase(name);
  Publish(std::move(next));
}

void Registry::ReplaceAll(
    std::vector<std::shared_ptr<const LimitSetEntry>> entries) {
  auto next = std::make_shared<RegistrySnapshot>();
  for (auto& entry : entries) {
    next->sets.insert_or_assign(entry->name(), std::move(entry));
  }
  Publish(std::move(next));
}

void Registry::Publish(std::shared_ptr<RegistrySnapshot> next) {
  const uint64_t generation = Current()->generation + 1;
  next->generation = generation;
  // The snapshot first, then the generation: a reader that sees the new
  // generation is sure to load the new snapshot.
  current_.store(std::move(next), std::memory_order_release);
  generation_.store(generation, std::memory_order_release);
}

}  // namespace jointlimits::server
