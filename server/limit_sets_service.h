// The LimitSets service: Put, Get, List and Delete of named limit sets.
#ifndef JOINTLIMITS_SERVER_LIMIT_SETS_SERVICE_H_
#define JOINTLIMITS_SERVER_LIMIT_SETS_SERVICE_H_

#include "grpcpp/grpcpp.h"
#include "jointlimits/v1/jointlimits.grpc.pb.h"
#include "server/auth.h"
#include "server/catalog.h"
#include "server/metrics.h"
#include "server/serial_executor.h"
#include "server/serving_state.h"

namespace jointlimits::server {

/// Reads answer from the registry on the calling thread; writes (which
/// fsync) run on `writer`, one at a time, and answer when durable. With an
/// Authorizer, Get and List need a token of scope `read` or `admin`, Put and
/// Delete one of scope `admin`.
class LimitSetsService final : public v1::LimitSets::CallbackService {
 public:
  /// All must outlive the service; `auth` may be null (no
  /// authentication), `metrics` too (writes not counted).
  LimitSetsService(Catalog* catalog, SerialExecutor* writer,
                   const ServingState* state, const Authorizer* auth = nullptr,
                   Metrics* metrics = nullptr);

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
  /// The name of the call's admin token ("" without --tokens), or why the
  /// call may not write (UNAUTHENTICATED, PERMISSION_DENIED).
  absl::StatusOr<std::string> WriterName(
      const grpc::CallbackServerContext& context,
      absl::string_view method) const;

  Catalog* catalog_;
  SerialExecutor* writer_;
  const ServingState* state_;
  const Authorizer* auth_;
  Metrics* metrics_;
};

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_LIMIT_SETS_SERVICE_H_
