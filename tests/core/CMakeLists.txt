# Tests of the joint-limit core (issue 2).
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
    test_support.cc
  )
  target_link_libraries(jointlimits_core_tests
    PRIVATE jointlimits_core jointlimits_reference GTest::gtest_main GTest::gmock)
  gtest_discover_tests(jointlimits_core_tests DISCOVERY_MODE PRE_TEST
                       PROPERTIES TIMEOUT 600)
endif()
