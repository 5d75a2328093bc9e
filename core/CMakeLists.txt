# jointlimits_core: the math library. Knows nothing of protobuf, gRPC or logging.
add_library(jointlimits_core
  src/compile.cc
  src/compiled_limit_set.cc
  src/kernel.cc
  src/kernel_any.cc
  src/kernel_check.cc
  src/kernel_clamp.cc
  src/kernel_small.cc
  src/nearest.cc
  src/speed_filter.cc
  src/speed_rule.cc
  src/validate.cc
)
target_include_directories(jointlimits_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(jointlimits_core
  PUBLIC absl::status absl::statusor absl::strings absl::str_format
  PRIVATE glm::glm hwy::hwy hwy::hwy_contrib)
# Highway compiles the kernel for every attainable x86-64 target (EMU128 scalar,
# SSSE3, SSE4, AVX2, AVX-512) and picks one at run time; the baseline stays x86-64.
# Each output mode's loops are a file of their own (kernel_check.cc,
# kernel_clamp.cc, kernel_any.cc), so that they compile in parallel; the
# small-call path of all three is kernel_small.cc.
target_compile_definitions(jointlimits_core PRIVATE HWY_COMPILE_ALL_ATTAINABLE)
set_target_properties(jointlimits_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The independent double-precision reference (tests and benchmarks only).
add_subdirectory(reference)

# Under the fuzz preset the SIMD kernel is built without sanitizers and
# coverage: instrumenting six Highway targets takes clang tens of minutes and
# gigabytes, and gathers/intrinsics are not instrumented by ASan anyway. The
# fuzzers still check every output of the kernel (fuzz/fuzz_support.h).
if(JOINTLIMITS_BUILD_FUZZ)
  set_source_files_properties(src/kernel_any.cc src/kernel_check.cc src/kernel_clamp.cc src/kernel_small.cc src/speed_filter.cc PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all")
endif()
