# Unit tests of jointlimits_wire (names, conversion, the limit-set file codec).
add_executable(jointlimits_wire_test wire_test.cc)
target_link_libraries(jointlimits_wire_test
  PRIVATE jointlimits_wire GTest::gtest_main)
add_test(NAME wire.unit COMMAND jointlimits_wire_test)
set_tests_properties(wire.unit PROPERTIES LABELS "wire;unit" TIMEOUT 60)
