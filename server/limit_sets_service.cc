#include "server/limit_sets_service.h"

#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/call_log.h"
#include "wire/names.h"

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
                                   const ServingState* state,
                                   const Authorizer* auth, Metrics* metrics)
    : catalog_(catalog),
      writer_(writer),
      state_(state),
      auth_(auth),
      metrics_(metrics) {}

absl::StatusOr<std::string> LimitSetsService::WriterName(
    const grpc::CallbackServerContext& context,
    absl::string_view method) const {
  if (auth_ == nullptr) return std::string();
  absl::StatusOr<Principal> principal =
      auth_->Check(context, Scope::kAdmin, method);
  if (!principal.ok()) return principal.status();
  return std::move(principal->name);
}

grpc::ServerUnaryReactor* LimitSetsService::PutLimitSet(
    grpc::CallbackServerContext* context, const v1::PutLimitSetRequest* request,
    v1::LimitSet* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  const std::string& name = request->limit_set().name();
  if (!state_->loaded()) {
    Finish(context, reactor, kPutLimitSetMethod, name, StartingError());
    return reactor;
  }
  absl::StatusOr<std::string> principal =
      WriterName(*context, kPutLimitSetMethod);
  if (!principal.ok()) {
    Finish(context, reactor, kPutLimitSetMethod, name, principal.status());
    return reactor;
  }
  if (!request->has_limit_set()) {
    Finish(context, reactor, kPutLimitSetMethod, name,
           absl::InvalidArgumentError("limit_set: required"));
    return reactor;
  }
  // The request and response stay valid until Finish.
  writer_->Submit([this, context, reactor, request, response,
                   who = *std::move(principal)] {
    absl::StatusOr<v1::LimitSet> stored =
        catalog_->Put(request->limit_set(), request->expected_version());
    if (metrics_ != nullptr) {
      metrics_->RecordWrite("put", static_cast<int>(stored.status().code()));
    }
    const absl::Status status = stored.status();
    if (stored.ok()) {
      *response = *std::move(stored);
      LogWrite(*context, kPutLimitSetMethod, response->name(),
               response->version(), who);
    }
    Finish(context, reactor, kPutLimitSetMethod, request->limit_set().name(),
           status);
  });
  return reactor;
}

grpc::ServerUnaryReactor* LimitSetsService::GetLimitSet(
    grpc::CallbackServerContext* context, const v1::GetLimitSetRequest* request,
    v1::LimitSet* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status status =
      state_->loaded()
          ? CheckToken(auth_, *context, Scope::kRead, kGetLimitSetMethod)
          : StartingError();
  if (status.ok()) status = wire::CheckLimitSetName(request->name(), "name");
  if (status.ok()) {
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
  const absl::Status status =
      state_->loaded()
          ? CheckToken(auth_, *context, Scope::kRead, kListLimitSetsMethod)
          : StartingError();
  if (status.ok()) {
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
  absl::StatusOr<std::string> principal =
      WriterName(*context, kDeleteLimitSetMethod);
  if (!principal.ok()) {
    Finish(context, reactor, kDeleteLimitSetMethod, request->name(),
           principal.status());
    return reactor;
  }
  writer_->Submit([this, context, reactor, request, response,
                   who = *std::move(principal)] {
    absl::StatusOr<uint64_t> deleted =
        catalog_->Delete(request->name(), request->expected_version());
    if (metrics_ != nullptr) {
      metrics_->RecordWrite("delete",
                            static_cast<int>(deleted.status().code()));
    }
    if (deleted.ok()) {
      response->set_deleted_version(*deleted);
      LogWrite(*context, kDeleteLimitSetMethod, request->name(), *deleted, who);
    }
    Finish(context, reactor, kDeleteLimitSetMethod, request->name(),
           deleted.status());
  });
  return reactor;
}

}  // namespace jointlimits::server
