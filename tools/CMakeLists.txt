# Command-line tools over the libraries.
add_executable(lfslam-sim lfslam_sim.cpp)
target_link_libraries(lfslam-sim PRIVATE lfslam_sim lfslam_dataset)

# Benchmarks: programs that print figures (see docs/benchmarks.md); not tests.
add_executable(bench_simulator bench/bench_simulator.cpp)
target_link_libraries(bench_simulator PRIVATE lfslam_sim)
