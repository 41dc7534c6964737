add_executable(hapticsim_contact_tests
  test_broad_phase.cpp
  test_contact_world.cpp
  test_mesh_adapter.cpp
  test_patch_region.cpp
  test_physics_bridge.cpp
  test_reference.cpp
)
target_link_libraries(hapticsim_contact_tests PRIVATE hapticsim_contact hapticsim_warnings GTest::gtest_main)
# kUp is file-local in test_contact_world.cpp, test_physics_bridge.cpp and test_reference.cpp: three groups.
hapticsim_test_build(hapticsim_contact_tests
  GROUP test_contact_world.cpp test_broad_phase.cpp
  GROUP test_physics_bridge.cpp test_mesh_adapter.cpp test_patch_region.cpp
  GROUP test_reference.cpp)
# COST: ctest -j starts these first. Under the sanitizers FullMeshReference.SlidingAcrossManyFacesKeepsTheForceContinuous
# alone runs about two minutes; started late (ctest's default order) it ran alone at the end of the host-debug ctest.
gtest_discover_tests(hapticsim_contact_tests DISCOVERY_TIMEOUT 60 PROPERTIES COST 100)

# The reference CLI end to end on a shipped scene (the emulator's force benchmark calls it so).
# (A small object: the reference solves the whole mesh per sample, slow under sanitizers. data/press.csv
# is the same on host/scenes/grid.toml, run by hand.)
add_test(NAME contact_reference_cli_scene
         COMMAND hapticsim-contact-reference --scene ${PROJECT_SOURCE_DIR}/host/scenes/tetrahedron.toml --object core
                 --trajectory ${CMAKE_CURRENT_SOURCE_DIR}/data/press_sphere.csv --technique push_face)
# Rows in contact with a positive normal force (fz > 0, in_contact 1).
set_tests_properties(contact_reference_cli_scene PROPERTIES PASS_REGULAR_EXPRESSION "\n0\\.01[0-9]*,[-0-9.e]+,[-0-9.e]+,[0-9.e-]+,1,[0-9]+")
add_test(NAME contact_reference_cli_patch
         COMMAND hapticsim-contact-reference --patch ${CMAKE_CURRENT_SOURCE_DIR}/data/patch.json
                 --trajectory ${CMAKE_CURRENT_SOURCE_DIR}/data/press_patch.csv --technique sticky_node)
set_tests_properties(contact_reference_cli_patch PROPERTIES PASS_REGULAR_EXPRESSION ",1,[0-9]+,[-0-9.e]+,[-0-9.e]+,[-0-9.e]+,[-0-9.e]+\n")
add_test(NAME contact_reference_cli_bad_input
         COMMAND hapticsim-contact-reference --patch ${CMAKE_CURRENT_SOURCE_DIR}/data/bad_patch.json
                 --trajectory ${CMAKE_CURRENT_SOURCE_DIR}/data/press_patch.csv)
set_tests_properties(contact_reference_cli_bad_input PROPERTIES
                     PASS_REGULAR_EXPRESSION "bad_patch.json:[0-9]+: faces\\[1\\] = an array of 3: expected node indices in \\[0, 4\\)")
