// The invariants checker: everything the rest of the code assumes about a Mesh. build_mesh() output
// satisfies it; topology edits (edit.hpp, the cutting code) must keep it, and their tests run it.
#pragma once

#include <vector>

#include "hapticsim/mesh/issue.hpp"
#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::mesh {

// Checks, reporting kBrokenInvariant issues (at most kMaxIssues):
//  - array sizes agree (node, edge, half-spring = 2 * edge, face arrays);
//  - every id stored is in range or kNone where allowed;
//  - next/prev are inverse; a half-spring and its next share the node between them
//    (origin(next(h)) == terminal(h)); the two halves of an edge have distinct end nodes;
//  - each face's loop is exactly its three half-springs, all with left face f, matching face_nodes,
//    starting at face_spring[f]; each half-spring with a face is in that face's loop;
//  - boundary half-springs (no face) have a face on their return spring, and run in loops;
//  - node_spring[v] leaves v; a node with an outgoing boundary half-spring stores it there; the
//    rotation from node_spring visits every half-spring leaving v exactly once (single fan);
//  - no two edges join the same pair of nodes;
//  - node arrays: finite positions/homes/velocities, mass > 0, home_ks/kd >= 0; edges: finite
//    rest length >= 0, ks > 0, kd >= 0.
// O(N + H) time, O(N + H) memory.
[[nodiscard]] std::vector<Issue> check_invariants(const Mesh& m);

}  // namespace hapticsim::mesh
