# Tests of the portable firmware core, built natively (float and double instantiations).
add_executable(firmware_core_tests
  test_spring_force.cpp
)
target_link_libraries(firmware_core_tests PRIVATE hapticsim_core hapticsim_warnings GTest::gtest_main)
gtest_discover_tests(firmware_core_tests DISCOVERY_TIMEOUT 60)
