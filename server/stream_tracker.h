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
  enum class AddResult {
    kAdded,
    kDraining,  ///< draining has begun: the stream should end at once
    kFull,      ///< `max_streams` are open: the stream was not added
  };
  /// Adds an open stream, unless draining has begun (it is added, and drained
  /// with the others) or `max_streams` are already open.
  AddResult Add(const std::shared_ptr<StreamReactor>& stream,
                size_t max_streams);
  /// Forgets a stream (from its OnDone; nothing if it was never added).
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
