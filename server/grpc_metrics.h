// The gRPC server metrics of go-grpc-prometheus, by the same names and
// labels, counted by a server interceptor.
#ifndef JOINTLIMITS_SERVER_GRPC_METRICS_H_
#define JOINTLIMITS_SERVER_GRPC_METRICS_H_

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/string_view.h"
#include "grpcpp/support/server_interceptor.h"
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
class GrpcMetrics {
 public:
  /// `services`: full names (e.g. "jointlimits.v1.Constraints") looked up in
  /// the generated descriptor pool; names not found there are skipped.
  GrpcMetrics(prometheus::Registry* registry,
              const std::vector<std::string>& services);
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
  };
  /// The method's counters by its full name ("/pkg.Service/Method"), or null.
  const Method* Find(absl::string_view full_method) const;

 private:
  /// Full method name -> counters; filled at construction, read-only after.
  absl::flat_hash_map<std::string, std::unique_ptr<Method>> methods_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_GRPC_METRICS_H_
