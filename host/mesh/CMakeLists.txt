# hapticsim_mesh: the half-spring mesh of Fig. 9A, its validation, level-n rings, OBJ I/O, procedural
# generators and the TOML scene loader. Static library; others build on its public headers.
if(NOT TARGET hapticsim_core)
  message(FATAL_ERROR "host/mesh needs the firmware core: add firmware/core to HAPTICSIM_COMPONENTS")
endif()
find_package(tomlplusplus REQUIRED)
find_package(tinyobjloader REQUIRED)

add_library(hapticsim_mesh STATIC
  src/issue.cpp
  src/mesh.cpp
  src/build.cpp
  src/invariants.cpp
  src/rings.cpp
  src/edit.cpp
  src/stats.cpp
  src/generators.cpp
  src/obj_io.cpp
  src/scene.cpp
  src/physical.cpp
  src/quality.cpp
)
target_include_directories(hapticsim_mesh PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticsim_mesh
  PUBLIC hapticsim_core
  PRIVATE hapticsim_warnings tomlplusplus::tomlplusplus tinyobjloader::tinyobjloader_double)
# Third-party headers come in as SYSTEM so their warnings don't fail -Werror.
get_target_property(_toml_inc tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
get_target_property(_tobj_inc tinyobjloader::tinyobjloader_double INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(hapticsim_mesh SYSTEM PRIVATE ${_toml_inc} ${_tobj_inc})

# hapticsim-scene-info (apps/scene_info.cpp) prints the engine's stability decision, so host/physics
# builds it (into this directory) when both are in the build.

hapticsim_add_component(tests)
if(HAPTICSIM_BENCHMARKS)
  hapticsim_add_component(bench)
endif()
