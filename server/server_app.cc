#include "server/server_app.h"

#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/cleanup/cleanup.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/time.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "jointlimits/core/compiled_limit_set.h"
#include "server/auth.h"
#include "server/catalog.h"
#include "server/constraints_service.h"
#include "server/grpc_metrics.h"
#include "server/health_service.h"
#include "server/limit_sets_service.h"
#include "server/log_format.h"
#include "server/metrics.h"
#include "server/poller.h"
#include "server/read_only_dir.h"
#include "server/registry.h"
#include "server/serial_executor.h"
#include "server/serving_state.h"
#include "server/store.h"
#include "server/transport.h"
#include "spdlog/sinks/stdout_sinks.h"
#include "spdlog/spdlog.h"

namespace jointlimits::server {
namespace {

constexpr const char* kServiceNames[] = {"jointlimits.v1.LimitSets",
                                         "jointlimits.v1.Constraints"};
/// Every service served, for the gRPC metrics' labels.
constexpr const char* kServedServices[] = {
    "jointlimits.v1.LimitSets", "jointlimits.v1.Constraints",
    "grpc.health.v1.Health", "grpc.reflection.v1alpha.ServerReflection"};

#ifndef JOINTLIMITS_VERSION
#define JOINTLIMITS_VERSION "unknown"
#endif

sigset_t StopSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  return set;
}

int WaitForStopSignal() {
  const sigset_t set = StopSignals();
  int signal = 0;
  while (sigwait(&set, &signal) != 0) {
  }
  return signal;
}

/// gRPC metrics on `builder`'s server, when metrics are on.
void AddMetricsInterceptor(const GrpcMetrics* metrics,
                           grpc::ServerBuilder* builder) {
  if (metrics == nullptr) return;
  std::vector<
      std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
      factories;
  factories.push_back(metrics->InterceptorFactory());
  builder->experimental().SetInterceptorCreators(std::move(factories));
}

}  // namespace

