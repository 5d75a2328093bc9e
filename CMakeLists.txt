cmake_minimum_required(VERSION 3.25)
project(jointlimits VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(JOINTLIMITS_BUILD_TESTS "Build the tests" ON)
option(JOINTLIMITS_BUILD_BENCH "Build the benchmarks" ON)
option(JOINTLIMITS_BUILD_FUZZ "Build libFuzzer targets (clang only)" OFF)

# Every dependency comes from Debian's packages (scripts/install-deps.sh).
find_package(absl CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(hwy CONFIG REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

if(JOINTLIMITS_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  enable_testing()
endif()

add_subdirectory(core)
add_subdirectory(motion)
add_subdirectory(fit)
add_subdirectory(proto)
add_subdirectory(wire)
add_subdirectory(server)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/client/CMakeLists.txt)
  add_subdirectory(client)
endif()
if(JOINTLIMITS_BUILD_TESTS)
  add_subdirectory(tests)
endif()
# Under the fuzz preset the libFuzzer binaries; in every other build with
# tests the fuzz targets' sources as a compile-only library
# (fuzz/CMakeLists.txt), which clang-tidy checks. The image's build has
# neither (docker/Dockerfile copies only what the image ships, no fuzz/).
if(JOINTLIMITS_BUILD_FUZZ OR JOINTLIMITS_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()
if(JOINTLIMITS_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(bench)
endif()
