# jointlimits-server: the gRPC service. Everything but main() lives in
# jointlimits_server_lib so tests and tools can link it.
find_package(OpenSSL REQUIRED)  # libssl-dev, which libgrpc-dev depends on

add_library(jointlimits_server_lib
  auth.cc
  batch_evaluator.cc
  call_log.cc
  catalog.cc
  constraints_service.cc
  file_id.cc
  flags.cc
  grpc_metrics.cc
  health_service.cc
  limit_sets_service.cc
  metrics.cc
  poller.cc
  read_only_dir.cc
  registry.cc
  serial_executor.cc
  stream_reactor.cc
  stream_tracker.cc
  subject_histories.cc
  server_app.cc
  store.cc
  transport.cc
)
target_include_directories(jointlimits_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(jointlimits_server_lib
  PUBLIC
    jointlimits_core
    jointlimits_wire
    jointlimits_proto
    gRPC::grpc++
    protobuf::libprotobuf
    absl::status
    absl::statusor
    absl::strings
    absl::str_format
    absl::flat_hash_map
    absl::synchronization
    absl::flat_hash_set
    absl::time
    spdlog::spdlog
    CLI11::CLI11
    jointlimits_health_proto
    prometheus-cpp::core
    prometheus-cpp::pull
  PRIVATE
    gRPC::grpc++_reflection
    OpenSSL::Crypto)

target_compile_definitions(jointlimits_server_lib PRIVATE
  JOINTLIMITS_VERSION="${PROJECT_VERSION}")

add_executable(jointlimits-server main.cc)
target_link_libraries(jointlimits-server PRIVATE jointlimits_server_lib)
install(TARGETS jointlimits-server RUNTIME DESTINATION bin)
