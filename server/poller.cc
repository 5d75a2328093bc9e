#include "server/poller.h"

#include <utility>

namespace jointlimits::server {

Poller::Poller(absl::Duration interval, std::function<void()> poll)
    : interval_(interval), poll_(std::move(poll)), thread_([this] { Run(); }) {}

Poller::~Poller() {
  {
    absl::MutexLock lock(&mu_);
    stopping_ = true;
  }
  thread_.join();
}

void Poller::Run() {
  while (true) {
    {
      absl::MutexLock lock(&mu_);
      const absl::Time deadline = absl::Now() + interval_;
      while (!stopping_ && absl::Now() < deadline) {
        mu_.AwaitWithDeadline(absl::Condition(&stopping_), deadline);
      }
      if (stopping_) return;
    }
    poll_();
  }
}

}  // namespace jointlimits::server
