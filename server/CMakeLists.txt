# jointlimits-server: the gRPC service. Everything but main() lives in
# jointlimits_server_lib so tests and tools can link it.
add_library(jointlimits_server_lib
  batch_evaluator.cc
  call_log.cc
  catalog.cc
  constraints_service.cc
  convert.cc
  flags.cc
  limit_sets_service.cc
  names.cc
  registry.cc
  serial_executor.cc
  stream_reactor.cc
  stream_tracker.cc
  server_app.cc
  store.cc
)
target_include_directories(jointlimits_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(jointlimits_server_lib
  PUBLIC
    jointlimits_core
    jointlimits_proto
    gRPC::grpc++
    protobuf::libprotobuf
    absl::status
    absl::statusor
    absl::strings
    absl::str_format
    absl::flat_hash_map
    absl::synchronization
    spdlog::spdlog
    CLI11::CLI11
  PRIVATE
    gRPC::grpc++_reflection)

add_executable(jointlimits-server main.cc)
target_link_libraries(jointlimits-server PRIVATE jointlimits_server_lib)
install(TARGETS jointlimits-server RUNTIME DESTINATION bin)
