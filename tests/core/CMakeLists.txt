# Tests of the joint-limit core.
include(GoogleTest)

# The double-precision reference against hand-computed cases; needs only the
# reference, so it builds even while the fast path does not.
add_executable(jointlimits_reference_tests reference_test.cc)
target_link_libraries(jointlimits_reference_tests
  PRIVATE jointlimits_reference GTest::gtest_main GTest::gmock)
gtest_discover_tests(jointlimits_reference_tests DISCOVERY_MODE PRE_TEST)

# Every fast path (scalar and each SIMD target) against the reference, the
# property tests, the curated edge cases and every compile error.
if(TARGET jointlimits_core)
  add_executable(jointlimits_core_tests
    compile_error_test.cc
    edge_case_test.cc
    fast_path_test.cc
    property_test.cc
    simd_cap_test.cc
    speed_test.cc
    test_support.cc
  )
  target_link_libraries(jointlimits_core_tests
    PRIVATE jointlimits_core jointlimits_reference GTest::gtest_main GTest::gmock)
  gtest_discover_tests(jointlimits_core_tests DISCOVERY_MODE PRE_TEST
                       PROPERTIES TIMEOUT 600)
  # JOINTLIMITS_SIMD read at start-up: a known cap applies, an unknown one is
  # reported by SimdEnvironmentStatus() (and fails the run, not ignored).
  add_test(NAME core.simd_env_cap_applies
    COMMAND jointlimits_core_tests --gtest_filter=SimdEnvironment.*)
  set_tests_properties(core.simd_env_cap_applies PROPERTIES
    ENVIRONMENT "JOINTLIMITS_SIMD=AVX2" TIMEOUT 60)
  add_test(NAME core.simd_env_unknown_is_an_error
    COMMAND jointlimits_core_tests --gtest_filter=SimdEnvironment.*)
  set_tests_properties(core.simd_env_unknown_is_an_error PROPERTIES
    ENVIRONMENT "JOINTLIMITS_SIMD=avx9" TIMEOUT 60
    PASS_REGULAR_EXPRESSION "JOINTLIMITS_SIMD=avx9: unknown SIMD target \"avx9\": must be one of best, avx512")
endif()
