// The gRPC server metrics of go-grpc-prometheus, by the same names and
// labels: counted by a server interceptor, or by the handlers of the
// services on the hot path (GrpcCallMetrics).
#ifndef JOINTLIMITS_SERVER_GRPC_METRICS_H_
#define JOINTLIMITS_SERVER_GRPC_METRICS_H_

#include <array>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/string_view.h"
#include "grpcpp/support/server_interceptor.h"
#include "grpcpp/support/status.h"
#include "prometheus/counter.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"

namespace jointlimits::server {

/// grpc_server_started_total, grpc_server_handled_total (with grpc_code),
/// grpc_server_msg_received_total, grpc_server_msg_sent_total and the
/// histogram grpc_server_handling_seconds, each labelled grpc_type (unary,
/// client_stream, server_stream, bidi_stream), grpc_service and grpc_method.
/// Every method of the services named at construction is counted (its series
/// exist from the start, at 0, every grpc_code included, as
/// go-grpc-prometheus does); calls of other methods are not, so the label
/// values are bounded by the services served.
///
/// The services named `self_counted` get no interceptor: their handlers
/// count their calls with GrpcCallMetrics. An interceptor costs a trip
/// through gRPC's core per message (the callback API hands every intercepted
/// completion back through an empty batch), which the Constraints service's
/// batches would pay.
class GrpcMetrics {
 public:
  /// `services`: full names (e.g. "jointlimits.v1.Constraints") looked up in
  /// the generated descriptor pool; names not found there are skipped.
  GrpcMetrics(prometheus::Registry* registry,
              const std::vector<std::string>& services,
              const std::vector<std::string>& self_counted = {});
  ~GrpcMetrics();

  /// For ServerBuilder::experimental().SetInterceptorCreators; the factory
  /// refers to this, which must outlive the server.
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
  InterceptorFactory() const;

  /// The buckets (seconds) of grpc_server_handling_seconds.
  static const prometheus::Histogram::BucketBoundaries& HandlingBuckets();

  /// The counters of one method.
  struct Method {
    prometheus::Counter* started = nullptr;
    prometheus::Counter* received = nullptr;
    prometheus::Counter* sent = nullptr;
    std::array<prometheus::Counter*, 17> handled{};  ///< by status code
    prometheus::Histogram* seconds = nullptr;
    /// Counted by the interceptor (else by the service's handlers).
    bool intercepted = true;
  };
  /// The method's counters by its full name ("/pkg.Service/Method"), or null.
  const Method* Find(absl::string_view full_method) const;

 private:
  /// Full method name -> counters; filled at construction, read-only after.
  absl::flat_hash_map<std::string, std::unique_ptr<Method>> methods_;
};

/// The gRPC metrics of one call, by the interceptor's rules: started when
/// made, a message received per read that returned one, a message sent per
/// write started, handled once with the code of the status sent and the
/// time since the start; a call destroyed before it sent a status counts as
/// Canceled (so started == handled). Each count is one atomic add on a
/// counter looked up when the service started.
class GrpcCallMetrics {
 public:
  /// Counts nothing (metrics off, or a method not counted).
  GrpcCallMetrics() = default;
  /// The call has started.
  explicit GrpcCallMetrics(const GrpcMetrics::Method* method);
  ~GrpcCallMetrics();
  GrpcCallMetrics(const GrpcCallMetrics&) = delete;
  GrpcCallMetrics& operator=(const GrpcCallMetrics&) = delete;

  void Received() const {
    if (method_ != nullptr) method_->received->Increment();
  }
  void Sent() const {
    if (method_ != nullptr) method_->sent->Increment();
  }
  /// The call's status went out with `code`; only the first call counts.
  /// Safe from any thread.
  void Handled(grpc::StatusCode code);

 private:
  const GrpcMetrics::Method* const method_ = nullptr;
  const std::chrono::steady_clock::time_point start_{};
  /// Reads and writes of one stream may be counted on two threads.
  std::atomic<bool> handled_{false};
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_GRPC_METRICS_H_
