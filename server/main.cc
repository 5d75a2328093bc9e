// jointlimits-server: holds named joint-limit sets in a durable store and
// checks and clamps streams of pose frames against them over gRPC.
#include "server/flags.h"
#include "server/server_app.h"

int main(int argc, char** argv) {
  // Before any thread exists, so that every thread inherits the mask.
  jointlimits::server::BlockStopSignals();
  jointlimits::server::ServerFlags flags;
  if (auto exit_code = jointlimits::server::ParseFlags(argc, argv, &flags)) {
    return *exit_code;
  }
  jointlimits::server::ConfigureLogging(flags.log_level);
  return jointlimits::server::RunServer(flags);
}
