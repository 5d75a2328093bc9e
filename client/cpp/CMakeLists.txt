# The C++ client: the library jointlimits_client (jointlimits::client::Client)
# and the CLI `jointlimits`.

# Every RPC goes through a ServiceStub (service_stub.h: the generated stubs by
# default, a mock in the unit tests). grpc.health.v1: jointlimits_health_proto
# (proto/CMakeLists.txt), public since service_stub.h names its messages.
add_library(jointlimits_client src/client.cc src/security.cc src/service_stub.cc)
add_library(jointlimits::client ALIAS jointlimits_client)
target_include_directories(jointlimits_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jointlimits_client
  PUBLIC jointlimits_proto jointlimits_health_proto gRPC::grpc++
         protobuf::libprotobuf absl::status absl::statusor absl::time
         absl::function_ref absl::strings
  PRIVATE jointlimits_wire)
set_target_properties(jointlimits_client PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The CLI. Local evaluation (--limits) goes through core/ with the one
# wire-to-core converter (wire/convert.h in jointlimits_wire).
add_library(jointlimits_cli_support STATIC cli/pose_csv.cc cli/connection.cc)
target_include_directories(jointlimits_cli_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jointlimits_cli_support PUBLIC absl::status absl::statusor absl::strings
  jointlimits_client CLI11::CLI11)

add_executable(jointlimits
  cli/main.cc
  cli/check_bvh.cc
  cli/fit_command.cc
  cli/import_command.cc)
target_link_libraries(jointlimits PRIVATE
  jointlimits_client jointlimits_cli_support jointlimits_wire jointlimits_core
  jointlimits_motion jointlimits_fit CLI11::CLI11 absl::str_format)
install(TARGETS jointlimits RUNTIME DESTINATION bin)

add_executable(jointlimits-client-example examples/evaluate_example.cc)
target_link_libraries(jointlimits-client-example PRIVATE jointlimits_client)

if(JOINTLIMITS_BUILD_TESTS)
  add_subdirectory(tests)
endif()
