# hapticsim_cutting: continuous cutting by face subdivision (Figs. 18A-19H) on the half-spring mesh,
# the cut decision and force reduction of [0112]. Static library; tests and benchmarks below.
add_library(hapticsim_cutting STATIC
  src/error.cpp
  src/decision.cpp
  src/local_remesh.cpp
  src/session.cpp
  src/path_distance.cpp
)
target_include_directories(hapticsim_cutting PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hapticsim_cutting PUBLIC hapticsim_mesh hapticsim_core PRIVATE hapticsim_warnings)

hapticsim_add_component(tests)
hapticsim_add_component(stress)
if(HAPTICSIM_BENCHMARKS)
  hapticsim_add_component(bench)
endif()
