#include "server/constraints_service.h"

#include "server/batch_evaluator.h"
#include "server/call_log.h"
#include "server/stream_reactor.h"

namespace jointlimits::server {

ConstraintsService::ConstraintsService(const Registry* registry,
                                       const ServingState* state,
                                       const Authorizer* auth,
                                       const ServerLimits& limits,
                                       Metrics* metrics)
    : registry_(registry),
      state_(state),
      auth_(auth),
      limits_(limits),
      metrics_(metrics) {}

grpc::ServerUnaryReactor* ConstraintsService::Evaluate(
    grpc::CallbackServerContext* context, const v1::FrameBatch* request,
    v1::FrameResult* response) {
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
  reactor->Finish(ToGrpcStatus(status));
  return reactor;
}

grpc::ServerBidiReactor<v1::FrameBatch, v1::FrameResult>*
ConstraintsService::Stream(grpc::CallbackServerContext* context) {
  return StreamReactor::Start(context, registry_, state_, &streams_, auth_,
                              limits_, metrics_);
}

}  // namespace jointlimits::server
