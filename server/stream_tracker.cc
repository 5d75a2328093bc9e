#include "server/stream_tracker.h"

#include <vector>

#include "server/stream_reactor.h"

namespace jointlimits::server {

StreamTracker::AddResult StreamTracker::Add(
    const std::shared_ptr<StreamReactor>& stream, size_t max_streams) {
  absl::MutexLock lock(&mu_);
  if (!draining_ && streams_.size() >= max_streams) return AddResult::kFull;
  streams_.emplace(stream.get(), stream);
  return draining_ ? AddResult::kDraining : AddResult::kAdded;
}

void StreamTracker::Remove(StreamReactor* stream) {
  absl::MutexLock lock(&mu_);
  streams_.erase(stream);
}

void StreamTracker::DrainAll() {
  std::vector<std::shared_ptr<StreamReactor>> open;
  {
    absl::MutexLock lock(&mu_);
    draining_ = true;
    open.reserve(streams_.size());
    for (const auto& [raw, weak] : streams_) {
      if (std::shared_ptr<StreamReactor> stream = weak.lock()) {
        open.push_back(std::move(stream));
      }
    }
  }
  // Outside the lock: a stream may finish, and leave, right away.
  for (const auto& stream : open) stream->Drain();
}

size_t StreamTracker::size() const {
  absl::MutexLock lock(&mu_);
  return streams_.size();
}

}  // namespace jointlimits::server
