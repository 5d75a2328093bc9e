#include "server/constraints_service.h"

#include "server/batch_evaluator.h"
#include "server/call_log.h"
#include "server/stream_reactor.h"

namespace jointlimits::server {

ConstraintsService::ConstraintsService(const Registry* registry,
                                       const ServingState* state)
    : registry_(registry), state_(state) {}

grpc::ServerUnaryReactor* ConstraintsService::Evaluate(
    grpc::CallbackServerContext* context, const v1::FrameBatch* request,
    v1::FrameResult* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status status;
  if (!state_->loaded()) {
    status =
        absl::UnavailableError("the server is starting (loading its store)");
  } else {
    status = EvaluateBatch(*registry_->Current(), *request, response);
  }
  LogCall(*context, kEvaluateMethod, request->limit_set(), status);
  reactor->Finish(ToGrpcStatus(status));
  return reactor;
}

grpc::ServerBidiReactor<v1::FrameBatch, v1::FrameResult>*
ConstraintsService::Stream(grpc::CallbackServerContext* context) {
  return StreamReactor::Start(context, registry_, state_, &streams_);
}

}  // namespace jointlimits::server
