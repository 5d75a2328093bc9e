// Command-line flags of jointlimits-server, each with a matching environment
// variable.
#ifndef JOINTLIMITS_SERVER_FLAGS_H_
#define JOINTLIMITS_SERVER_FLAGS_H_

#include <optional>
#include <string>

namespace jointlimits::server {

/// Everything the server is configured with.
struct ServerFlags {
  /// `--listen`, JOINTLIMITS_LISTEN: host:port to serve on.
  std::string listen = "127.0.0.1:50051";
  /// `--data-dir`, JOINTLIMITS_DATA_DIR: the store, one `<name>.json` per set.
  std::string data_dir = "./var/jointlimits";
  /// `--seed-dir`, JOINTLIMITS_SEED_DIR: limit-set files loaded into the store
  /// on first start, when it is empty. Empty: no seeding.
  std::string seed_dir;
  /// `--log-level`, JOINTLIMITS_LOG_LEVEL: trace, debug, info, warn, error,
  /// critical or off.
  std::string log_level = "info";
  /// `--max-message-mb`, JOINTLIMITS_MAX_MESSAGE_MB: the largest request
  /// accepted, in MiB. Responses may be up to twice as large (a clamped batch
  /// with excess is 25/16 of its request).
  int max_message_mb = 64;
  /// `--shutdown-timeout-s`, JOINTLIMITS_SHUTDOWN_TIMEOUT_S: how long a drain
  /// waits for in-flight calls before cancelling them.
  double shutdown_timeout_s = 5.0;
};

/// Parses argv (and the environment) into `flags`. Returns an exit code when
/// the process should exit now (0 after --help or --version, 2 on a bad flag,
/// with the message printed); std::nullopt to go on.
std::optional<int> ParseFlags(int argc, char** argv, ServerFlags* flags);

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_FLAGS_H_
