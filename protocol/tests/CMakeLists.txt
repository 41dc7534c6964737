find_package(tomlplusplus REQUIRED)

add_executable(protocol_tests
  test_wire.cpp
  test_codec.cpp
  test_transport.cpp
  test_reassembler.cpp
  test_node_stream.cpp
  test_vectors.cpp
  test_frame_timing.cpp
)
target_link_libraries(protocol_tests PRIVATE hapticsim_protocol hapticsim_warnings GTest::gtest_main)
# toml++ is third-party: SYSTEM so its warnings do not fail our -Werror build.
get_target_property(_toml_inc tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
if(_toml_inc)
  target_include_directories(protocol_tests SYSTEM PRIVATE ${_toml_inc})
endif()
target_compile_definitions(protocol_tests PRIVATE
  HAPTICSIM_PROTOCOL_VECTORS="${PROJECT_SOURCE_DIR}/protocol/vectors/vectors.toml")
# Two unity groups: test_reassembler.cpp and test_transport.cpp have file-local helpers of the same name.
hapticsim_test_build(protocol_tests GROUP test_codec.cpp test_transport.cpp test_node_stream.cpp test_frame_timing.cpp
                                    GROUP test_vectors.cpp test_reassembler.cpp test_wire.cpp)
gtest_discover_tests(protocol_tests DISCOVERY_TIMEOUT 60)

# The codec must build for the actuator board: compile every header for the Cortex-M4F with the firmware flags
# (no exceptions, no RTTI) and warnings as errors. A test, so it runs in every ctest of the host build.
find_program(HAPTICSIM_ARM_CXX arm-none-eabi-g++)
if(HAPTICSIM_ARM_CXX)
  add_test(NAME protocol_cortex_m4_compile
    COMMAND ${HAPTICSIM_ARM_CXX} -std=c++20 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb
            -fno-exceptions -fno-rtti -Os -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
            -Wdouble-promotion -Wold-style-cast -Wcast-align -Wnull-dereference -Wimplicit-fallthrough -Werror
            -I${CMAKE_CURRENT_SOURCE_DIR}/../include -c ${CMAKE_CURRENT_SOURCE_DIR}/cortex_m4_check.cpp
            -o ${CMAKE_CURRENT_BINARY_DIR}/cortex_m4_check.o)
endif()
