// The open Stream calls, so a drain can reach each of them.
#ifndef JOINTLIMITS_SERVER_STREAM_TRACKER_H_
#define JOINTLIMITS_SERVER_STREAM_TRACKER_H_

#include <cstddef>
#include <memory>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"

namespace jointlimits::server {

class StreamReactor;

class StreamTracker {
 public:
  /// Adds an open stream; returns true if draining has already begun (the
  /// stream should end at once).
  bool Add(const std::shared_ptr<StreamReactor>& stream);
  /// Forgets a stream (from its OnDone).
  void Remove(StreamReactor* stream);
  /// Marks every stream, and every stream added later, as draining.
  void DrainAll();
  size_t size() const;

 private:
  mutable absl::Mutex mu_;
  absl::flat_hash_map<StreamReactor*, std::weak_ptr<StreamReactor>> streams_
      ABSL_GUARDED_BY(mu_);
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_STREAM_TRACKER_H_
