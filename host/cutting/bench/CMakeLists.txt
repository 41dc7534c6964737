# Benchmark harness (prints a table with its baselines); never run by ctest.
add_executable(hapticsim_cutting_bench bench_cutting.cpp)
target_link_libraries(hapticsim_cutting_bench PRIVATE hapticsim_cutting hapticsim_mesh hapticsim_warnings)
