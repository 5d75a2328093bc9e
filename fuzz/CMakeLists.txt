# libFuzzer targets (Debian clang): cmake --preset fuzz. Each binary links
# -fsanitize=fuzzer,address,undefined; fuzz/run.sh runs each for a bounded
# time and replays the regression corpus in fuzz/corpus/.
foreach(name limit_set_json_fuzzer limit_set_proto_fuzzer evaluate_fuzzer differential_fuzzer)
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE jointlimits_core jointlimits_reference)
endforeach()
# The two LimitSet fuzzers need only the server's proto-to-spec conversion
# (server/convert.cc), not the whole server library (gRPC services, TLS, the
# store): compiling that under clang with ASan and libFuzzer instrumentation
# cost CI ~15 CPU minutes for nothing the fuzzers call.
add_library(jointlimits_fuzz_convert STATIC ${PROJECT_SOURCE_DIR}/server/convert.cc)
target_include_directories(jointlimits_fuzz_convert PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(jointlimits_fuzz_convert PUBLIC jointlimits_core jointlimits_proto
                      protobuf::libprotobuf absl::status absl::statusor absl::strings)
target_link_libraries(limit_set_json_fuzzer PRIVATE jointlimits_fuzz_convert)
target_link_libraries(limit_set_proto_fuzzer PRIVATE jointlimits_fuzz_convert)
