# The virtual CAN bus: timing/arbitration/fault model (hapticsim_vbus) and the socketcand server (hapticsim-vbus).
add_library(hapticsim_vbus STATIC
  src/frame_timing.cpp
  src/bus_channel.cpp
  src/control.cpp
  src/server.cpp
)
target_include_directories(hapticsim_vbus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticsim_vbus PUBLIC hapticsim_transport hapticsim_protocol PRIVATE hapticsim_warnings)

add_executable(hapticsim-vbus src/main.cpp)
target_link_libraries(hapticsim-vbus PRIVATE hapticsim_vbus hapticsim_cli hapticsim_warnings)

# A C++ node the Python tests talk to (python-can <-> C++ transport).
add_executable(hapticsim-vbus-echo tools/echo_node.cpp)
target_link_libraries(hapticsim-vbus-echo PRIVATE hapticsim_transport hapticsim_cli hapticsim_warnings)

add_executable(hapticsim_vbus_tests
  tests/test_frame_timing.cpp
  tests/test_bus_channel.cpp
  tests/test_control.cpp
  tests/test_server.cpp
)
target_link_libraries(hapticsim_vbus_tests PRIVATE hapticsim_vbus hapticsim_warnings GTest::gtest_main)
# test_bus_channel.cpp has a file-local frame() like test_frame_timing.cpp's; test_control.cpp's fixture is in an
# anonymous namespace (SEPARATE, see cmake/HapticsimBuildSpeed.cmake).
hapticsim_test_build(hapticsim_vbus_tests
  GROUP tests/test_bus_channel.cpp tests/test_server.cpp
  SEPARATE tests/test_frame_timing.cpp tests/test_control.cpp)
gtest_discover_tests(hapticsim_vbus_tests DISCOVERY_TIMEOUT 60)

if(HAPTICSIM_BENCHMARKS)
  add_executable(hapticsim_vbus_bench bench/bench_latency.cpp)
  target_link_libraries(hapticsim_vbus_bench PRIVATE hapticsim_vbus hapticsim_cli hapticsim_warnings)
endif()
