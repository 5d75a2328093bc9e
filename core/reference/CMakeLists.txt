# jointlimits_reference: an independent, plain double-precision implementation
# of the joint-limit model (Liu & Prakash), for tests and benchmarks
# only. It shares no code with the fast path: from core/ it takes just the spec
# types (limit_spec.h) and the status constants (evaluate.h), both header-only.
add_library(jointlimits_reference STATIC
  src/evaluate.cc
  src/swing_boundary.cc
  src/twist_range.cc
)
target_include_directories(jointlimits_reference
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
         ${CMAKE_CURRENT_SOURCE_DIR}/../include)
target_compile_features(jointlimits_reference PUBLIC cxx_std_20)
set_target_properties(jointlimits_reference PROPERTIES POSITION_INDEPENDENT_CODE ON)
