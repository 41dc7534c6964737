# hapticsim_contact: the host-side contact search of method 500 (uniform-grid broad phase, watertight
# line-triangle test, block 540 face tracking on the whole mesh) and the host's use of the core
# techniques on region patches, with a propagate callback as the seam to host/physics.
if(NOT TARGET hapticsim_core)
  message(FATAL_ERROR "host/contact needs the firmware core: add firmware to HAPTICSIM_COMPONENTS")
endif()

add_library(hapticsim_contact STATIC
  src/surface.cpp
  src/face_adjacency.cpp
  src/uniform_grid.cpp
  src/contact_search.cpp
  src/spring_mesh.cpp
  src/contact_world.cpp
)
target_include_directories(hapticsim_contact PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticsim_contact PUBLIC hapticsim_core PRIVATE hapticsim_warnings)

hapticsim_add_component(tests)
if(HAPTICSIM_BENCHMARKS)
  hapticsim_add_component(bench)
endif()
