#include "server/flags.h"

#include <iostream>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "server/transport.h"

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
  app.add_option("--simd", flags->simd,
                 absl::StrCat("cap the SIMD instruction set: the kernel uses "
                              "the best this CPU has up to it (",
                              absl::StrJoin(SimdCapNames(), ", "), ")"))
      ->envname("JOINTLIMITS_SIMD")
      ->check(CLI::Validator(
          [](std::string& value) -> std::string {
            for (const std::string& name : SimdCapNames()) {
              if (absl::EqualsIgnoreCase(value, name)) return "";
            }
            return absl::StrCat("unknown SIMD target \"",
                                absl::CHexEscape(value),
                                "\" (from --simd or JOINTLIMITS_SIMD): must be "
                                "one of ",
                                absl::StrJoin(SimdCapNames(), ", "));
          },
          "TARGET"))
      ->capture_default_str();

  CLI::Option* cert =
      app.add_option("--tls-cert", flags->tls_cert,
                     "the server's TLS certificate chain (PEM file); with "
                     "--tls-key, the server speaks only TLS")
          ->envname("JOINTLIMITS_TLS_CERT");
  CLI::Option* key = app.add_option("--tls-key", flags->tls_key,
                                    "the private key of --tls-cert (PEM file)")
                         ->envname("JOINTLIMITS_TLS_KEY");
  CLI::Option* client_ca =
      app.add_option("--tls-client-ca", flags->tls_client_ca,
                     "CA certificates (PEM file): require every client to "
                     "present a certificate they signed (mutual TLS)")
          ->envname("JOINTLIMITS_TLS_CLIENT_CA");
  app.add_flag("--plaintext", flags->plaintext,
               "serve without TLS even on a non-loopback address (without "
               "it, and without --tls-cert, only loopback is served)")
      ->envname("JOINTLIMITS_PLAINTEXT");
  cert->needs(key);
  key->needs(cert);
  client_ca->needs(cert);
  app.add_option("--health-listen", flags->health_listen,
                 "also serve only the health service (grpc.health.v1), in "
                 "plaintext, on this host:port: for probes that cannot speak "
                 "TLS, such as the kubelet's")
      ->envname("JOINTLIMITS_HEALTH_LISTEN");
  app.add_option("--tokens", flags->tokens,
                 "bearer-token file (lines of NAME SCOPE TOKEN, scope read or "
                 "admin), reread when it changes; without it, no "
                 "authentication")
      ->envname("JOINTLIMITS_TOKENS");
  app.add_option("--read-only-dir", flags->read_only_dir,
                 "serve the limit-set files (<name>.json) of this directory, "
                 "reloading them when they change, and refuse writes; no "
                 "store is used")
      ->envname("JOINTLIMITS_READ_ONLY_DIR");
  app.add_option("--reload-interval-s", flags->reload_interval_s,
                 "how often the token file, the read-only directory and the "
                 "TLS files are checked for changes, in seconds")
      ->envname("JOINTLIMITS_RELOAD_INTERVAL_S")
      ->check(CLI::Range(0.01, 3600.0))
      ->capture_default_str();

  ServerLimits& limits = flags->limits;
  app.add_option("--max-frames-per-batch", limits.max_frames_per_batch,
                 "most frames in one FrameBatch")
      ->envname("JOINTLIMITS_MAX_FRAMES_PER_BATCH")
      ->check(CLI::Range(1u, 1u << 30))
      ->capture_default_str();
  app.add_option("--max-joints-per-set", limits.max_joints_per_set,
                 "most joints in one limit set (the core's cap is 256)")
      ->envname("JOINTLIMITS_MAX_JOINTS_PER_SET")
      ->check(CLI::Range(size_t{1}, kMaxJointsPerSet))
      ->capture_default_str();
  app.add_option("--max-polygon-vertices", limits.max_polygon_vertices,
                 "most vertices in one swing polygon (the core's cap is 1024)")
      ->envname("JOINTLIMITS_MAX_POLYGON_VERTICES")
      ->check(CLI::Range(size_t{3}, kMaxPolygonVertices))
      ->capture_default_str();
  app.add_option("--max-limit-sets", limits.max_limit_sets,
                 "most limit sets held")
      ->envname("JOINTLIMITS_MAX_LIMIT_SETS")
      ->check(CLI::Range(size_t{1}, size_t{1000000}))
      ->capture_default_str();
  app.add_option("--max-streams", limits.max_streams,
                 "most Stream calls open at once")
      ->envname("JOINTLIMITS_MAX_STREAMS")
      ->check(CLI::Range(size_t{1}, size_t{1000000}))
      ->capture_default_str();
  app.add_option("--max-subjects-per-stream", limits.max_subjects_per_stream,
                 "speed rule: most subjects' histories kept per Stream call "
                 "(least recently used dropped first)")
      ->envname("JOINTLIMITS_MAX_SUBJECTS_PER_STREAM")
      ->check(CLI::Range(size_t{1}, size_t{10000000}))
      ->capture_default_str();
  app.add_option("--speed-max-gap-ms", limits.speed_max_gap_ms,
                 "speed rule: a frame more than this after the subject's "
                 "previous one gets no speed verdict, in milliseconds")
      ->envname("JOINTLIMITS_SPEED_MAX_GAP_MS")
      ->check(CLI::Range(int64_t{1}, int64_t{86400000}))
      ->capture_default_str();
  app.add_option("--max-connection-idle-s", flags->max_connection_idle_s,
                 "close connections without calls after this long, in "
                 "seconds (0: never)")
      ->envname("JOINTLIMITS_MAX_CONNECTION_IDLE_S")
      ->check(CLI::Range(0, 1 << 20))
      ->capture_default_str();
  app.add_option("--max-connection-age-s", flags->max_connection_age_s,
                 "ask clients to move to a new connection after this long, "
                 "in seconds; calls in progress are not cut (0: never)")
      ->envname("JOINTLIMITS_MAX_CONNECTION_AGE_S")
      ->check(CLI::Range(0, 1 << 20))
      ->capture_default_str();
  app.add_option("--metrics-listen", flags->metrics_listen,
                 "host:port to serve Prometheus metrics on (GET /metrics, "
                 "plaintext HTTP; port 0: any free port), or off")
      ->envname("JOINTLIMITS_METRICS_LISTEN")
      ->capture_default_str();
  app.add_flag("--metrics-per-joint", flags->metrics_per_joint,
               "also count rotations outside their limit by joint (a joint "
               "label: many more series)")
      ->envname("JOINTLIMITS_METRICS_PER_JOINT");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // app.exit prints the help, the version or the error; CLI11's own error
    // codes are folded into the conventional 2 for a usage error.
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (absl::Status s = CheckTransportFlags(*flags); !s.ok()) {
    std::cerr << "jointlimits-server: " << s.message() << "\n"
              << "Run with --help for more information.\n";
    return 2;
  }
  return std::nullopt;
}

}  // namespace jointlimits::server
