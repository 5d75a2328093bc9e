# libFuzzer targets (Debian clang): cmake --preset fuzz. Each binary links
# -fsanitize=fuzzer,address,undefined; fuzz/run.sh runs each for a bounded
# time and replays the regression corpus in fuzz/corpus/.
foreach(name limit_set_json_fuzzer limit_set_proto_fuzzer evaluate_fuzzer differential_fuzzer)
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE jointlimits_core jointlimits_reference)
endforeach()
# The two LimitSet fuzzers convert through jointlimits_wire (proto to spec),
# not the whole server library (gRPC services, TLS, the store): compiling that
# under clang with ASan and libFuzzer instrumentation would cost CI ~15 CPU
# minutes for nothing the fuzzers call.
target_link_libraries(limit_set_json_fuzzer PRIVATE jointlimits_wire)
target_link_libraries(limit_set_proto_fuzzer PRIVATE jointlimits_wire)
