// A background thread that calls a function at a fixed interval: how the
// token file and the read-only directory are watched (polling works on every
// file system and follows Kubernetes' symlink swaps, which inotify on the
// files would miss).
#ifndef JOINTLIMITS_SERVER_POLLER_H_
#define JOINTLIMITS_SERVER_POLLER_H_

#include <functional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace jointlimits::server {

class Poller {
 public:
  /// Starts the thread: `poll` runs every `interval` (the first time after
  /// one interval), never concurrently with itself.
  Poller(absl::Duration interval, std::function<void()> poll);
  /// Stops the thread, waiting for a running `poll` to return.
  ~Poller();
  Poller(const Poller&) = delete;
  Poller& operator=(const Poller&) = delete;

 private:
  void Run();

  const absl::Duration interval_;
  const std::function<void()> poll_;
  absl::Mutex mu_;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_POLLER_H_
