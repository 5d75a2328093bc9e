# jointlimits_wire: the one door between the wire contract (jointlimits_proto)
# and the core: every conversion from proto messages to core types, the
# limit-set names, and the limit-set file codec (protobuf JSON, directory
# scan). The server, the CLI, the fuzzers and the tests link it; the core
# knows nothing of it.
add_library(jointlimits_wire
  convert.cc
  limit_set_file.cc
  names.cc
)
target_include_directories(jointlimits_wire PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(jointlimits_wire
  PUBLIC
    jointlimits_core
    jointlimits_proto
    protobuf::libprotobuf
    absl::status
    absl::statusor
    absl::strings)
set_target_properties(jointlimits_wire PROPERTIES POSITION_INDEPENDENT_CODE ON)
