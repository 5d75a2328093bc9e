# The service's load generator and the null (echo) server it is compared
# with: bench-only binaries, figures in bench/RESULTS.md (bench/report.sh).
add_executable(jointlimits-load load_main.cc histogram.h)
target_include_directories(jointlimits-load PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(jointlimits-load PRIVATE jointlimits_proto gRPC::grpc++
                                               CLI11::CLI11 nlohmann_json::nlohmann_json
                                               absl::synchronization)

add_executable(jointlimits-null-server null_server.cc)
target_link_libraries(jointlimits-null-server PRIVATE jointlimits_proto gRPC::grpc++
                                                      CLI11::CLI11 absl::synchronization)

# Smoke test only (figures are never asserted): ~2 s of load against the real
# server; passes when the output is valid JSON with nonzero frames_per_s.
if(JOINTLIMITS_BUILD_TESTS)
  find_program(JOINTLIMITS_LOAD_PYTHON3 NAMES python3 REQUIRED)
  add_test(NAME bench.load_smoke
    COMMAND ${JOINTLIMITS_LOAD_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/smoke_test.py
            $<TARGET_FILE:jointlimits-load> $<TARGET_FILE:jointlimits-server>)
  set_tests_properties(bench.load_smoke PROPERTIES LABELS "bench" TIMEOUT 15)
endif()