void BlockStopSignals() {
  const sigset_t set = StopSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

void ConfigureLogging(absl::string_view level) {
  auto logger = std::make_shared<spdlog::logger>(
      "jointlimits-server", std::make_shared<spdlog::sinks::stderr_sink_mt>());
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e%z %L %v");
  logger->set_level(spdlog::level::from_str(std::string{level}));
  logger->flush_on(spdlog::level::trace);
  spdlog::set_default_logger(std::move(logger));
}

int RunServer(const ServerFlags& flags) {
  // The SIMD cap: validated by the flag parser. The log line names the
  // target used, the cap and every target this CPU and build offer (best
  // first), so that a cap's effect can be read off it.
  SetSimdCap("best").IgnoreError();
  std::vector<std::string> available;
  for (int64_t t : AvailableSimdTargets()) {
    available.push_back(SimdTargetName(t));
  }
  if (absl::Status s = SetSimdCap(flags.simd); !s.ok()) {
    spdlog::critical("--simd: {}", s.message());
    return 2;
  }
  spdlog::info("SIMD: evaluating with {} (--simd {}; available: {})",
               ActiveSimdTarget(), SimdCap(), absl::StrJoin(available, " "));
  absl::StatusOr<ListenCredentials> credentials = MakeListenCredentials(flags);
  if (!credentials.ok()) {
    spdlog::critical("cannot set up TLS: {}", credentials.status().message());
    return 1;
  }
  std::unique_ptr<Authorizer> auth;
  if (!flags.tokens.empty()) {
    absl::StatusOr<std::unique_ptr<Authorizer>> opened =
        Authorizer::Open(flags.tokens);
    if (!opened.ok()) {
      spdlog::critical("cannot load the token file: {}",
                       opened.status().message());
      return 1;
    }
    auth = *std::move(opened);
    spdlog::info(
        "authentication: bearer tokens from {} ({} tokens, reread when it "
        "changes); health and reflection need none",
        flags.tokens, auth->size());
    if (flags.tls_cert.empty() && !IsLoopbackAddress(flags.listen)) {
      spdlog::warn(
          "authentication: bearer tokens travel in plaintext on {}: anyone "
          "on the path can read them; use --tls-cert",
          flags.listen);
    }
  } else {
    spdlog::warn(
        "authentication: none (no --tokens): every client that can connect "
        "may {}",
        flags.read_only_dir.empty() ? "read, replace and delete limit sets"
                                    : "read the limit sets and evaluate");
  }

  // The metrics endpoint first: a port in use fails the start before the
  // gRPC port is taken.
  Registry registry;
  // Set once the service exists; read by the endpoint's threads.
  std::atomic<const ConstraintsService*> stream_source{nullptr};
  std::unique_ptr<Metrics> metrics;
  std::unique_ptr<GrpcMetrics> grpc_metrics;
  std::unique_ptr<MetricsEndpoint> metrics_endpoint;
  if (!MetricsOff(flags.metrics_listen)) {
    Metrics::Options options;
    options.max_set_labels = flags.limits.max_limit_sets;
    options.per_joint = flags.metrics_per_joint;
    options.version = JOINTLIMITS_VERSION;
    metrics = std::make_unique<Metrics>(options, &registry, [&stream_source] {
      const ConstraintsService* source =
          stream_source.load(std::memory_order_acquire);
      return source == nullptr ? 0 : source->active_streams();
    });
    // The Constraints service counts its own calls: no interceptor on the
    // path of its batches.
    grpc_metrics = std::make_unique<GrpcMetrics>(
        metrics->registry().get(),
        std::vector<std::string>(std::begin(kServedServices),
                                 std::end(kServedServices)),
        std::vector<std::string>{"jointlimits.v1.Constraints"});
    absl::StatusOr<std::unique_ptr<MetricsEndpoint>> endpoint =
        MetricsEndpoint::Start(flags.metrics_listen, *metrics);
    if (!endpoint.ok()) {
      spdlog::critical("{}", endpoint.status().message());
      return 1;
    }
    metrics_endpoint = *std::move(endpoint);
    spdlog::info(
        "metrics: Prometheus text format on http://{}/metrics (port {}), "
        "plaintext HTTP without authentication{}",
        flags.metrics_listen, metrics_endpoint->port(),
        flags.metrics_per_joint ? ", per joint" : "");
  } else {
    spdlog::info("metrics: off (--metrics-listen off)");
  }

  std::unique_ptr<Store> store;
  std::unique_ptr<ReadOnlyDir> read_only;
  if (flags.read_only_dir.empty()) {
    absl::StatusOr<std::unique_ptr<Store>> opened = Store::Open(flags.data_dir);
    if (!opened.ok()) {
      spdlog::critical("cannot open the store: {}", opened.status().message());
      return 1;
    }
    store = *std::move(opened);
  } else {
    read_only = std::make_unique<ReadOnlyDir>(flags.read_only_dir, &registry,
                                              flags.limits);
  }
  ServingState state;
  Catalog catalog(store.get(), &registry, flags.limits, flags.read_only_dir);
  SerialExecutor writer;  // outlives the server: Put/Delete finish on it
  LimitSetsService limit_sets(&catalog, &writer, &state, auth.get(),
                              metrics.get());
  ConstraintsService constraints(&registry, &state, auth.get(), flags.limits,
                                 metrics.get(), grpc_metrics.get());
  stream_source.store(&constraints, std::memory_order_release);
  // The endpoint's threads read `constraints` at every scrape: stop them
  // before it goes, on every way out.
  absl::Cleanup stop_metrics = [&metrics_endpoint] {
    metrics_endpoint.reset();
  };
  // NOT_SERVING from the first moment the port is open until the sets are
  // loaded (our own health service: gRPC's default one starts SERVING).
  HealthState health(std::vector<std::string>(std::begin(kServiceNames),
                                              std::end(kServiceNames)));
  HealthService health_service(&health);
  HealthService health_only_service(&health);

  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(flags.listen, credentials->credentials, &port);
  // One server per port: a second one must fail, not share the port.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  SetKeepalivePolicy(flags, &builder);
  const int max_request = flags.max_message_mb << 20;
  // A clamped batch with excess is 25/16 of its request.
  const int max_response = std::min(flags.max_message_mb, 1023) << 21;
  builder.SetMaxReceiveMessageSize(max_request);
  builder.SetMaxSendMessageSize(max_response);
  builder.RegisterService(&limit_sets);
  builder.RegisterService(&constraints);
  builder.RegisterService(&health_service);
  AddMetricsInterceptor(grpc_metrics.get(), &builder);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    spdlog::critical("cannot listen on {}", flags.listen);
    return 1;
  }
  // The plaintext health-only port: a server of its own, with no service
  // but the default health service (and reflection).
  std::unique_ptr<grpc::Server> health_server;
  if (!flags.health_listen.empty()) {
    grpc::ServerBuilder health_builder;
    int health_port = 0;
    health_builder.AddListeningPort(
        flags.health_listen, grpc::InsecureServerCredentials(), &health_port);
    health_builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
    SetKeepalivePolicy(flags, &health_builder);
    health_builder.SetMaxReceiveMessageSize(64 << 10);
    health_builder.RegisterService(&health_only_service);
    AddMetricsInterceptor(grpc_metrics.get(), &health_builder);
    health_server = health_builder.BuildAndStart();
    if (health_server == nullptr || health_port == 0) {
      spdlog::critical("cannot listen on {} (--health-listen)",
                       flags.health_listen);
      server->Shutdown(std::chrono::system_clock::now());
      server->Wait();
      return 1;
    }
    spdlog::info("health only, plaintext, on {} (port {})", flags.health_listen,
                 health_port);
  }
  // Both servers shut down at once (Shutdown blocks until the deadline
  // while calls are open; health Watch calls end at health.Shutdown()).
  auto stop = [&](std::chrono::system_clock::time_point deadline) {
    health.Shutdown();
    std::thread health_stop;
    if (health_server != nullptr) {
      health_stop = std::thread([&] { health_server->Shutdown(deadline); });
    }
    server->Shutdown(deadline);
    server->Wait();
    if (health_stop.joinable()) health_stop.join();
    if (health_server != nullptr) health_server->Wait();
  };
  spdlog::info("listening on {} (port {}), {}, {}", flags.listen, port,
               credentials->description,
               read_only ? absl::StrCat("read-only ", flags.read_only_dir)
                         : absl::StrCat("store ", flags.data_dir));

  const absl::Status loaded =
      read_only ? read_only->Load() : catalog.LoadAtStartup(flags.seed_dir);
  if (!loaded.ok()) {
    spdlog::critical("cannot load the limit sets: {}", loaded.message());
    stop(std::chrono::system_clock::now());
    return 1;
  }
  const absl::Duration interval = absl::Seconds(flags.reload_interval_s);
  std::unique_ptr<Poller> token_poller;
  if (auth != nullptr) {
    token_poller =
        std::make_unique<Poller>(interval, [a = auth.get()] { a->Reload(); });
  }
  std::unique_ptr<Poller> dir_poller;
  if (read_only != nullptr) {
    if (!flags.seed_dir.empty()) {
      spdlog::info("read-only: --seed-dir {} is not used", flags.seed_dir);
    }
    dir_poller = std::make_unique<Poller>(
        interval, [d = read_only.get(), m = metrics.get()] {
          const ReadOnlyDir::PollResult polled = d->PollFiles();
          if (m != nullptr && (polled.changes > 0 || !polled.ok)) {
            m->RecordReload(polled.ok);
          }
        });
  }
  state.set_phase(ServingState::Phase::kServing);
  // Logged first: a client that sees SERVING finds the line in the log.
  spdlog::info("serving {} limit sets{}", registry.Current()->sets.size(),
               read_only ? " (read-only: Put and Delete are refused)" : "");
  health.SetServing(true);

  const int signal = WaitForStopSignal();
  spdlog::info("received {}: draining ({} open streams)", strsignal(signal),
               constraints.active_streams());
  state.set_phase(ServingState::Phase::kDraining);
  // Permanently NOT_SERVING, which also ends every Watch call.
  health.Shutdown();
  constraints.DrainStreams();
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(
                            flags.shutdown_timeout_s * 1000.0));
  stop(deadline);
  dir_poller.reset();
  token_poller.reset();
  spdlog::info("stopped");
  return 0;
}

}  // namespace jointlimits::server
