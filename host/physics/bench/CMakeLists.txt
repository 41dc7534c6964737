# A small self-timed harness (not Google Benchmark): each table carries its baseline measured in the
# same run and reports ratios. Never run from ctest.
add_executable(hapticsim_physics_bench bench_physics.cpp)
target_link_libraries(hapticsim_physics_bench PRIVATE hapticsim_physics hapticsim_warnings)
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(hapticsim_physics_bench SYSTEM PRIVATE ${_eigen_inc})
