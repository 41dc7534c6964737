# The cutting stress target: random strokes with the invariants checked after every transition. ctest runs a
# small count; `hapticsim-cut-stress` alone runs the full one.
add_executable(hapticsim-cut-stress cut_stress.cpp)
target_link_libraries(hapticsim-cut-stress PRIVATE hapticsim_cutting hapticsim_mesh hapticsim_cli hapticsim_warnings)
add_test(NAME CutStress.RandomStrokesOnEverySurface COMMAND hapticsim-cut-stress --strokes 500 --seed 7)
