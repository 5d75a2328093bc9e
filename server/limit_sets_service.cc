#include "server/limit_sets_service.h"

#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/call_log.h"
#include "server/names.h"

namespace jointlimits::server {
namespace {

const absl::Status& StartingError() {
  static const absl::Status* const kStatus = new absl::Status(
      absl::UnavailableError("the server is starting (loading its store)"));
  return *kStatus;
}

/// Logs the outcome and finishes the call.
void Finish(grpc::CallbackServerContext* context,
            grpc::ServerUnaryReactor* reactor, absl::string_view method,
            absl::string_view set, const absl::Status& status) {
  LogCall(*context, method, set, status);
  reactor->Finish(ToGrpcStatus(status));
}

}  // namespace

LimitSetsService::LimitSetsService(Catalog* catalog, SerialExecutor* writer,
                                   const ServingState* state)
    : catalog_(catalog), writer_(writer), state_(state) {}

grpc::ServerUnaryReactor* LimitSetsService::PutLimitSet(
    grpc::CallbackServerContext* context, const v1::PutLimitSetRequest* request,
    v1::LimitSet* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const std::string& name = request->limit_set().name();
  if (!state_->loaded()) {
    Finish(context, reactor, kPutLimitSetMethod, name, StartingError());
    return reactor;
  }
  if (!request->has_limit_set()) {
    Finish(context, reactor, kPutLimitSetMethod, name,
           absl::InvalidArgumentError("limit_set: required"));
    return reactor;
  }
  // The request and response stay valid until Finish.
  writer_->Submit([this, context, reactor, request, response] {
    absl::StatusOr<v1::LimitSet> stored =
        catalog_->Put(request->limit_set(), request->expected_version());
    if (stored.ok()) *response = *std::move(stored);
    Finish(context, reactor, kPutLimitSetMethod, request->limit_set().name(),
           stored.status());
  });
  return reactor;
}

grpc::ServerUnaryReactor* LimitSetsService::GetLimitSet(
    grpc::CallbackServerContext* context, const v1::GetLimitSetRequest* request,
    v1::LimitSet* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status status;
  if (!state_->loaded()) {
    status = StartingError();
  } else if (status = CheckLimitSetName(request->name(), "name"); status.ok()) {
    std::shared_ptr<const RegistrySnapshot> snapshot =
        catalog_->registry().Current();
    if (const LimitSetEntry* entry = snapshot->Find(request->name())) {
      *response = entry->proto;
    } else {
      status = absl::NotFoundError(
          absl::StrCat("name: limit set \"", request->name(), "\" not found"));
    }
  }
  Finish(context, reactor, kGetLimitSetMethod, request->name(), status);
  return reactor;
}

grpc::ServerUnaryReactor* LimitSetsService::ListLimitSets(
    grpc::CallbackServerContext* context,
    const v1::ListLimitSetsRequest* /*request*/,
    v1::ListLimitSetsResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status status;
  if (!state_->loaded()) {
    status = StartingError();
  } else {
    std::shared_ptr<const RegistrySnapshot> snapshot =
        catalog_->registry().Current();
    for (const auto& entry : snapshot->SortedEntries()) {
      *response->add_limit_sets() = entry->proto;
    }
  }
  Finish(context, reactor, kListLimitSetsMethod, "", status);
  return reactor;
}

grpc::ServerUnaryReactor* LimitSetsService::DeleteLimitSet(
    grpc::CallbackServerContext* context,
    const v1::DeleteLimitSetRequest* request,
    v1::DeleteLimitSetResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  if (!state_->loaded()) {
    Finish(context, reactor, kDeleteLimitSetMethod, request->name(),
           StartingError());
    return reactor;
  }
  writer_->Submit([this, context, reactor, request, response] {
    absl::StatusOr<uint64_t> deleted =
        catalog_->Delete(request->name(), request->expected_version());
    if (deleted.ok()) response->set_deleted_version(*deleted);
    Finish(context, reactor, kDeleteLimitSetMethod, request->name(),
           deleted.status());
  });
  return reactor;
}

}  // namespace jointlimits::server
