# The C++ client's tests. Unit tests: the Client over a GMock ServiceStub
# (mock_service_stub.h), no server. Integration tests: one GoogleTest binary
# that starts real jointlimits-server processes on free loopback ports with
# temporary data directories, and runs the `jointlimits` CLI as a process.
add_executable(jointlimits_client_unit_test client_unit_test.cc)
target_link_libraries(jointlimits_client_unit_test PRIVATE
  jointlimits_client GTest::gmock GTest::gtest_main absl::strings)
target_compile_options(jointlimits_client_unit_test PRIVATE -Wno-missing-field-initializers)
add_test(NAME client.cpp.unit COMMAND jointlimits_client_unit_test)
set_tests_properties(client.cpp.unit PROPERTIES LABELS "client;unit" TIMEOUT 300)

add_executable(jointlimits_client_test
  test_server.cc
  client_test.cc
  stream_test.cc
  cli_test.cc
  cli_motion_test.cc
  pose_csv_test.cc
  secure_test.cc
  speed_motion_test.cc
  vectors_test.cc)
target_link_libraries(jointlimits_client_test PRIVATE
  jointlimits_client jointlimits_cli_support jointlimits_wire jointlimits_core
  jointlimits_motion jointlimits_fit jointlimits_vector_runner nlohmann_json::nlohmann_json
  GTest::gtest GTest::gtest_main absl::strings)
target_compile_definitions(jointlimits_client_test PRIVATE
  JOINTLIMITS_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  JOINTLIMITS_TEST_SERVER_BIN="$<TARGET_FILE:jointlimits-server>"
  JOINTLIMITS_TEST_CLI_BIN="$<TARGET_FILE:jointlimits>")
# Designated initializers of option structs leave the other fields default.
target_compile_options(jointlimits_client_test PRIVATE -Wno-missing-field-initializers)
# The test runs both binaries: build them with it.
add_dependencies(jointlimits_client_test jointlimits-server jointlimits)

# One ctest entry per suite, so they run in parallel and fail separately.
set(_jl_client_suites
  "api|ClientTest.*:ClientConnectTest.*:ClientSeedTest.*"
  "stream|StreamTest.*:StreamShutdownTest.*"
  "cli|CliTest.*"
  "motion|CliMotionTest.*"
  "csv|PoseCsvTest.*"
  "speed_motion|SpeedMotionTest.*:SpeedCliTest.*"
  "vectors|VectorsTest.*:VectorFilesTest.*"
  "secure|SecureTest.*:LoadBalancingTest.*")
foreach(entry ${_jl_client_suites})
  string(REPLACE "|" ";" parts "${entry}")
  list(GET parts 0 name)
  list(GET parts 1 filter)
  add_test(NAME client.cpp.${name}
    COMMAND jointlimits_client_test --gtest_filter=${filter})
  set_tests_properties(client.cpp.${name} PROPERTIES
    LABELS "client;integration"
    TIMEOUT 300)
endforeach()
