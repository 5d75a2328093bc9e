# Unit tests of jointlimits_server_lib (GoogleTest, no gRPC traffic).
add_executable(jointlimits_server_lib_test server_lib_test.cc)
target_link_libraries(jointlimits_server_lib_test
  PRIVATE jointlimits_server_lib GTest::gtest_main)
add_test(NAME server.unit COMMAND jointlimits_server_lib_test)
set_tests_properties(server.unit PROPERTIES LABELS "server;unit" TIMEOUT 60)

# The speed rule's per-stream subject map (LRU, bytes per subject); its own
# binary, since it counts every operator new.
add_executable(jointlimits_subject_histories_test subject_histories_test.cc)
target_link_libraries(jointlimits_subject_histories_test
  PRIVATE jointlimits_server_lib GTest::gtest_main)
add_test(NAME server.subject_histories COMMAND jointlimits_subject_histories_test)
set_tests_properties(server.subject_histories PROPERTIES
  LABELS "server;unit" TIMEOUT 60)

# Tokens, the loopback rule, limits and the read-only directory.
add_executable(jointlimits_server_security_test security_lib_test.cc)
target_link_libraries(jointlimits_server_security_test
  PRIVATE jointlimits_server_lib GTest::gtest_main)
add_test(NAME server.security_unit COMMAND jointlimits_server_security_test)
set_tests_properties(server.security_unit PROPERTIES
  LABELS "server;unit" TIMEOUT 60)

# The metrics' count and label cap, the health state.
add_executable(jointlimits_server_metrics_test metrics_lib_test.cc)
target_link_libraries(jointlimits_server_metrics_test
  PRIVATE jointlimits_server_lib GTest::gtest_main)
add_test(NAME server.metrics_unit COMMAND jointlimits_server_metrics_test)
set_tests_properties(server.metrics_unit PROPERTIES
  LABELS "server;unit" TIMEOUT 60)

# Integration tests of jointlimits-server: pytest modules run by Debian's
# /usr/bin/python3 (which has grpcio, protobuf and numpy). Each starts real
# server processes on free loopback ports with temporary data directories and
# talks gRPC to them; the Python stubs are generated at test time with protoc
# and grpc_python_plugin (see jlserver.py).
find_program(JOINTLIMITS_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT JOINTLIMITS_PYTHON3)
  find_program(JOINTLIMITS_PYTHON3 NAMES python3 REQUIRED)
endif()

if(TARGET protobuf::protoc)
  set(_jl_test_protoc $<TARGET_FILE:protobuf::protoc>)
else()
  set(_jl_test_protoc ${Protobuf_PROTOC_EXECUTABLE})
endif()
if(TARGET gRPC::grpc_python_plugin)
  set(_jl_test_grpc_python_plugin $<TARGET_FILE:gRPC::grpc_python_plugin>)
else()
  find_program(_jl_test_grpc_python_plugin grpc_python_plugin REQUIRED)
endif()

set(JOINTLIMITS_SERVER_PYTESTS
  limit_sets
  store
  evaluate
  stream
  speed
  lifecycle
  tls
  auth
  limits
  read_only
  metrics
  health
  prometheus
)
foreach(name ${JOINTLIMITS_SERVER_PYTESTS})
  add_test(
    NAME server.${name}
    COMMAND ${JOINTLIMITS_PYTHON3} -m pytest -q -p no:cacheprovider
            --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-${name}
            ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(server.${name} PROPERTIES
    LABELS "server;integration"
    TIMEOUT 180
    ENVIRONMENT
      "JOINTLIMITS_METRICS_LISTEN=off;JOINTLIMITS_SERVER_BIN=$<TARGET_FILE:jointlimits-server>;JOINTLIMITS_SOURCE_DIR=${PROJECT_SOURCE_DIR};JOINTLIMITS_PROTOC=${_jl_test_protoc};JOINTLIMITS_GRPC_PYTHON_PLUGIN=${_jl_test_grpc_python_plugin};PYTHONDONTWRITEBYTECODE=1")
endforeach()
