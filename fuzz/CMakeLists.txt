# libFuzzer targets (Debian clang): cmake --preset fuzz. Each binary links
# -fsanitize=fuzzer,address,undefined; fuzz/run.sh runs each for a bounded
# time and replays the regression corpus in fuzz/corpus/.
set(fuzz_targets limit_set_json_fuzzer limit_set_proto_fuzzer evaluate_fuzzer differential_fuzzer)
if(NOT JOINTLIMITS_BUILD_FUZZ)
  # Every other build compiles the targets' sources (no libFuzzer, nothing
  # linked or run), so that they keep compiling and clang-tidy finds them in
  # the build's compilation database (scripts/lint.sh).
  list(TRANSFORM fuzz_targets APPEND .cc OUTPUT_VARIABLE fuzz_sources)
  add_library(jointlimits_fuzz_sources OBJECT ${fuzz_sources})
  target_link_libraries(jointlimits_fuzz_sources PRIVATE jointlimits_core jointlimits_reference jointlimits_wire)
  # Designated initializers leave the other fields at their defaults (clang,
  # the fuzz preset's compiler, does not warn about that).
  target_compile_options(jointlimits_fuzz_sources PRIVATE -Wno-missing-field-initializers)
  return()
endif()
foreach(name ${fuzz_targets})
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
