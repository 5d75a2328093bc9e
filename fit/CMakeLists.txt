# jointlimits_fit: limit sets fitted to motion capture (constraint frames,
# swing polygons, twist ranges), checked with the core. Depends on the core
# and the motion library: no protobuf, no gRPC.
add_library(jointlimits_fit
  src/fit.cc
  src/joint_motion.cc
  src/report_json.cc
  src/speed_fit.cc
  src/sphere_stats.cc
  src/swing_polygon.cc
)
add_library(jointlimits::fit ALIAS jointlimits_fit)
target_include_directories(jointlimits_fit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointlimits_fit
  PUBLIC jointlimits_core jointlimits_motion absl::status absl::statusor glm::glm
  PRIVATE absl::strings absl::flat_hash_map absl::flat_hash_set nlohmann_json::nlohmann_json)
set_target_properties(jointlimits_fit PROPERTIES POSITION_INDEPENDENT_CODE ON)
