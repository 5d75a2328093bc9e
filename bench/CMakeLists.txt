# jointlimits-bench: the core's figures (Google Benchmark; not a timed test).
add_executable(jointlimits-bench kernel_bench.cc)
target_link_libraries(jointlimits-bench PRIVATE jointlimits_core jointlimits_reference
                                                benchmark::benchmark)
add_subdirectory(load)

# jointlimits-kernel-icount: the kernel under callgrind (bench/kernel_icount.sh).
add_executable(jointlimits-kernel-icount kernel_icount.cc)
target_link_libraries(jointlimits-kernel-icount PRIVATE jointlimits_core)
