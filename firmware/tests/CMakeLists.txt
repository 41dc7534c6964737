# Tests of the portable firmware core, built natively (float and double instantiations).
add_executable(firmware_core_tests
  test_spring_force.cpp
  test_line_triangle.cpp
  test_motion_box.cpp
  test_patch.cpp
  test_relaxation.cpp
  test_contact_technique.cpp
  test_haptic_force.cpp
  test_face_tracking.cpp
  test_patch_store.cpp
  test_lean_step.cpp
  test_method600_lean.cpp
  test_mat3.cpp
  test_closest_point.cpp
)
target_link_libraries(firmware_core_tests PRIVATE hapticsim_core hapticsim_warnings GTest::gtest_main)
# test_line_triangle.cpp and test_patch_store.cpp both have a file-local grid(): different groups.
hapticsim_test_build(firmware_core_tests
  GROUP test_contact_technique.cpp test_patch.cpp test_spring_force.cpp test_motion_box.cpp
  GROUP test_lean_step.cpp test_patch_store.cpp test_relaxation.cpp test_method600_lean.cpp
  GROUP test_face_tracking.cpp test_haptic_force.cpp test_line_triangle.cpp test_mat3.cpp test_closest_point.cpp)
gtest_discover_tests(firmware_core_tests DISCOVERY_TIMEOUT 60)

# Every core header must compile for the Cortex-M4F with the firmware flags (no exceptions, no RTTI,
# warnings as errors). Checked on every host build when the cross compiler is installed.
find_program(HAPTICSIM_ARM_CXX arm-none-eabi-g++)
if(HAPTICSIM_ARM_CXX)
  add_test(NAME firmware_core_cross_compile
    COMMAND ${HAPTICSIM_ARM_CXX} -std=c++20 -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -mthumb
      -fno-exceptions -fno-rtti -fno-math-errno -O2 -Wall -Wextra -Wpedantic -Wshadow -Wconversion
      -Wno-sign-conversion -Wdouble-promotion -Wold-style-cast -Wcast-align -Wnull-dereference -Werror
      -I${PROJECT_SOURCE_DIR}/firmware -c ${CMAKE_CURRENT_SOURCE_DIR}/core_cross_tu.cpp
      -o ${CMAKE_CURRENT_BINARY_DIR}/core_cross_tu.o)
endif()
