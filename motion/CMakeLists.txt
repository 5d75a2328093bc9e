# jointlimits_motion: BVH motion capture files read into per-frame local joint
# rotations (float32 quaternions, composed in double precision). Depends on
# Abseil and GLM only: no protobuf, no gRPC, no logging.
add_library(jointlimits_motion
  src/bvh_clip.cc
  src/bvh_parser.cc
  src/quat.cc
)
add_library(jointlimits::motion ALIAS jointlimits_motion)
target_include_directories(jointlimits_motion PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointlimits_motion
  PUBLIC absl::status absl::statusor absl::strings glm::glm
  PRIVATE absl::flat_hash_map)
set_target_properties(jointlimits_motion PROPERTIES POSITION_INDEPENDENT_CODE ON)
