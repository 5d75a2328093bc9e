#include "server/health_service.h"

#include <mutex>
#include <optional>
#include <utility>

namespace jointlimits::server {

using ::grpc::health::v1::HealthCheckRequest;
using ::grpc::health::v1::HealthCheckResponse;

/// One Watch call: writes the latest status whenever it differs from the
/// last one written, one write at a time; owns itself until OnDone.
class HealthWatch final : public grpc::ServerWriteReactor<HealthCheckResponse> {
 public:
  static void Start(HealthState* state,
                    const std::shared_ptr<HealthWatch>& watch) {
    watch->self_ = watch;
    if (!state->AddWatch(watch)) {
      // Shut down already: the final status, then the end.
      std::lock_guard<std::mutex> lock(watch->mu_);
      watch->ending_ = true;
    }
    watch->Update(state->Status(watch->service_));
  }

  HealthWatch(HealthState* state, std::string service)
      : state_(state), service_(std::move(service)) {}

  const std::string& service() const { return service_; }

  /// Sends `status` unless it was the last one sent; after the state shut
  /// down, ends the call once it is sent.
  void Update(HealthState::ServingStatus status) {
    std::optional<bool> write;  // true: write; false: finish
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (state_->shut_down()) ending_ = true;
      latest_ = status;
      write = NextLocked();
    }
    Act(write);
  }

  void OnWriteDone(bool ok) override {
    std::optional<bool> act;
    {
      std::lock_guard<std::mutex> lock(mu_);
      writing_ = false;
      if (!ok) broken_ = true;
      act = NextLocked();
    }
    Act(act);
  }

  void OnCancel() override {
    std::optional<bool> act;
    {
      std::lock_guard<std::mutex> lock(mu_);
      broken_ = true;
      act = NextLocked();
    }
    Act(act);
  }

  void OnDone() override {
    state_->RemoveWatch(this);
    std::shared_ptr<HealthWatch> self = std::move(self_);
  }

 private:
  /// What to start next: a write (true), the finish (false) or nothing.
  std::optional<bool> NextLocked() {
    if (finished_ || writing_) return std::nullopt;
    if (!broken_ && (!sent_.has_value() || *sent_ != latest_)) {
      writing_ = true;
      sent_ = latest_;
      response_.set_status(latest_);
      return true;
    }
    if (broken_ || ending_) {
      finished_ = true;
      return false;
    }
    return std::nullopt;
  }

  void Act(std::optional<bool> act) {
    if (!act.has_value()) return;
    if (*act) {
      StartWrite(&response_);
    } else {
      Finish(broken_ ? grpc::Status(grpc::StatusCode::CANCELLED, "cancelled")
                     : grpc::Status::OK);
    }
  }

  HealthState* const state_;
  const std::string service_;
  std::shared_ptr<HealthWatch> self_;

  std::mutex mu_;
  HealthCheckResponse response_;  // the write in flight
  HealthState::ServingStatus latest_ = HealthCheckResponse::UNKNOWN;
  std::optional<HealthState::ServingStatus> sent_;
  bool writing_ = false;
  bool ending_ = false;
  bool broken_ = false;
  bool finished_ = false;
};

HealthState::HealthState(const std::vector<std::string>& services) {
  absl::MutexLock lock(&mu_);
  status_[""] = HealthCheckResponse::NOT_SERVING;
  for (const std::string& s : services) {
    status_[s] = HealthCheckResponse::NOT_SERVING;
  }
}

HealthState::~HealthState() = default;

void HealthState::SetServing(bool serving) {
  {
    absl::MutexLock lock(&mu_);
    if (shut_down_) return;
    for (auto& [name, status] : status_) {
      status = serving ? HealthCheckResponse::SERVING
                       : HealthCheckResponse::NOT_SERVING;
    }
  }
  NotifyAll();
}

void HealthState::Shutdown() {
  {
    absl::MutexLock lock(&mu_);
    shut_down_ = true;
    for (auto& [name, status] : status_) {
      status = HealthCheckResponse::NOT_SERVING;
    }
  }
  NotifyAll();
}

HealthState::ServingStatus HealthState::Status(
    const std::string& service) const {
  absl::MutexLock lock(&mu_);
  auto it = status_.find(service);
  return it == status_.end() ? HealthCheckResponse::SERVICE_UNKNOWN
                             : it->second;
}

bool HealthState::shut_down() const {
  absl::MutexLock lock(&mu_);
  return shut_down_;
}

bool HealthState::AddWatch(const std::shared_ptr<HealthWatch>& watch) {
  absl::MutexLock lock(&mu_);
  if (shut_down_) return false;
  watches_[watch.get()] = watch;
  return true;
}

void HealthState::RemoveWatch(HealthWatch* watch) {
  absl::MutexLock lock(&mu_);
  watches_.erase(watch);
}

void HealthState::NotifyAll() {
  // Updates run outside mu_: they start writes deep into gRPC.
  std::vector<std::shared_ptr<HealthWatch>> watches;
  {
    absl::MutexLock lock(&mu_);
    for (auto& [raw, weak] : watches_) {
      if (std::shared_ptr<HealthWatch> w = weak.lock()) {
        watches.push_back(std::move(w));
      }
    }
  }
  for (const auto& watch : watches) watch->Update(Status(watch->service()));
}

grpc::ServerUnaryReactor* HealthService::Check(
    grpc::CallbackServerContext* context, const HealthCheckRequest* request,
    HealthCheckResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const HealthState::ServingStatus status = state_->Status(request->service());
  if (status == HealthCheckResponse::SERVICE_UNKNOWN) {
    reactor->Finish(grpc::Status(grpc::StatusCode::NOT_FOUND,
                                 "unknown service: " + request->service()));
  } else {
    response->set_status(status);
    reactor->Finish(grpc::Status::OK);
  }
  return reactor;
}

grpc::ServerWriteReactor<HealthCheckResponse>* HealthService::Watch(
    grpc::CallbackServerContext* context, const HealthCheckRequest* request) {
  auto watch = std::make_shared<HealthWatch>(state_, request->service());
  HealthWatch* raw = watch.get();
  HealthWatch::Start(state_, watch);
  return raw;
}

}  // namespace jointlimits::server
