# The paper's lookup table as written (the baseline of the kernel's figures):
# a benchmark's library, not the product's.
add_library(jointlimits_paper_table STATIC paper_table.cc)
target_link_libraries(jointlimits_paper_table PUBLIC jointlimits_core)

# Real motion for the kernel's figures: the data/mocap clips (jointlimits_motion)
# with a limit set fitted to them (jointlimits_fit).
add_library(jointlimits_motion_workload STATIC motion_workload.cc)
target_link_libraries(jointlimits_motion_workload
  PUBLIC jointlimits_core absl::statusor PRIVATE jointlimits_fit jointlimits_motion)
target_compile_definitions(jointlimits_motion_workload
  PUBLIC JOINTLIMITS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The speed rule's workload: a real 30-joint clip with speed limits fitted to
# the other clips of its subject (clip30.h).
add_library(jointlimits_clip30 STATIC clip30.cc)
target_link_libraries(jointlimits_clip30
  PUBLIC jointlimits_core PRIVATE jointlimits_fit jointlimits_motion)
target_compile_definitions(jointlimits_clip30 PRIVATE
  JOINTLIMITS_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# jointlimits-bench: the core's figures (Google Benchmark; not a timed test).
# speed_bench.cc: the speed rule on a real clip (with limits fitted to it).
add_executable(jointlimits-bench kernel_bench.cc speed_bench.cc)
target_link_libraries(jointlimits-bench PRIVATE jointlimits_core jointlimits_reference
                                                jointlimits_paper_table
                                                jointlimits_motion_workload jointlimits_clip30
                                                benchmark::benchmark)
add_subdirectory(load)

# jointlimits-speed-icount: the speed rule under callgrind (bench/speed_icount.sh).
add_executable(jointlimits-speed-icount speed_icount.cc)
target_link_libraries(jointlimits-speed-icount PRIVATE jointlimits_clip30)

# jointlimits-kernel-icount: the kernel under callgrind (bench/kernel_icount.sh).
add_executable(jointlimits-kernel-icount kernel_icount.cc)
target_link_libraries(jointlimits-kernel-icount PRIVATE jointlimits_core
                                                        jointlimits_motion_workload)

# jointlimits-client-fps: frames/s through the C++ client library, compared
# with the Python client's on the same scenario (bench/clients/compare.py,
# `make bench-clients`).
add_executable(jointlimits-client-fps clients/client_fps.cc)
target_link_libraries(jointlimits-client-fps PRIVATE jointlimits_client CLI11::CLI11)

# jointlimits-bench-import: the BVH reader on a synthetic 10,000-frame clip of
# 100 joints (and any clips given), against reading the file and parsing its
# numbers in the same run (make bench-import).
add_executable(jointlimits-bench-import motion_import_bench.cc)
target_link_libraries(jointlimits-bench-import PRIVATE jointlimits_motion
                                                       absl::strings absl::str_format)
