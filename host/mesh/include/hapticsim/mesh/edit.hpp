// Topology edits for later cuts (Figs. 18A-19H): appending nodes, edges and faces keeps every existing
// id valid (ids are array positions and nothing is ever moved). Low-level helpers leave the new elements
// unlinked; the caller links them and check_invariants() must hold again before physics runs.
#pragma once

#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::mesh {

struct NodeInit {
  Vec3d position{};
  Vec3d home{};
  Vec3d velocity{};
  double mass = 0;
  double home_ks = 0;
  double home_kd = 0;
};

// Appends a node with node_spring = kNone. Returns its id. Amortised O(1).
Index add_node(Mesh& m, const NodeInit& init);

// Appends an edge spring from a to b with the given constants; its half-springs 2e (a -> b) and
// 2e + 1 (b -> a) get origins but no face/next/prev (kNone): the caller links them. Returns the edge id.
// Amortised O(1).
Index add_edge(Mesh& m, Index a, Index b, double rest_length, double ks, double kd);

// Splits the edge of half-spring h (a -> b) at a + t (b - a), 0 < t < 1: a new node w (position, home
// and velocity interpolated, `mass` and home springs interpolated from a and b), the edge becomes a-w
// (keeping its id and rest length t * L_R) plus a new edge w-b ((1 - t) * L_R), and each face on the
// edge (a, b, c) becomes (a, w, c) (keeping its id) plus a new face (w, b, c) with a new edge w-c whose
// rest length uses the split edge's ratio L_R / |home(a) - home(b)| as its k_r. All new springs copy
// ks and kd of the split edge. Total mass is the caller's choice (`mass` of w). Works on boundary edges.
// Returns w. Keeps check_invariants(). Amortised O(1).
Index split_edge(Mesh& m, Index h, double t, double mass);

}  // namespace hapticsim::mesh
