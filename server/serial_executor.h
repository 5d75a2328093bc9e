// One background thread that runs tasks in order: where blocking work (fsync)
// goes, so gRPC's callback threads never block on disk.
#ifndef JOINTLIMITS_SERVER_SERIAL_EXECUTOR_H_
#define JOINTLIMITS_SERVER_SERIAL_EXECUTOR_H_

#include <deque>
#include <functional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace jointlimits::server {

class SerialExecutor {
 public:
  SerialExecutor();
  /// Runs every task already submitted, then joins the thread.
  ~SerialExecutor();
  SerialExecutor(const SerialExecutor&) = delete;
  SerialExecutor& operator=(const SerialExecutor&) = delete;

  /// Queues `task`; tasks run one at a time, in submission order.
  void Submit(std::function<void()> task);

 private:
  void Run();

  absl::Mutex mu_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_SERIAL_EXECUTOR_H_
