// The server's life cycle, as the services see it.
#ifndef JOINTLIMITS_SERVER_SERVING_STATE_H_
#define JOINTLIMITS_SERVER_SERVING_STATE_H_

#include <atomic>

namespace jointlimits::server {

/// Starting (the store is loading: calls get UNAVAILABLE), serving, then
/// draining (calls are still answered while gRPC shuts down; streams end).
class ServingState {
 public:
  enum class Phase { kStarting, kServing, kDraining };

  Phase phase() const { return phase_.load(std::memory_order_acquire); }
  bool loaded() const { return phase() != Phase::kStarting; }
  void set_phase(Phase phase) {
    phase_.store(phase, std::memory_order_release);
  }

 private:
  std::atomic<Phase> phase_{Phase::kStarting};
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_SERVING_STATE_H_
