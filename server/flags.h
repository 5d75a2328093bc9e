// Command-line flags of jointlimits-server, each with a matching environment
// variable.
#ifndef JOINTLIMITS_SERVER_FLAGS_H_
#define JOINTLIMITS_SERVER_FLAGS_H_

#include <optional>
#include <string>

#include "server/limits.h"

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
  /// `--simd`, JOINTLIMITS_SIMD: the best SIMD instruction set the kernel
  /// may use (one of the core's SimdCapNames(): best, avx512, avx3, avx2,
  /// sse4, ssse3, scalar); it uses the best one the CPU has up to that.
  std::string simd = "best";

  /// `--tls-cert`, JOINTLIMITS_TLS_CERT: the server's certificate chain (PEM).
  /// With `--tls-key`, the server speaks only TLS.
  std::string tls_cert;
  /// `--tls-key`, JOINTLIMITS_TLS_KEY: the private key of `--tls-cert` (PEM).
  std::string tls_key;
  /// `--tls-client-ca`, JOINTLIMITS_TLS_CLIENT_CA: CA certificates (PEM);
  /// when given, every client must present a certificate they signed (mutual
  /// TLS). Needs `--tls-cert`.
  std::string tls_client_ca;
  /// `--plaintext`, JOINTLIMITS_PLAINTEXT: serve without TLS on any address.
  /// Without it and without `--tls-cert`, plaintext is served only on a
  /// loopback address (127.0.0.0/8, [::1], localhost, unix:); anything else
  /// is refused at start.
  bool plaintext = false;
  /// `--health-listen`, JOINTLIMITS_HEALTH_LISTEN: also serve grpc.health.v1
  /// (and nothing else but reflection) in plaintext on this address, for
  /// probes that cannot speak TLS or present a client certificate (the
  /// kubelet's gRPC probes). Empty: no such port.
  std::string health_listen;
  /// `--tokens`, JOINTLIMITS_TOKENS: the bearer-token file (format in
  /// server/auth.h), reread when it changes. Empty: no authentication.
  std::string tokens;
  /// `--read-only-dir`, JOINTLIMITS_READ_ONLY_DIR: serve the limit-set files
  /// of this directory (e.g. a mounted ConfigMap) instead of a store, reload
  /// them when they change, refuse Put and Delete. `--data-dir` and
  /// `--seed-dir` are then unused.
  std::string read_only_dir;
  /// `--reload-interval-s`, JOINTLIMITS_RELOAD_INTERVAL_S: how often the
  /// token file, the read-only directory and the TLS files are checked for
  /// changes (TLS files: whole seconds, at least 1).
  double reload_interval_s = 1.0;
  /// `--max-frames-per-batch`, `--max-joints-per-set`,
  /// `--max-polygon-vertices`, `--max-limit-sets`, `--max-streams`,
  /// `--max-subjects-per-stream`, `--speed-max-gap-ms` (and
  /// JOINTLIMITS_MAX_FRAMES_PER_BATCH, ...): see server/limits.h.
  ServerLimits limits;
  /// `--max-connection-idle-s`, JOINTLIMITS_MAX_CONNECTION_IDLE_S: a
  /// connection without calls for this long is closed (clients reconnect on
  /// their next call). 0: never.
  int max_connection_idle_s = 1800;
  /// `--max-connection-age-s`, JOINTLIMITS_MAX_CONNECTION_AGE_S: after this
  /// long (+-10%) a connection is asked to go away (HTTP/2 GOAWAY): calls on
  /// it, streams included, run to their end, new calls go on a new connection,
  /// so clients re-resolve and spread over new replicas. 0: never.
  int max_connection_age_s = 1800;
  /// `--metrics-listen`, JOINTLIMITS_METRICS_LISTEN: host:port of the
  /// Prometheus endpoint (GET /metrics, plaintext HTTP; port 0 picks a free
  /// one and the log says which); `off` serves none and counts nothing.
  std::string metrics_listen = "127.0.0.1:9464";
  /// `--metrics-per-joint`, JOINTLIMITS_METRICS_PER_JOINT: also count the
  /// rotations outside by joint (a `joint` label: up to 256 series per set
  /// and kind).
  bool metrics_per_joint = false;
};

/// True when `metrics_listen` turns the metrics off.
inline bool MetricsOff(const std::string& metrics_listen) {
  return metrics_listen == "off" || metrics_listen.empty();
}

/// Parses argv (and the environment) into `flags`. Returns an exit code when
/// the process should exit now (0 after --help or --version, 2 on a bad flag,
/// with the message printed); std::nullopt to go on.
std::optional<int> ParseFlags(int argc, char** argv, ServerFlags* flags);

}  // namespace jointlimits::server

#endif  // JOINTLIMITS_SERVER_FLAGS_H_
