add_executable(hapticsim_physics_tests
  test_spring_system.cpp
  test_forces.cpp
  test_integrators.cpp
  test_propagation.cpp
  test_reference_solver.cpp
  test_stability.cpp
  test_extremes.cpp
)
if(TARGET hapticsim_mesh)
  target_sources(hapticsim_physics_tests PRIVATE test_mesh_adapter.cpp test_scene_stability.cpp test_rest_state.cpp)
  add_dependencies(hapticsim_physics_tests hapticsim-scene-info)
  target_compile_definitions(hapticsim_physics_tests PRIVATE
    HAPTICSIM_SCENES_DIR="${PROJECT_SOURCE_DIR}/host/scenes"
    HAPTICSIM_PHYSICS_TEST_SCENES="${CMAKE_CURRENT_SOURCE_DIR}/scenes"
    HAPTICSIM_SCENE_INFO="$<TARGET_FILE:hapticsim-scene-info>")
endif()
target_link_libraries(hapticsim_physics_tests PRIVATE hapticsim_physics hapticsim_warnings GTest::gtest_main)
hapticsim_test_build(hapticsim_physics_tests
  GROUP test_spring_system.cpp test_forces.cpp test_integrators.cpp test_propagation.cpp test_stability.cpp
  GROUP test_reference_solver.cpp test_extremes.cpp test_mesh_adapter.cpp test_rest_state.cpp
  SEPARATE test_scene_stability.cpp)
# COST: ctest -j starts these early (several take 10-30 s under the sanitizers), after host/contact's.
gtest_discover_tests(hapticsim_physics_tests DISCOVERY_TIMEOUT 60 PROPERTIES COST 50)
