# Reliability tests of jointlimits-server: the store under faults
# (SIGKILL loop, read-only and full data directory, damaged files),
# concurrency (replaces and deletes under 16 streams) and a one-minute soak
# with the server's memory sampled. pytest modules run by Debian's
# /usr/bin/python3, reusing tests/server/jlserver.py; each starts real
# servers on loopback ports. Label: reliability.
find_program(JOINTLIMITS_REL_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT JOINTLIMITS_REL_PYTHON3)
  find_program(JOINTLIMITS_REL_PYTHON3 NAMES python3 REQUIRED)
endif()
if(TARGET protobuf::protoc)
  set(_jl_rel_protoc $<TARGET_FILE:protobuf::protoc>)
else()
  set(_jl_rel_protoc ${Protobuf_PROTOC_EXECUTABLE})
endif()
if(TARGET gRPC::grpc_python_plugin)
  set(_jl_rel_plugin $<TARGET_FILE:gRPC::grpc_python_plugin>)
else()
  find_program(_jl_rel_plugin grpc_python_plugin REQUIRED)
endif()

# name, timeout (s). The soak's length: JOINTLIMITS_SOAK_SECONDS (60).
set(_jl_rel_tests
  store_faults 240
  concurrency 240
  soak 300
)
while(_jl_rel_tests)
  list(POP_FRONT _jl_rel_tests name timeout)
  add_test(
    NAME reliability.${name}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_mount_namespace.sh
            ${JOINTLIMITS_REL_PYTHON3} -m pytest -q -p no:cacheprovider
            --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-${name}
            ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(reliability.${name} PROPERTIES
    LABELS "reliability;integration"
    TIMEOUT ${timeout}
    ENVIRONMENT
      "JOINTLIMITS_METRICS_LISTEN=off;JOINTLIMITS_SERVER_BIN=$<TARGET_FILE:jointlimits-server>;JOINTLIMITS_SOURCE_DIR=${PROJECT_SOURCE_DIR};JOINTLIMITS_PROTOC=${_jl_rel_protoc};JOINTLIMITS_GRPC_PYTHON_PLUGIN=${_jl_rel_plugin};JOINTLIMITS_RELIABILITY_FIGURES=${CMAKE_CURRENT_BINARY_DIR}/reliability-figures.jsonl;PYTHONDONTWRITEBYTECODE=1")
endwhile()
