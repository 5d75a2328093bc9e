// One log line per failed call or rejected batch, with the peer, the method,
// the limit set and the status.
#ifndef JOINTLIMITS_SERVER_CALL_LOG_H_
#define JOINTLIMITS_SERVER_CALL_LOG_H_

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "grpcpp/server_context.h"
#include "grpcpp/support/status.h"

namespace jointlimits::server {

/// Full gRPC method names, as logged.
inline constexpr absl::string_view kPutLimitSetMethod =
    "/jointlimits.v1.LimitSets/PutLimitSet";
inline constexpr absl::string_view kGetLimitSetMethod =
    "/jointlimits.v1.LimitSets/GetLimitSet";
inline constexpr absl::string_view kListLimitSetsMethod =
    "/jointlimits.v1.LimitSets/ListLimitSets";
inline constexpr absl::string_view kDeleteLimitSetMethod =
    "/jointlimits.v1.LimitSets/DeleteLimitSet";
inline constexpr absl::string_view kEvaluateMethod =
    "/jointlimits.v1.Constraints/Evaluate";
inline constexpr absl::string_view kStreamMethod =
    "/jointlimits.v1.Constraints/Stream";

/// absl and gRPC share their status codes; this carries code and message over.
grpc::Status ToGrpcStatus(const absl::Status& status);

/// Logs a call's outcome: a warning when it failed (with peer, method, set
/// and status), a debug line when it succeeded.
void LogCall(absl::string_view peer, absl::string_view method,
             absl::string_view set, const absl::Status& status);

/// LogCall with the peer of `context`, looked up only when the line is
/// logged.
void LogCall(const grpc::CallbackServerContext& context,
             absl::string_view method, absl::string_view set,
             const absl::Status& status);

/// Logs a write that took effect (info level, for the audit trail): the
/// method, peer, set and version, and the name of the token that made it
/// (`principal`; empty without --tokens). Never the token itself.
void LogWrite(const grpc::CallbackServerContext& context,
              absl::string_view method, absl::string_view set, uint64_t version,
              absl::string_view principal);

/// Logs a Stream batch that was rejected (the stream goes on).
void LogRejectedBatch(absl::string_view peer, absl::string_view set,
                      uint64_t seq, const absl::Status& status);

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_CALL_LOG_H_
