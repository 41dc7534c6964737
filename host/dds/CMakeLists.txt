# Cyclone DDS state publishing for viewers and recorders (issue: host application). Built only when the
# library is found; the host app links it only when a scene configures a viewer or recorder.
find_package(CycloneDDS 0.10 QUIET)
if(NOT CycloneDDS_FOUND)
  message(STATUS "Cyclone DDS not found: host/dds is left out")
  return()
endif()

idlc_generate(TARGET hapticsim_dds_types FILES ${PROJECT_SOURCE_DIR}/protocol/dds/hapticsim_topics.idl)

# The default loopback-only configuration is compiled in, so no process of the project can start DDS
# on another interface by accident.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/config/cyclonedds-loopback.xml HAPTICSIM_DDS_LOOPBACK_XML)
configure_file(src/default_config.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/hapticsim/dds/default_config.hpp @ONLY)

add_library(hapticsim_dds STATIC src/state_publisher.cpp)
target_include_directories(hapticsim_dds PUBLIC include PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(hapticsim_dds PUBLIC hapticsim_dds_types CycloneDDS::ddsc PRIVATE hapticsim_warnings)

add_executable(hapticsim-dds-publish apps/dds_publish.cpp)
target_link_libraries(hapticsim-dds-publish PRIVATE hapticsim_dds hapticsim_cli hapticsim_warnings)

add_executable(hapticsim_dds_tests tests/test_state_publisher.cpp)
target_link_libraries(hapticsim_dds_tests PRIVATE hapticsim_dds hapticsim_warnings GTest::gtest_main)
# One source: neither a unity group nor a precompiled header would save anything here.
gtest_discover_tests(hapticsim_dds_tests DISCOVERY_TIMEOUT 60)
