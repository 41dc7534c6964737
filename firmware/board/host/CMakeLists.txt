# The host "board": the firmware application layer built natively, with its GoogleTest tests (unit tests under
# the sanitizers), and hapticsim-board-native, the firmware application as a board on the virtual CAN bus.
if(NOT TARGET hapticsim_fw_app)
  add_subdirectory(${PROJECT_SOURCE_DIR}/firmware/app ${CMAKE_BINARY_DIR}/firmware/app)
endif()

# The native board needs the bus glue (protocol/) and the socketcand client (host/transport, configured after
# firmware/: the target is named here and resolved when the build is generated).
hapticsim_component_wanted(host/transport _hapticsim_have_transport)
if(TARGET hapticsim_protocol AND _hapticsim_have_transport)
  # heap_guard.cpp replaces the global operator new, so each executable links it as an object of its own.
  add_library(hapticsim_board_native STATIC
    native_board.cpp
    native_options.cpp
    sensor_server.cpp
  )
  target_include_directories(hapticsim_board_native PUBLIC ${PROJECT_SOURCE_DIR}/firmware/board)
  target_link_libraries(hapticsim_board_native PUBLIC hapticsim_fw_app hapticsim_transport PRIVATE hapticsim_warnings)

  add_executable(hapticsim-board-native main.cpp heap_guard.cpp)
  target_link_libraries(hapticsim-board-native PRIVATE hapticsim_board_native hapticsim_warnings)

  add_executable(hapticsim_board_native_tests tests/test_native_board.cpp heap_guard.cpp)
  target_link_libraries(hapticsim_board_native_tests PRIVATE hapticsim_board_native hapticsim_warnings GTest::gtest_main)
  gtest_discover_tests(hapticsim_board_native_tests DISCOVERY_TIMEOUT 60)
endif()
