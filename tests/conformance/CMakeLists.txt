# Conformance vectors: tests/vectors/*.json, written by the numpy reference
# tests/reference/make_vectors.py, run through the core directly and through
# the C++, Python and Go clients against a real server; every runner's
# results are judged by the one checker, tests/reference/vector_check.py.
include(GoogleTest)

find_program(JOINTLIMITS_CONFORMANCE_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT JOINTLIMITS_CONFORMANCE_PYTHON3)
  find_program(JOINTLIMITS_CONFORMANCE_PYTHON3 NAMES python3 REQUIRED)
endif()
set(_jl_py ${JOINTLIMITS_CONFORMANCE_PYTHON3})

# What the C++ runners share: the vectors' input, the results file, the
# checker's verdict (the core's runner here, the C++ client's in client/cpp).
add_library(jointlimits_vector_runner STATIC vector_file.cc)
target_include_directories(jointlimits_vector_runner
  PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jointlimits_vector_runner
  PUBLIC jointlimits_wire nlohmann_json::nlohmann_json)
target_compile_definitions(jointlimits_vector_runner PRIVATE
  JOINTLIMITS_PYTHON3="${_jl_py}"
  JOINTLIMITS_VECTOR_CHECK="${PROJECT_SOURCE_DIR}/tests/reference/vector_check.py")

# Every vector through core's C++ API, best SIMD target and forced scalar.
add_executable(jointlimits_vector_tests vector_test.cc)
target_link_libraries(jointlimits_vector_tests
  PRIVATE jointlimits_core jointlimits_vector_runner GTest::gtest_main)
target_compile_definitions(jointlimits_vector_tests
  PRIVATE JOINTLIMITS_VECTORS_DIR="${PROJECT_SOURCE_DIR}/tests/vectors")
gtest_discover_tests(jointlimits_vector_tests DISCOVERY_MODE PRE_TEST
                     PROPERTIES LABELS "conformance")

# The committed vectors are what the reference writes today: structure
# exactly, expected angles to within 1e-6 deg (another CPU's rounding; the
# reasoning is in make_vectors.py). The comparison's own tests follow.
add_test(NAME conformance.vectors_up_to_date
  COMMAND ${_jl_py} ${PROJECT_SOURCE_DIR}/tests/reference/make_vectors.py --check)
set_tests_properties(conformance.vectors_up_to_date PROPERTIES
  LABELS "conformance" TIMEOUT 600 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;JOINTLIMITS_METRICS_LISTEN=off")
add_test(NAME conformance.vectors_check_selftest
  COMMAND ${_jl_py} -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/reference/test_make_vectors.py)
set_tests_properties(conformance.vectors_check_selftest PROPERTIES
  LABELS "conformance" TIMEOUT 300 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;JOINTLIMITS_METRICS_LISTEN=off")

# The checker's own tests: the reference's answers conform, broken ones fail.
add_test(NAME conformance.vector_check_selftest
  COMMAND ${_jl_py} -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/reference/test_vector_check.py)
set_tests_properties(conformance.vector_check_selftest PROPERTIES
  LABELS "conformance" TIMEOUT 300 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# The reference's own hand-computed checks.
add_test(NAME conformance.reference_selftest
  COMMAND ${_jl_py} -m pytest -q -p no:cacheprovider
          ${PROJECT_SOURCE_DIR}/tests/reference/test_jlref.py)
set_tests_properties(conformance.reference_selftest PROPERTIES
  LABELS "conformance" TIMEOUT 300 ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;JOINTLIMITS_METRICS_LISTEN=off")

# The Python client: `pip install ./client/python` into a venv in the build
# dir, then its pytest suite against a real server (every vector, CRUD and
# error codes).
if(EXISTS ${PROJECT_SOURCE_DIR}/client/python/pyproject.toml)
  add_test(NAME client.python
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.sh
            ${_jl_py} ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/python-client
            $<TARGET_FILE:jointlimits-server>)
  set_tests_properties(client.python PROPERTIES
    LABELS "client;integration" TIMEOUT 900 RUN_SERIAL FALSE)
endif()
