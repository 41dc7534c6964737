// The host's one mesh (host/mesh's half-spring Mesh, Fig. 9A) seen by the contact code: the flat
// SpringMesh state the region patches read and write, with node, face and edge ids equal to the
// Mesh's (edge e = half-springs 2e and 2e + 1), so the adjacency ContactWorld and ContactSearch take
// from the Mesh (FaceAdjacency(const mesh::Mesh&), node_edges) indexes the same arrays, and the
// physics engine's from_mesh() SpringSystem numbers nodes and springs the same way.
#pragma once

#include <cstddef>
#include <span>

#include "hapticsim/contact/spring_mesh.hpp"
#include "hapticsim/mesh/mesh.hpp"
#include "hapticsim/mesh/scene.hpp"

namespace hapticsim::contact {

// Copies positions, homes, masses, the per-node home springs ([0044]) and the edge springs ([0041]:
// ks, kd, rest length); `friction` is the Coulomb coefficient of every face ([0130], 0: none).
// O(N + E + F). The result passes validate_spring_mesh for any Mesh that passed host/mesh validation.
SpringMesh spring_mesh_from(const mesh::Mesh& m, double friction = 0);

// A body of the scene ([0130]: objects joined by mesh-connecting springs) as one SpringMesh that only
// objects[0]'s surface can be touched on: objects[k]'s node i at the sum of the node counts of
// objects[0..k) plus i (physics::body_spring_system numbers them alike), every object's edge springs and the
// connectors among them as springs, and objects[0]'s triangles and friction only (its face ids unchanged).
// Its edges are no longer one Mesh's: build ContactWorld without the topology. O(the body's size).
SpringMesh spring_mesh_of_body(const mesh::Scene& scene, std::span<const std::size_t> objects);

// Copies the current positions of `from` into the Mesh (after contact and propagation moved them).
void copy_positions(const SpringMesh& from, mesh::Mesh& to);

}  // namespace hapticsim::contact
