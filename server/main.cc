// jointlimits-server: holds named joint-limit sets in a durable store and
// checks and clamps streams of pose frames against them over gRPC.
#include "absl/synchronization/mutex.h"
#include "server/flags.h"
#include "server/server_app.h"

int main(int argc, char** argv) {
#ifdef NDEBUG
  // Debian's libabsl is built without NDEBUG: every absl::Mutex::Lock in the
  // process (gRPC's included) would record lock order for deadlock detection.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
#endif
  // Before any thread exists, so that every thread inherits the mask.
  jointlimits::server::BlockStopSignals();
  jointlimits::server::ServerFlags flags;
  if (auto exit_code = jointlimits::server::ParseFlags(argc, argv, &flags)) {
    return *exit_code;
  }
  jointlimits::server::ConfigureLogging(flags.log_level);
  return jointlimits::server::RunServer(flags);
}
