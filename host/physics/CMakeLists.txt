# hapticsim_physics: the deformation engine (force laws, integrators, method 300 propagation, the
# Newton reference solver, stability checks), its tests, benchmarks and the report driver.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(hapticsim_physics STATIC
  src/spring_system.cpp
  src/grid_meshes.cpp
  src/forces.cpp
  src/integrator.cpp
  src/sparse_stiffness.cpp
  src/implicit_euler.cpp
  src/propagation.cpp
  src/reference_solver.cpp
  src/stability.cpp
  src/poke_metrics.cpp
)
target_include_directories(hapticsim_physics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Eigen stays an implementation detail of src/ (the public headers do not include it), and comes in
# as a SYSTEM include so its warnings do not fail the build.
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(hapticsim_physics SYSTEM PRIVATE ${_eigen_inc})
target_link_libraries(hapticsim_physics PUBLIC hapticsim_core PRIVATE hapticsim_warnings)
target_compile_features(hapticsim_physics PUBLIC cxx_std_20)
# GCC 12 reports a null dereference inside Eigen's sparse storage after inlining at -O3 (the SYSTEM
# include does not silence middle-end warnings); it is Eigen's code, not ours.
set_source_files_properties(src/implicit_euler.cpp src/reference_solver.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

# The adapter from the mesh library, when host/mesh is in the build (it is added before physics).
if(TARGET hapticsim_mesh)
  target_sources(hapticsim_physics PRIVATE src/mesh_adapter.cpp)
  target_link_libraries(hapticsim_physics PUBLIC hapticsim_mesh)
  # The scene checker of host/mesh: load, validate and describe a scene, and the stability decision
  # the host applies (tools/run-demo runs it). Its binary stays where host/mesh's targets are.
  get_target_property(_mesh_src hapticsim_mesh SOURCE_DIR)
  get_target_property(_mesh_bin hapticsim_mesh BINARY_DIR)
  add_executable(hapticsim-scene-info ${_mesh_src}/apps/scene_info.cpp)
  target_link_libraries(hapticsim-scene-info PRIVATE hapticsim_physics hapticsim_cli hapticsim_mesh hapticsim_warnings)
  set_target_properties(hapticsim-scene-info PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${_mesh_bin})
  # The bound against the measured divergence step on scenes, with the old per-node sum bound (not run by ctest).
  add_executable(hapticsim-stability-table apps/stability_table.cpp)
  target_link_libraries(hapticsim-stability-table PRIVATE hapticsim_physics hapticsim_cli hapticsim_mesh hapticsim_warnings)
  # A scene run offline with pinned and prescribed nodes, against its converged static equilibrium.
  add_executable(hapticsim-solve apps/solve.cpp)
  target_link_libraries(hapticsim-solve PRIVATE hapticsim_physics hapticsim_cli hapticsim_mesh hapticsim_warnings)
endif()

add_executable(hapticsim-physics-report apps/physics_report.cpp)
target_link_libraries(hapticsim-physics-report PRIVATE hapticsim_physics hapticsim_cli hapticsim_warnings)

add_subdirectory(tests)
if(HAPTICSIM_BENCHMARKS)
  add_subdirectory(bench)
endif()
