// The one topology primitive every cut step is made of: replace a few faces by new triangles and
// open ("rip") the cut between them, then repair the half-spring structure of host/mesh locally.
//
// A cut step of Figs. 18A-19H removes the faces the tool went through (the assumed end-cut faces
// of [0119]-[0121] included) and adds their subdivision. Rather than editing each figure's springs
// by hand, the cutting code states the resulting triangles (node triples, counter-clockwise) and the
// node pairs along which the surface is cut; this routine then
//   1. reuses the removed faces' ids for the new triangles (appending when there are more),
//   2. finds or creates the edge of every new triangle side (an existing edge between the same two
//      nodes is reused, so its rest length and constants survive),
//   3. gives each side of a cut pair its own edge (the two halves of the slit),
//   4. splits every affected node whose faces no longer form one fan into one node per fan (this is
//      how E/F of Fig. 18A, D/D' of Figs. 19A-19G and the A/A' pair of Fig. 18D come about),
//   5. relinks next/prev of every half-spring at the affected nodes (faces first, then the boundary
//      loops), sets node_spring, and
//   6. removes edges left without a face and surplus faces by moving the last element into the hole
//      (so arrays stay dense; the moves are reported for callers that keep ids).
// Cost: O(sum of the degrees of the affected nodes), independent of the mesh size; scratch is
// reused between calls (only the first call, or a grown mesh, allocates O(N) stamps).
// The input is checked before anything is changed (strong guarantee for bad input): a triangle with
// repeated or out-of-range nodes, a removed face that does not exist or is listed twice, or a side
// already used by a face that stays (orientation clash) throws CutError and leaves the mesh untouched.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::cutting {

using mesh::Index;
using mesh::kNone;
using mesh::Mesh;
using mesh::Vec3d;
using Tri = std::array<Index, 3>;
using NodePair = std::pair<Index, Index>;

// Constants for edges the step creates ("new springs take the material of the face", [0114]).
struct EdgeMaterial {
  double ks = 10.0;   // N/m
  double kd = 0.05;   // N s/m
  double kr = 1.0;    // rest length = kr * |home(a) - home(b)| ([0042])
};

struct RemeshResult {
  std::vector<Index> faces;                      // id of each added triangle, in input order
  std::vector<NodePair> split_nodes;             // (node, new copy) for every fan split off a node
  std::vector<NodePair> moved_faces;             // (old id, new id) of faces moved by the compaction
  std::vector<Index> new_edges;                  // edges created (ids after compaction)
  std::size_t removed_edges = 0;                 // edges deleted (no face left)
  void clear() {
    faces.clear();
    split_nodes.clear();
    moved_faces.clear();
    new_edges.clear();
    removed_edges = 0;
  }
};

class LocalRemesher {
 public:
  // See the file comment. `cut` pairs are unordered; a pair not used by two new triangle sides is
  // ignored. Throws CutError on bad input (mesh unchanged) and std::logic_error if the resulting
  // structure would be inconsistent (a bug; the message names the node).
  // `mat` holds one material for all new edges or one per added triangle (an edge takes the material
  // of the first triangle that needs it).
  void apply(Mesh& m, std::span<const Index> remove, std::span<const Tri> add, std::span<const NodePair> cut,
             std::span<const EdgeMaterial> mat, RemeshResult& out);

 private:
  struct NodeSlot {
    Index node;
    std::vector<Index> out;  // outgoing half-springs
  };
  Index slot_index(Index v) const;  // kNone: v has no slot yet
  Index slot_of(const Mesh& m, Index v);
  Index find_half(const Mesh& m, Index a, Index b) const;
  Index new_edge(Mesh& m, Index a, Index b, const EdgeMaterial& mat, RemeshResult& out);
  void move_edge(Mesh& m, Index from, Index to);
  void move_face(Mesh& m, Index from, Index to);

  std::vector<NodeSlot> slots_;
  std::size_t used_slots_ = 0;
  std::vector<Index> free_faces_;
  std::vector<Index> dead_edges_;
  std::vector<Index> fan_;
  std::vector<char> seen_;
};

// Sets the rest length of every edge at v to kr * |home(v) - home(other end)|: used when a new node
// is (re)created at a new place, so its springs are born at the face's pre-tension. O(degree of v).
void refresh_rest_lengths(Mesh& m, Index v, double kr);

}  // namespace hapticsim::cutting
