#include "server/server_app.h"

#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "server/auth.h"
#include "server/catalog.h"
#include "server/constraints_service.h"
#include "server/limit_sets_service.h"
#include "server/log_format.h"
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

void SetHealth(grpc::Server* server, bool serving) {
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
  if (health == nullptr) return;
  for (const char* name : kServiceNames) {
    health->SetServingStatus(name, serving);
  }
  health->SetServingStatus(serving);  // "" and every name above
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
  logger->set_level(spdlog::level::from_str(std::string(level)));
  logger->flush_on(spdlog::level::trace);
  spdlog::set_default_logger(std::move(logger));
}

int RunServer(const ServerFlags& flags) {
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

  Registry registry;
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
  LimitSetsService limit_sets(&catalog, &writer, &state, auth.get());
  ConstraintsService constraints(&registry, &state, auth.get(), flags.limits);

  grpc::EnableDefaultHealthCheckService(true);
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
    health_server = health_builder.BuildAndStart();
    if (health_server == nullptr || health_port == 0) {
      spdlog::critical("cannot listen on {} (--health-listen)",
                       flags.health_listen);
      server->Shutdown(std::chrono::system_clock::now());
      server->Wait();
      return 1;
    }
    SetHealth(health_server.get(), false);
    spdlog::info("health only, plaintext, on {} (port {})", flags.health_listen,
                 health_port);
  }
  auto set_health = [&](bool serving) {
    SetHealth(server.get(), serving);
    if (health_server != nullptr) SetHealth(health_server.get(), serving);
  };
  // Both servers shut down at once (Shutdown blocks until the deadline
  // while calls, such as health Watch calls, are open).
  auto stop = [&](std::chrono::system_clock::time_point deadline) {
    std::thread health_stop;
    if (health_server != nullptr) {
      if (auto* health = health_server->GetHealthCheckService()) {
        health->Shutdown();
      }
      health_stop = std::thread([&] { health_server->Shutdown(deadline); });
    }
    server->Shutdown(deadline);
    server->Wait();
    if (health_stop.joinable()) health_stop.join();
    if (health_server != nullptr) health_server->Wait();
  };
  set_health(false);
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
    dir_poller = std::make_unique<Poller>(interval,
                                          [d = read_only.get()] { d->Poll(); });
  }
  state.set_phase(ServingState::Phase::kServing);
  set_health(true);
  spdlog::info("serving {} limit sets{}", registry.Current()->sets.size(),
               read_only ? " (read-only: Put and Delete are refused)" : "");

  const int signal = WaitForStopSignal();
  spdlog::info("received {}: draining ({} open streams)", strsignal(signal),
               constraints.active_streams());
  state.set_phase(ServingState::Phase::kDraining);
  set_health(false);
  // Permanently NOT_SERVING, which also lets Watch calls end.
  if (auto* health = server->GetHealthCheckService()) health->Shutdown();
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
