// The LimitSets service: Put, Get, List and Delete of named limit sets.
#ifndef JOINTLIMITS_SERVER_LIMIT_SETS_SERVICE_H_
#define JOINTLIMITS_SERVER_LIMIT_SETS_SERVICE_H_

#include "grpcpp/grpcpp.h"
#include "jointlimits/v1/jointlimits.grpc.pb.h"
#include "server/catalog.h"
#include "server/serial_executor.h"
#include "server/serving_state.h"

namespace jointlimits::server {

/// Reads answer from the registry on the calling thread; writes (which
/// fsync) run on `writer`, one at a time, and answer when durable.
class LimitSetsService final : public v1::LimitSets::CallbackService {
 public:
  /// All must outlive the service.
  LimitSetsService(Catalog* catalog, SerialExecutor* writer,
                   const ServingState* state);

  grpc::ServerUnaryReactor* PutLimitSet(grpc::CallbackServerContext* context,
                                        const v1::PutLimitSetRequest* request,
                                        v1::LimitSet* response) override;
  grpc::ServerUnaryReactor* GetLimitSet(grpc::CallbackServerContext* context,
                                        const v1::GetLimitSetRequest* request,
                                        v1::LimitSet* response) override;
  grpc::ServerUnaryReactor* ListLimitSets(
      grpc::CallbackServerContext* context,
      const v1::ListLimitSetsRequest* request,
      v1::ListLimitSetsResponse* response) override;
  grpc::ServerUnaryReactor* DeleteLimitSet(
      grpc::CallbackServerContext* context,
      const v1::DeleteLimitSetRequest* request,
      v1::DeleteLimitSetResponse* response) override;

 private:
  Catalog* catalog_;
  SerialExecutor* writer_;
  const ServingState* state_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_LIMIT_SETS_SERVICE_H_
