#include "server/constraints_service.h"

#include "server/batch_evaluator.h"
#include "server/call_log.h"
#include "server/stream_reactor.h"

namespace jointlimits::server {
namespace {

const GrpcMetrics::Method* MethodMetrics(const GrpcMetrics* metrics,
                                         absl::string_view method) {
  return metrics == nullptr ? nullptr : metrics->Find(method);
}

}  // namespace

ConstraintsService::ConstraintsService(const Registry* registry,
                                       const ServingState* state,
                                       const Authorizer* auth,
                                       const ServerLimits& limits,
                                       Metrics* metrics,
                                       const GrpcMetrics* grpc_metrics)
    : registry_(registry),
      state_(state),
      auth_(auth),
      limits_(limits),
      metrics_(metrics),
      evaluate_metrics_(MethodMetrics(grpc_metrics, kEvaluateMethod)),
      stream_metrics_(MethodMetrics(grpc_metrics, kStreamMethod)) {}

grpc::ServerUnaryReactor* ConstraintsService::Evaluate(
    grpc::CallbackServerContext* context, const v1::FrameBatch* request,
    v1::FrameResult* response) {
  GrpcCallMetrics call(evaluate_metrics_);
  call.Received();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status status =
      state_->loaded()
          ? CheckToken(auth_, *context, Scope::kRead, kEvaluateMethod)
          : absl::UnavailableError(
                "the server is starting (loading its store)");
  if (status.ok()) {
    status = EvaluateBatch(*registry_->Current(), *request, response, limits_,
                           metrics_);
  }
  LogCall(*context, kEvaluateMethod, request->limit_set(), status);
  if (status.ok()) call.Sent();
  call.Handled(static_cast<grpc::StatusCode>(status.code()));
  reactor->Finish(ToGrpcStatus(status));
  return reactor;
}

grpc::ServerBidiReactor<v1::FrameBatch, v1::FrameResult>*
ConstraintsService::Stream(grpc::CallbackServerContext* context) {
  return StreamReactor::Start(context, registry_, state_, &streams_, auth_,
                              limits_, metrics_, stream_metrics_);
}

}  // namespace jointlimits::server
