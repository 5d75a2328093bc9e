#include "server/flags.h"

#include "CLI/CLI.hpp"

namespace jointlimits::server {

std::optional<int> ParseFlags(int argc, char** argv, ServerFlags* flags) {
  CLI::App app{
      "jointlimits-server: holds named joint-limit sets and checks and clamps "
      "streams of pose frames against them over gRPC.",
      "jointlimits-server"};
  app.set_version_flag("--version", "jointlimits-server 0.1.0");
  app.add_option("--listen", flags->listen, "host:port to serve gRPC on")
      ->envname("JOINTLIMITS_LISTEN")
      ->capture_default_str();
  app.add_option("--data-dir", flags->data_dir,
                 "directory of the store: one <name>.json per limit set")
      ->envname("JOINTLIMITS_DATA_DIR")
      ->capture_default_str();
  app.add_option("--seed-dir", flags->seed_dir,
                 "limit-set files (*.json) stored on first start, when the "
                 "store is empty")
      ->envname("JOINTLIMITS_SEED_DIR");
  app.add_option("--log-level", flags->log_level, "log level")
      ->envname("JOINTLIMITS_LOG_LEVEL")
      ->check(CLI::IsMember(
          {"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_option("--max-message-mb", flags->max_message_mb,
                 "largest request accepted, in MiB")
      ->envname("JOINTLIMITS_MAX_MESSAGE_MB")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--shutdown-timeout-s", flags->shutdown_timeout_s,
                 "on SIGTERM/SIGINT, how long to wait for in-flight calls "
                 "before cancelling them, in seconds")
      ->envname("JOINTLIMITS_SHUTDOWN_TIMEOUT_S")
      ->check(CLI::Range(0.0, 600.0))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // app.exit prints the help, the version or the error; CLI11's own error
    // codes are folded into the conventional 2 for a usage error.
    return app.exit(e) == 0 ? 0 : 2;
  }
  return std::nullopt;
}

}  // namespace jointlimits::server
