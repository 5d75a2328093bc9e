# jointlimits_proto: the C++ messages and gRPC stubs of the wire contract
# (proto/jointlimits/v1/jointlimits.proto), generated with protoc and
# grpc_cpp_plugin into the build tree.
set(JOINTLIMITS_PROTO_SRC_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(JOINTLIMITS_PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(JOINTLIMITS_PROTO_FILES jointlimits/v1/jointlimits.proto)

if(TARGET protobuf::protoc)
  set(_jl_protoc $<TARGET_FILE:protobuf::protoc>)
else()
  set(_jl_protoc ${Protobuf_PROTOC_EXECUTABLE})
endif()
set(_jl_grpc_cpp_plugin $<TARGET_FILE:gRPC::grpc_cpp_plugin>)

# protoc + grpc_cpp_plugin over `protos` (relative to this folder) into a
# static library `target`.
function(jointlimits_proto_library target)
  set(srcs)
  set(hdrs)
  foreach(proto ${ARGN})
    string(REGEX REPLACE "\\.proto$" "" stem ${proto})
    set(outs
      ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.pb.cc
      ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.pb.h
      ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.grpc.pb.cc
      ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.grpc.pb.h)
    add_custom_command(
      OUTPUT ${outs}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${JOINTLIMITS_PROTO_GEN_DIR}
      COMMAND ${_jl_protoc}
        -I ${JOINTLIMITS_PROTO_SRC_DIR}
        --cpp_out=${JOINTLIMITS_PROTO_GEN_DIR}
        --grpc_out=${JOINTLIMITS_PROTO_GEN_DIR}
        --plugin=protoc-gen-grpc=${_jl_grpc_cpp_plugin}
        ${JOINTLIMITS_PROTO_SRC_DIR}/${proto}
      DEPENDS ${JOINTLIMITS_PROTO_SRC_DIR}/${proto}
      COMMENT "protoc: generating C++ and gRPC code for ${proto}"
      VERBATIM)
    list(APPEND srcs ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.pb.cc
                     ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.grpc.pb.cc)
    list(APPEND hdrs ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.pb.h
                     ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.grpc.pb.h)
  endforeach()
  add_library(${target} ${srcs} ${hdrs})
  target_include_directories(${target} PUBLIC ${JOINTLIMITS_PROTO_GEN_DIR})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf gRPC::grpc++)
  # Generated code is not ours to warn about.
  target_compile_options(${target} PRIVATE -w)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

jointlimits_proto_library(jointlimits_proto ${JOINTLIMITS_PROTO_FILES})
# grpc.health.v1 (grpc/health/v1/health.proto): served by the server, called
# by the C++ client; one library, so a binary that links both registers it
# once.
jointlimits_proto_library(jointlimits_health_proto grpc/health/v1/health.proto)

# For other parts of the build (Python stubs for tests, clients).
set(JOINTLIMITS_PROTO_DIR ${JOINTLIMITS_PROTO_SRC_DIR} CACHE INTERNAL
    "Root of the jointlimits .proto files (the -I for protoc)")
