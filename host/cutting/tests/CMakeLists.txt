add_executable(hapticsim_cutting_tests
  test_decision.cpp
  test_local_remesh.cpp
  test_figures.cpp
  test_property.cpp
  test_robustness.cpp
  test_opening.cpp
  test_home_surface.cpp
  test_path_distance.cpp
)
target_link_libraries(hapticsim_cutting_tests PRIVATE hapticsim_cutting hapticsim_mesh hapticsim_warnings GTest::gtest_main)
target_include_directories(hapticsim_cutting_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../stress)
# The cut opening under method 300 itself needs host/physics (present when it is part of the build).
if(TARGET hapticsim_physics)
  target_sources(hapticsim_cutting_tests PRIVATE test_opening_propagation.cpp)
  target_link_libraries(hapticsim_cutting_tests PRIVATE hapticsim_physics)
endif()
hapticsim_test_build(hapticsim_cutting_tests
  GROUP test_decision.cpp test_local_remesh.cpp test_figures.cpp test_opening.cpp test_home_surface.cpp test_path_distance.cpp
  GROUP test_property.cpp test_robustness.cpp test_opening_propagation.cpp)
gtest_discover_tests(hapticsim_cutting_tests DISCOVERY_TIMEOUT 60)
