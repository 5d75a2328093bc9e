#include "server/server_app.h"

#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <memory>
#include <string>

#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "server/catalog.h"
#include "server/constraints_service.h"
#include "server/limit_sets_service.h"
#include "server/log_format.h"
#include "server/registry.h"
#include "server/serial_executor.h"
#include "server/serving_state.h"
#include "server/store.h"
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
  absl::StatusOr<std::unique_ptr<Store>> store = Store::Open(flags.data_dir);
  if (!store.ok()) {
    spdlog::critical("cannot open the store: {}", store.status().message());
    return 1;
  }
  Registry registry;
  ServingState state;
  Catalog catalog(store->get(), &registry);
  SerialExecutor writer;  // outlives the server: Put/Delete finish on it
  LimitSetsService limit_sets(&catalog, &writer, &state);
  ConstraintsService constraints(&registry, &state);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(flags.listen, grpc::InsecureServerCredentials(),
                           &port);
  // One server per port: a second one must fail, not share the port.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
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
  SetHealth(server.get(), false);
  spdlog::info("listening on {} (port {}), store {}", flags.listen, port,
               flags.data_dir);

  if (absl::Status s = catalog.LoadAtStartup(flags.seed_dir); !s.ok()) {
    spdlog::critical("cannot load the store: {}", s.message());
    server->Shutdown(std::chrono::system_clock::now());
    server->Wait();
    return 1;
  }
  state.set_phase(ServingState::Phase::kServing);
  SetHealth(server.get(), true);
  spdlog::info("serving {} limit sets", registry.Current()->sets.size());

  const int signal = WaitForStopSignal();
  spdlog::info("received {}: draining ({} open streams)", strsignal(signal),
               constraints.active_streams());
  state.set_phase(ServingState::Phase::kDraining);
  SetHealth(server.get(), false);
  // Permanently NOT_SERVING, which also lets Watch calls end.
  if (auto* health = server->GetHealthCheckService()) health->Shutdown();
  constraints.DrainStreams();
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(
                            flags.shutdown_timeout_s * 1000.0));
  server->Shutdown(deadline);
  server->Wait();
  spdlog::info("stopped");
  return 0;
}

}  // namespace jointlimits::server
