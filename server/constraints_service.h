// The Constraints service: Evaluate (one batch) and Stream (a pipelined
// bidirectional stream of batches).
#ifndef JOINTLIMITS_SERVER_CONSTRAINTS_SERVICE_H_
#define JOINTLIMITS_SERVER_CONSTRAINTS_SERVICE_H_

#include <cstddef>

#include "grpcpp/grpcpp.h"
#include "jointlimits/v1/jointlimits.grpc.pb.h"
#include "server/auth.h"
#include "server/grpc_metrics.h"
#include "server/limits.h"
#include "server/metrics.h"
#include "server/registry.h"
#include "server/serving_state.h"
#include "server/stream_tracker.h"

namespace jointlimits::server {

/// Evaluation takes no lock held by writers: each batch reads one registry
/// snapshot and is evaluated wholly against the version of its set in that
/// snapshot (FrameResult.limit_set_version says which). With an Authorizer,
/// both methods need a token of scope `read` (or `admin`).
///
/// Its calls' gRPC metrics are counted here, not by an interceptor (see
/// GrpcMetrics): `grpc_metrics` must name this service in `self_counted`.
class ConstraintsService final : public v1::Constraints::CallbackService {
 public:
  /// All must outlive the service; `auth` may be null (no
  /// authentication), `metrics` and `grpc_metrics` too (nothing counted).
  ConstraintsService(const Registry* registry, const ServingState* state,
                     const Authorizer* auth = nullptr,
                     const ServerLimits& limits = {},
                     Metrics* metrics = nullptr,
                     const GrpcMetrics* grpc_metrics = nullptr);

  grpc::ServerUnaryReactor* Evaluate(grpc::CallbackServerContext* context,
                                     const v1::FrameBatch* request,
                                     v1::FrameResult* response) override;
  grpc::ServerBidiReactor<v1::FrameBatch, v1::FrameResult>* Stream(
      grpc::CallbackServerContext* context) override;

  /// Starts draining: every open stream (and any opened from now on) answers
  /// the batches it has already read and then ends with UNAVAILABLE.
  void DrainStreams() { streams_.DrainAll(); }
  /// Open streams.
  size_t active_streams() const { return streams_.size(); }

 private:
  const Registry* registry_;
  const ServingState* state_;
  const Authorizer* auth_;
  const ServerLimits limits_;
  Metrics* const metrics_;
  /// The methods' gRPC counters (null: not counted).
  const GrpcMetrics::Method* const evaluate_metrics_;
  const GrpcMetrics::Method* const stream_metrics_;
  StreamTracker streams_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_CONSTRAINTS_SERVICE_H_
