// The server's life: open the store, serve, load, and drain on a signal.
#ifndef JOINTLIMITS_SERVER_SERVER_APP_H_
#define JOINTLIMITS_SERVER_SERVER_APP_H_

#include "absl/strings/string_view.h"
#include "server/flags.h"

namespace jointlimits::server {

/// Blocks SIGTERM and SIGINT in the calling thread and every thread it
/// starts later, so RunServer can wait for them. Call first thing in main.
void BlockStopSignals();

/// Sends spdlog's output to stderr, one line per event, at `level`.
void ConfigureLogging(absl::string_view level);

/// Runs the server: health NOT_SERVING while the store loads (calls get
/// UNAVAILABLE), then SERVING until SIGTERM or SIGINT. Then it drains:
/// health NOT_SERVING, streams answer the batches already read and end,
/// in-flight calls get up to flags.shutdown_timeout_s to finish, and the
/// server stops. Returns the process exit code: 0 after a drain, 1 when it
/// could not start.
int RunServer(const ServerFlags& flags);

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_SERVER_APP_H_
