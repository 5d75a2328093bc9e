#include "jointlimits/client/service_stub.h"

#include <utility>

#include "grpc/health/v1/health.grpc.pb.h"
#include "jointlimits/v1/jointlimits.grpc.pb.h"

namespace jointlimits::client {
namespace {

namespace v1 = ::jointlimits::v1;
namespace health = ::grpc::health::v1;

/// The generated stubs of the three services on one channel.
class GrpcServiceStub final : public ServiceStub {
 public:
  explicit GrpcServiceStub(std::shared_ptr<grpc::Channel> channel)
      : channel_(std::move(channel)),
        limit_sets_(v1::LimitSets::NewStub(channel_)),
        constraints_(v1::Constraints::NewStub(channel_)),
        health_(health::Health::NewStub(channel_)) {}

  grpc::Status PutLimitSet(grpc::ClientContext& context,
                           const v1::PutLimitSetRequest& request,
                           v1::LimitSet* response) override {
    return limit_sets_->PutLimitSet(&context, request, response);
  }
  grpc::Status GetLimitSet(grpc::ClientContext& context,
                           const v1::GetLimitSetRequest& request,
                           v1::LimitSet* response) override {
    return limit_sets_->GetLimitSet(&context, request, response);
  }
  grpc::Status ListLimitSets(grpc::ClientContext& context,
                             const v1::ListLimitSetsRequest& request,
                             v1::ListLimitSetsResponse* response) override {
    return limit_sets_->ListLimitSets(&context, request, response);
  }
  grpc::Status DeleteLimitSet(grpc::ClientContext& context,
                              const v1::DeleteLimitSetRequest& request,
                              v1::DeleteLimitSetResponse* response) override {
    return limit_sets_->DeleteLimitSet(&context, request, response);
  }
  grpc::Status Evaluate(grpc::ClientContext& context,
                        const v1::FrameBatch& request,
                        v1::FrameResult* response) override {
    return constraints_->Evaluate(&context, request, response);
  }
  std::unique_ptr<FrameStream> Stream(grpc::ClientContext& context) override {
    return constraints_->Stream(&context);
  }
  grpc::Status Check(grpc::ClientContext& context,
                     const health::HealthCheckRequest& request,
                     health::HealthCheckResponse* response) override {
    return health_->Check(&context, request, response);
  }
  bool WaitForConnected(
      std::chrono::system_clock::time_point deadline) override {
    return channel_->WaitForConnected(deadline);
  }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::LimitSets::Stub> limit_sets_;
  std::unique_ptr<v1::Constraints::Stub> constraints_;
  std::unique_ptr<health::Health::Stub> health_;
};

}  // namespace

std::shared_ptr<ServiceStub> MakeGrpcServiceStub(
    std::shared_ptr<grpc::Channel> channel) {
  return std::make_shared<GrpcServiceStub>(std::move(channel));
}

}  // namespace jointlimits::client
