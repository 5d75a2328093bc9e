#include "server/call_log.h"

#include <string>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "server/log_format.h"
#include "spdlog/spdlog.h"

namespace jointlimits::server {
namespace {

/// Client-supplied text, escaped so that a log line stays one line, and
/// shortened when long.
std::string Printable(absl::string_view text) { return LogText(text); }

}  // namespace

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()),
                      std::string{status.message()});
}

void LogCall(absl::string_view peer, absl::string_view method,
             absl::string_view set, const absl::Status& status) {
  if (status.ok()) {
    spdlog::debug("call ok: method={} peer={} set=\"{}\"", method, peer,
                  Printable(set));
    return;
  }
  spdlog::warn(
      "call failed: method={} peer={} set=\"{}\" status={} message=\"{}\"",
      method, peer, Printable(set), absl::StatusCodeToString(status.code()),
      Printable(status.message()));
}

void LogCall(const grpc::CallbackServerContext& context,
             absl::string_view method, absl::string_view set,
             const absl::Status& status) {
  if (status.ok() && !spdlog::should_log(spdlog::level::debug)) return;
  LogCall(context.peer(), method, set, status);
}

void LogWrite(const grpc::CallbackServerContext& context,
              absl::string_view method, absl::string_view set, uint64_t version,
              absl::string_view principal) {
  spdlog::info("write: method={} peer={} set=\"{}\" version={} principal={}",
               method, context.peer(), Printable(set), version,
               principal.empty() ? "-" : principal);
}

void LogRejectedBatch(absl::string_view peer, absl::string_view set,
                      uint64_t seq, const absl::Status& status) {
  spdlog::info(
      "batch rejected: method={} peer={} set=\"{}\" seq={} status={} "
      "message=\"{}\"",
      kStreamMethod, peer, Printable(set), seq,
      absl::StatusCodeToString(status.code()), Printable(status.message()));
}

}  // namespace jointlimits::server
