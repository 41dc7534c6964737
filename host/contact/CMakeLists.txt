# hapticsim_contact: the host-side contact search of method 500 (uniform-grid broad phase, watertight
# line-triangle test, block 540 face tracking on the whole mesh), the host's use of the core
# techniques on region patches, the adapter from host/mesh's half-spring Mesh (the host's one mesh),
# the bridge to host/physics (method 300 beyond the patch) and the converged full-mesh reference.
if(NOT TARGET hapticsim_core)
  message(FATAL_ERROR "host/contact needs the firmware core: add firmware to HAPTICSIM_COMPONENTS")
endif()
if(NOT TARGET hapticsim_mesh OR NOT TARGET hapticsim_physics)
  message(FATAL_ERROR "host/contact works on host/mesh's Mesh and propagates through host/physics: add host/mesh "
                      "and host/physics to HAPTICSIM_COMPONENTS (e.g. \"firmware;host/mesh;host/physics;host/contact\")")
endif()

add_library(hapticsim_contact STATIC
  src/surface.cpp
  src/node_lists.cpp
  src/face_adjacency.cpp
  src/uniform_grid.cpp
  src/contact_search.cpp
  src/patch_region.cpp
  src/spring_mesh.cpp
  src/mesh_adapter.cpp
  src/contact_world.cpp
  src/physics_bridge.cpp
  src/full_mesh_reference.cpp
  src/json_patch.cpp
  src/trajectory.cpp
)
target_include_directories(hapticsim_contact PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticsim_contact PUBLIC hapticsim_core hapticsim_mesh hapticsim_physics PRIVATE hapticsim_warnings)

add_executable(hapticsim-contact-reference apps/contact_reference.cpp)
target_link_libraries(hapticsim-contact-reference PRIVATE hapticsim_contact hapticsim_cli hapticsim_warnings)

hapticsim_add_component(tests)
if(HAPTICSIM_BENCHMARKS)
  hapticsim_add_component(bench)
endif()
