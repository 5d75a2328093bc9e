// grpc.health.v1.Health, with the statuses the server's life cycle sets:
// NOT_SERVING from the moment the port opens until the limit sets are
// loaded, SERVING while serving, NOT_SERVING for good once it drains.
#ifndef JOINTLIMITS_SERVER_HEALTH_SERVICE_H_
#define JOINTLIMITS_SERVER_HEALTH_SERVICE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"

namespace jointlimits::server {

class HealthWatch;

/// The status of the server ("") and of each service it names, shared by
/// every HealthService (the main port's and the health-only port's).
/// Thread-safe.
class HealthState {
 public:
  using ServingStatus = ::grpc::health::v1::HealthCheckResponse::ServingStatus;

  /// Every service in `services` and "" start NOT_SERVING.
  explicit HealthState(const std::vector<std::string>& services);
  ~HealthState();

  /// Sets "" and every service; Watch calls get the new status.
  void SetServing(bool serving);
  /// NOT_SERVING for good: later SetServing calls change nothing, and every
  /// Watch call (open now or later) gets NOT_SERVING and ends, so that none
  /// holds up the server's shutdown.
  void Shutdown();

  /// The status of `service`, or SERVICE_UNKNOWN.
  ServingStatus Status(const std::string& service) const;
  bool shut_down() const;

 private:
  friend class HealthWatch;
  /// False (and `watch` not added) once shut down.
  bool AddWatch(const std::shared_ptr<HealthWatch>& watch);
  void RemoveWatch(HealthWatch* watch);
  void NotifyAll();

  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, ServingStatus> status_ ABSL_GUARDED_BY(mu_);
  bool shut_down_ ABSL_GUARDED_BY(mu_) = false;
  absl::flat_hash_map<HealthWatch*, std::weak_ptr<HealthWatch>> watches_
      ABSL_GUARDED_BY(mu_);
};

/// Check: the status, or NOT_FOUND for a service the server does not name.
/// Watch: the status now and after every change (SERVICE_UNKNOWN for an
/// unknown service, as the protocol says); ends with OK after the final
/// NOT_SERVING once the state shuts down, or when the client cancels.
class HealthService final : public ::grpc::health::v1::Health::CallbackService {
 public:
  /// `state` must outlive the service and every call.
  explicit HealthService(HealthState* state) : state_(state) {}

  grpc::ServerUnaryReactor* Check(
      grpc::CallbackServerContext* context,
      const ::grpc::health::v1::HealthCheckRequest* request,
      ::grpc::health::v1::HealthCheckResponse* response) override;
  grpc::ServerWriteReactor<::grpc::health::v1::HealthCheckResponse>* Watch(
      grpc::CallbackServerContext* context,
      const ::grpc::health::v1::HealthCheckRequest* request) override;

 private:
  HealthState* state_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_HEALTH_SERVICE_H_
