// Exit codes of the `jointlimits` CLI (also in client/cpp/README.md).
#ifndef JOINTLIMITS_CLIENT_CLI_EXIT_CODES_H_
#define JOINTLIMITS_CLIENT_CLI_EXIT_CODES_H_

#include "absl/status/status.h"

namespace jointlimits::cli {

enum ExitCode : int {
  kExitOk = 0,
  /// check: at least one rotation is outside its limits or invalid input
  /// (the result file is still written).
  kExitOutside = 1,
  /// Bad command line (unknown option, missing argument, bad value).
  kExitUsage = 2,
  /// An input file cannot be read or parsed (limit-set JSON, poses CSV, a
  /// joint the set does not have), or a file of the connection flags
  /// (--token-file, --tls-ca, --tls-cert, --tls-key) cannot be used.
  kExitInput = 3,
  /// An output file cannot be written.
  kExitOutput = 4,
  /// --limits: the core rejected the local limit set.
  kExitInvalidLimits = 5,
  /// health: the server answered but is not SERVING.
  kExitNotServing = 6,
  /// The server's reply does not fit the request (sizes, a set replaced
  /// while a check or clamp ran).
  kExitBadReply = 7,
  /// A bug in the CLI.
  kExitInternal = 8,
  /// A call to the server failed: 100 + its gRPC status code (103
  /// INVALID_ARGUMENT, 104 DEADLINE_EXCEEDED, 105 NOT_FOUND, 109
  /// FAILED_PRECONDITION, 114 UNAVAILABLE: server not reachable, ...).
  kExitRpcBase = 100,
};

inline int RpcExitCode(const absl::Status& status) {
  return kExitRpcBase + static_cast<int>(status.code());
}

}  // namespace jointlimits::cli

#endif  // JOINTLIMITS_CLIENT_CLI_EXIT_CODES_H_
