// The mesh of one simulated object: point-mass nodes, edge springs, triangular faces and the
// half-spring adjacency of the patent's Fig. 9A ([0075]-[0076]).
//
// Layout. Everything is a flat array indexed by a 32-bit id (structure of arrays), so the physics
// and contact loops walk contiguous memory and a cut can append elements without invalidating ids:
//   nodes        n : position, home, velocity, mass, home_ks, home_kd, node_spring      ([0043]-[0044])
//   edge springs e : rest_length, ks, kd                                                ([0041]-[0042])
//   half-springs h : origin, face, next, prev   (two per edge: h = 2e and h = 2e + 1)   ([0076])
//   faces        f : face_nodes (counter-clockwise), face_spring                        ([0034], [0046])
//
// The Fig. 9A subset stores per half-spring: initial node (origin), return spring, left face, next left
// and previous left spring. The return spring is not stored: the two halves of edge e are 2e and
// 2e + 1, so return_spring(h) == h ^ 1 (one xor instead of 4 bytes per half-spring). Everything
// else of Fig. 8A/8B (terminal node, right face, next/previous initial and terminal springs, the
// springs and faces around a node, the edge and node neighbours of a face of [0109]-[0110]) is
// derived below in O(1) or O(degree).
//
// Open boundaries. An edge with one face has a "boundary" half-spring whose face is kNone. Boundary
// half-springs are linked by next/prev into loops running along each hole (clockwise seen from the
// front side, i.e. the opposite way to the faces), so the rotation around a node, h -> prev(h)^1,
// visits every outgoing half-spring of boundary and interior nodes alike. A boundary node's
// node_spring is its (single) outgoing boundary half-spring, so the rotation starting there is the
// whole fan in counter-clockwise order. Meshes are 2-manifold with boundary: every edge has one or
// two faces and every node a single fan (validation rejects the rest).
//
// Springs: ks of an edge is the constant of the full edge spring of [0041]. [0067] allows giving
// each half-spring ks/2; physics that sums over both halves must halve it, physics that sums over
// edges uses it as is.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec3.hpp"

namespace hapticsim::mesh {

using Index = std::uint32_t;
using Vec3d = core::Vec3<double>;
inline constexpr Index kNone = 0xFFFFFFFFu;

struct Mesh {
  // --- nodes ([0043]-[0045]) ---
  std::vector<Vec3d> position;     // current position (m)
  std::vector<Vec3d> home;         // home position 204' (m)
  std::vector<Vec3d> velocity;     // m/s; integrators that prefer the previous position derive it
  std::vector<double> mass;        // kg, > 0
  std::vector<double> home_ks;     // per-node home spring constant (N/m), [0044]; filled from the material
  std::vector<double> home_kd;     // per-node home spring damping (N s/m)
  std::vector<Index> node_spring;  // one outgoing half-spring (the boundary one on a boundary); kNone if isolated

  // --- edge springs, e = h >> 1 ([0041]-[0042]) ---
  std::vector<double> rest_length;  // L_R = k_r * |home(Vi) - home(Vj)| (m)
  std::vector<double> ks;           // N/m (full edge spring)
  std::vector<double> kd;           // N s/m

  // --- half-springs (Fig. 9A subset 410) ---
  std::vector<Index> hs_origin;  // initial node 434B'
  std::vector<Index> hs_face;    // left face 434C'; kNone on a boundary half-spring
  std::vector<Index> hs_next;    // next left spring 434J
  std::vector<Index> hs_prev;    // previous left spring 434K

  // --- faces ([0034], [0046]) ---
  std::vector<std::array<Index, 3>> face_nodes;  // counter-clockwise seen from outside
  std::vector<Index> face_spring;                // the half-spring face_nodes[0] -> face_nodes[1]

  [[nodiscard]] std::size_t node_count() const { return position.size(); }
  [[nodiscard]] std::size_t edge_count() const { return rest_length.size(); }
  [[nodiscard]] std::size_t half_spring_count() const { return hs_origin.size(); }
  [[nodiscard]] std::size_t face_count() const { return face_nodes.size(); }
  // Heap bytes held by the arrays (capacity, not size): the benchmark's bytes per node.
  [[nodiscard]] std::size_t memory_bytes() const;
};

// ---- O(1) navigation of Fig. 8A/8B, derived from the Fig. 9A subset ----
// Preconditions for all: ids in range (checked only by check_invariants()).

// The return spring 434I: the other half of the same edge.
[[nodiscard]] constexpr Index return_spring(Index h) { return h ^ 1u; }
// The edge spring a half-spring belongs to, and the first half of an edge.
[[nodiscard]] constexpr Index edge_of(Index h) { return h >> 1; }
[[nodiscard]] constexpr Index half_of(Index e) { return e << 1; }

[[nodiscard]] inline Index terminal_node(const Mesh& m, Index h) { return m.hs_origin[h ^ 1u]; }
[[nodiscard]] inline Index right_face(const Mesh& m, Index h) { return m.hs_face[h ^ 1u]; }
[[nodiscard]] inline bool is_boundary_half(const Mesh& m, Index h) { return m.hs_face[h] == kNone; }
[[nodiscard]] inline bool is_boundary_edge(const Mesh& m, Index e) {
  return m.hs_face[2 * e] == kNone || m.hs_face[2 * e + 1] == kNone;
}
// Next outgoing half-spring of the same initial node, counter-clockwise (the "next initial spring").
[[nodiscard]] inline Index next_around_node(const Mesh& m, Index h) { return m.hs_prev[h] ^ 1u; }
// Previous outgoing half-spring of the same initial node (clockwise).
[[nodiscard]] inline Index prev_around_node(const Mesh& m, Index h) { return m.hs_next[h ^ 1u]; }
[[nodiscard]] inline bool is_boundary_node(const Mesh& m, Index v) {
  return m.node_spring[v] != kNone && m.hs_face[m.node_spring[v]] == kNone;
}

// Calls fn(h) for every outgoing half-spring of node v, counter-clockwise, starting at node_spring[v]
// (for a boundary node: the boundary half-spring first). O(degree). Isolated nodes: no call.
template <typename Fn>
inline void for_each_outgoing(const Mesh& m, Index v, Fn&& fn) {
  const Index first = m.node_spring[v];
  if (first == kNone) return;
  Index h = first;
  do {
    fn(h);
    h = next_around_node(m, h);
  } while (h != first);
}

// Edge springs at node v, as edge ids (the node's "edge spring pointers" 236E of [0043]). O(degree).
void node_edges(const Mesh& m, Index v, std::vector<Index>& out);
// Level-one-connected nodes of v ([0052]), counter-clockwise. O(degree).
void node_neighbours(const Mesh& m, Index v, std::vector<Index>& out);
// Faces sharing node v (face pointers 236F), counter-clockwise. O(degree).
void node_faces(const Mesh& m, Index v, std::vector<Index>& out);
// The three half-springs of face f counter-clockwise, starting at face_spring[f] (432B'). O(1).
[[nodiscard]] std::array<Index, 3> face_springs(const Mesh& m, Index f);
// Edge neighbour faces of f ([0109]): across face_springs(f)[i]; kNone across a boundary. O(1).
[[nodiscard]] std::array<Index, 3> edge_neighbour_faces(const Mesh& m, Index f);
// Node neighbour faces of f ([0110]): faces sharing a node with f, excluding f, each once, including the
// edge neighbours. O(sum of the corner degrees).
void node_neighbour_faces(const Mesh& m, Index f, std::vector<Index>& out);

}  // namespace hapticsim::mesh
