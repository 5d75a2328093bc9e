# Tests of the fit (jointlimits_fit): the polygon fit's pieces against the
# double-precision reference, known limits fitted back from synthetic clips,
# the joint selection rules, and fits of the clips in data/mocap/.
include(GoogleTest)
add_executable(jointlimits_fit_tests
  fit_mocap_test.cc
  fit_synthetic_test.cc
  joint_motion_test.cc
  speed_fit_test.cc
  fit_test_support.cc
  swing_polygon_test.cc)
target_include_directories(jointlimits_fit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jointlimits_fit_tests
  PRIVATE jointlimits_fit jointlimits_reference absl::strings
          nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(jointlimits_fit_tests
  PRIVATE JOINTLIMITS_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(jointlimits_fit_tests DISCOVERY_MODE PRE_TEST
                     PROPERTIES LABELS "fit" TIMEOUT 600)
# Joint definitions leave their End Sites out when there are none.
target_compile_options(jointlimits_fit_tests PRIVATE -Wno-missing-field-initializers)
