# Firmware: the portable core (core/), the boards (board/<target>/) and the core's tests on the host build.
add_subdirectory(core)
if(HAPTICSIM_TARGET STREQUAL "host")
  hapticsim_add_component(tests)
  hapticsim_add_component(board/host)
else()
  hapticsim_add_component(board/${HAPTICSIM_TARGET})
endif()
