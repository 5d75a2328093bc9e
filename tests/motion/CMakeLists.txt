# Tests of the BVH reader (jointlimits_motion): files the tests write
# themselves (random hierarchies, channel orders and offsets), every
# malformed case, and the clips in data/mocap/.
include(GoogleTest)
add_executable(jointlimits_motion_tests
  bvh_malformed_test.cc
  bvh_reader_test.cc
  bvh_writer.cc)
target_include_directories(jointlimits_motion_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jointlimits_motion_tests
  PRIVATE jointlimits_motion absl::strings absl::str_format GTest::gtest_main)
target_compile_definitions(jointlimits_motion_tests
  PRIVATE JOINTLIMITS_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(jointlimits_motion_tests DISCOVERY_MODE PRE_TEST
                     PROPERTIES LABELS "motion" TIMEOUT 300)
