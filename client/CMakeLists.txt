# Clients of jointlimits-server: C++ (cpp/: library jointlimits_client and the
# CLI `jointlimits`) and Go (go/: a Go module, tested with `go test` against a
# real server). The Python client (python/) has its own tests.
add_subdirectory(cpp)

if(JOINTLIMITS_BUILD_TESTS)
  # The Go client's tests: `go test ./...` in client/go against a real
  # jointlimits-server. Needs a Go toolchain (go.mod's `go` line or newer) and,
  # on a fresh machine, the Go module proxy for the module's dependencies
  # (pinned in go.sum). Without `go` the test is registered as a failure.
  find_program(JOINTLIMITS_GO NAMES go PATHS /usr/local/go/bin /usr/lib/go/bin)
  if(JOINTLIMITS_GO)
    set(_jl_go_cmd sh ${CMAKE_CURRENT_SOURCE_DIR}/go/run_tests.sh ${JOINTLIMITS_GO}
                   ${CMAKE_CURRENT_BINARY_DIR}/go-cache)
  else()
    set(_jl_go_cmd sh -c "echo 'client.go: no Go toolchain found on PATH' >&2; exit 1")
  endif()
  add_test(NAME client.go
    COMMAND ${_jl_go_cmd}
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/go)
  # The vectors' checker (tests/reference/vector_check.py) runs on Debian's
  # python3, which has numpy.
  find_program(JOINTLIMITS_CONFORMANCE_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT JOINTLIMITS_CONFORMANCE_PYTHON3)
    find_program(JOINTLIMITS_CONFORMANCE_PYTHON3 NAMES python3 REQUIRED)
  endif()
  set_tests_properties(client.go PROPERTIES
    LABELS "client;integration;go"
    TIMEOUT 900
    ENVIRONMENT
      "JOINTLIMITS_METRICS_LISTEN=off;JOINTLIMITS_SERVER=$<TARGET_FILE:jointlimits-server>;JOINTLIMITS_SOURCE_DIR=${PROJECT_SOURCE_DIR};JOINTLIMITS_PYTHON3=${JOINTLIMITS_CONFORMANCE_PYTHON3};GOTOOLCHAIN=local;GOFLAGS=-mod=readonly -buildvcs=false")
endif()
