# The C++ client: the library jointlimits_client (jointlimits::client::Client)
# and the CLI `jointlimits`.

# grpc.health.v1 client stubs. Debian ships no health.proto and no generated
# C++ health stub, so the two messages and the service are written out in
# proto/grpc/health/v1/health.proto (the standard protocol's wire names).
set(_jl_client_proto_dir ${CMAKE_CURRENT_SOURCE_DIR}/proto)
set(_jl_client_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
if(TARGET protobuf::protoc)
  set(_jl_client_protoc $<TARGET_FILE:protobuf::protoc>)
else()
  set(_jl_client_protoc ${Protobuf_PROTOC_EXECUTABLE})
endif()
set(_jl_health_outs
  ${_jl_client_gen_dir}/grpc/health/v1/health.pb.cc
  ${_jl_client_gen_dir}/grpc/health/v1/health.pb.h
  ${_jl_client_gen_dir}/grpc/health/v1/health.grpc.pb.cc
  ${_jl_client_gen_dir}/grpc/health/v1/health.grpc.pb.h)
add_custom_command(
  OUTPUT ${_jl_health_outs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_jl_client_gen_dir}
  COMMAND ${_jl_client_protoc}
    -I ${_jl_client_proto_dir}
    --cpp_out=${_jl_client_gen_dir}
    --grpc_out=${_jl_client_gen_dir}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    ${_jl_client_proto_dir}/grpc/health/v1/health.proto
  DEPENDS ${_jl_client_proto_dir}/grpc/health/v1/health.proto
  COMMENT "protoc: generating the grpc.health.v1 client stubs"
  VERBATIM)
add_library(jointlimits_health_proto STATIC ${_jl_health_outs})
target_include_directories(jointlimits_health_proto PUBLIC ${_jl_client_gen_dir})
target_link_libraries(jointlimits_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_options(jointlimits_health_proto PRIVATE -w)
set_target_properties(jointlimits_health_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(jointlimits_client src/client.cc)
add_library(jointlimits::client ALIAS jointlimits_client)
target_include_directories(jointlimits_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointlimits_client
  PUBLIC jointlimits_proto gRPC::grpc++ protobuf::libprotobuf
         absl::status absl::statusor absl::time absl::function_ref absl::strings
  PRIVATE jointlimits_health_proto)
set_target_properties(jointlimits_client PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The CLI. Local evaluation (--limits) goes through core/ with the server's
# one wire-to-core converter (server/convert.h in jointlimits_server_lib).
add_library(jointlimits_cli_support STATIC cli/pose_csv.cc)
target_include_directories(jointlimits_cli_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jointlimits_cli_support PUBLIC absl::status absl::statusor absl::strings)

add_executable(jointlimits cli/main.cc)
target_link_libraries(jointlimits PRIVATE
  jointlimits_client jointlimits_cli_support jointlimits_server_lib jointlimits_core
  CLI11::CLI11 absl::str_format)
install(TARGETS jointlimits RUNTIME DESTINATION bin)

add_executable(jointlimits-client-example examples/evaluate_example.cc)
target_link_libraries(jointlimits-client-example PRIVATE jointlimits_client)

if(JOINTLIMITS_BUILD_TESTS)
  add_subdirectory(tests)
endif()
