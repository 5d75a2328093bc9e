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

set(_jl_proto_srcs)
set(_jl_proto_hdrs)
foreach(proto ${JOINTLIMITS_PROTO_FILES})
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
  list(APPEND _jl_proto_srcs ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.pb.cc
                             ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.grpc.pb.cc)
  list(APPEND _jl_proto_hdrs ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.pb.h
                             ${JOINTLIMITS_PROTO_GEN_DIR}/${stem}.grpc.pb.h)
endforeach()

add_library(jointlimits_proto ${_jl_proto_srcs} ${_jl_proto_hdrs})
target_include_directories(jointlimits_proto PUBLIC ${JOINTLIMITS_PROTO_GEN_DIR})
target_link_libraries(jointlimits_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to warn about.
target_compile_options(jointlimits_proto PRIVATE -w)
set_target_properties(jointlimits_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# For other parts of the build (Python stubs for tests, clients).
set(JOINTLIMITS_PROTO_DIR ${JOINTLIMITS_PROTO_SRC_DIR} CACHE INTERNAL
    "Root of the jointlimits .proto files (the -I for protoc)")
