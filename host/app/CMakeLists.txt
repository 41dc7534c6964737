# hapticsim: the host simulator application and its library.
add_library(hapticsim_app STATIC
  src/options.cpp
  src/capabilities.cpp
  src/bus_time.cpp
  src/board_link.cpp
  src/mesh_physics.cpp
  src/scene_contact.cpp
  src/patch_builder.cpp
  src/patch_manager.cpp
  src/cut_driver.cpp
  src/force_error_meter.cpp
  src/state_feed.cpp
  src/host_session.cpp
  src/run_summary.cpp
)
target_include_directories(hapticsim_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticsim_app
  PUBLIC hapticsim_mesh hapticsim_physics hapticsim_contact hapticsim_cutting hapticsim_transport hapticsim_protocol hapticsim_dds hapticsim_core
  PRIVATE hapticsim_warnings)

add_executable(hapticsim apps/main.cpp)
target_link_libraries(hapticsim PRIVATE hapticsim_app hapticsim_warnings)

add_executable(hapticsim_app_tests
  tests/test_options.cpp
  tests/test_capabilities.cpp
  tests/test_patch_builder.cpp
  tests/test_scene_contact.cpp
  tests/test_host_session.cpp
  tests/test_run_summary.cpp
  tests/test_mesh_physics.cpp
  tests/test_incremental_cut.cpp
  tests/test_board_link.cpp
  tests/test_run_stats.cpp
  tests/test_closed_organ.cpp
)
target_link_libraries(hapticsim_app_tests PRIVATE hapticsim_app hapticsim_warnings GTest::gtest_main)
hapticsim_test_build(hapticsim_app_tests OWN_PCH
  GROUP tests/test_options.cpp tests/test_capabilities.cpp tests/test_patch_builder.cpp
  GROUP tests/test_scene_contact.cpp tests/test_host_session.cpp tests/test_run_summary.cpp tests/test_mesh_physics.cpp
  tests/test_board_link.cpp tests/test_run_stats.cpp
  GROUP tests/test_incremental_cut.cpp
  GROUP tests/test_closed_organ.cpp)
gtest_discover_tests(hapticsim_app_tests DISCOVERY_TIMEOUT 60)

# Benchmarks are never run by ctest (project rule); a tiny harness that prints a table.
if(HAPTICSIM_BENCHMARKS)
  add_executable(hapticsim-app-bench bench/bench_host_step.cpp)
  target_link_libraries(hapticsim-app-bench PRIVATE hapticsim_app hapticsim_cli hapticsim_warnings)
  add_executable(hapticsim-cut-transition-bench bench/bench_cut_transition.cpp)
  target_link_libraries(hapticsim-cut-transition-bench PRIVATE hapticsim_app hapticsim_cli hapticsim_warnings)
endif()
