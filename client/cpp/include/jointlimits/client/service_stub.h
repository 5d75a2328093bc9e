// The seam between jointlimits::client::Client and gRPC: every RPC the
// client makes, one virtual method each, as google-cloud-cpp's *Stub
// classes are. The default implementation calls the generated stubs over a
// channel (MakeGrpcServiceStub); tests give the Client a GMock one
// (client/cpp/tests/mock_service_stub.h), so its error mapping, argument
// checks, deadlines, metadata and result decoding run without a server.
//
// The methods take the ClientContext the Client prepared (deadline,
// wait-for-ready, the bearer token) and return gRPC's own status: turning it
// into absl::Status, with the method's name, is the Client's job.
#ifndef JOINTLIMITS_CLIENT_SERVICE_STUB_H_
#define JOINTLIMITS_CLIENT_SERVICE_STUB_H_

#include <chrono>
#include <memory>

#include "grpc/health/v1/health.pb.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "grpcpp/support/status.h"
#include "grpcpp/support/sync_stream.h"
#include "jointlimits/v1/jointlimits.pb.h"

namespace jointlimits::client {

namespace v1 = ::jointlimits::v1;

/// The client side of one Stream call.
using FrameStream =
    grpc::ClientReaderWriterInterface<v1::FrameBatch, v1::FrameResult>;

class ServiceStub {
 public:
  virtual ~ServiceStub() = default;

  // jointlimits.v1.LimitSets
  virtual grpc::Status PutLimitSet(grpc::ClientContext& context,
                                   const v1::PutLimitSetRequest& request,
                                   v1::LimitSet* response) = 0;
  virtual grpc::Status GetLimitSet(grpc::ClientContext& context,
                                   const v1::GetLimitSetRequest& request,
                                   v1::LimitSet* response) = 0;
  virtual grpc::Status ListLimitSets(grpc::ClientContext& context,
                                     const v1::ListLimitSetsRequest& request,
                                     v1::ListLimitSetsResponse* response) = 0;
  virtual grpc::Status DeleteLimitSet(grpc::ClientContext& context,
                                      const v1::DeleteLimitSetRequest& request,
                                      v1::DeleteLimitSetResponse* response) = 0;

  // jointlimits.v1.Constraints
  virtual grpc::Status Evaluate(grpc::ClientContext& context,
                                const v1::FrameBatch& request,
                                v1::FrameResult* response) = 0;
  /// Starts a Stream call on `context` (which must outlive the stream);
  /// nullptr when the call could not be started.
  virtual std::unique_ptr<FrameStream> Stream(grpc::ClientContext& context) = 0;

  // grpc.health.v1.Health
  virtual grpc::Status Check(
      grpc::ClientContext& context,
      const grpc::health::v1::HealthCheckRequest& request,
      grpc::health::v1::HealthCheckResponse* response) = 0;

  /// Waits until the transport is connected; false when `deadline` passes.
  virtual bool WaitForConnected(
      std::chrono::system_clock::time_point deadline) = 0;
};

/// The ServiceStub that makes real calls on `channel` (not null).
std::shared_ptr<ServiceStub> MakeGrpcServiceStub(
    std::shared_ptr<grpc::Channel> channel);

}  // namespace jointlimits::client

#endif  // JOINTLIMITS_CLIENT_SERVICE_STUB_H_
