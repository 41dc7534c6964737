# Benchmarks (never run by ctest): build/<preset>/host/mesh/bench/hapticsim-mesh-bench
add_executable(hapticsim-mesh-bench bench_mesh.cpp)
target_link_libraries(hapticsim-mesh-bench PRIVATE hapticsim_mesh hapticsim_cli hapticsim_warnings)
