// Face neighbourhoods for block 540 ([0109]-[0110]): the faces around every node (the face
// pointers of the node records) and the edge-neighbour faces of every face, built once from the
// triangle array. Node-neighbour faces are the faces around the face's three nodes.
// Build: O(F log F) (edge keys sorted), memory 3 ints per face for the edge neighbours plus a CSR
// of 3F entries for the node -> faces lists. Queries: O(1) and O(degree).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/contact/node_lists.hpp"
#include "hapticsim/contact/surface.hpp"
#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::contact {

class FaceAdjacency {
 public:
  FaceAdjacency() = default;
  FaceAdjacency(std::size_t node_count, std::span<const Triangle> triangles);
  // The same lists read from host/mesh's half-spring navigation (node_faces, edge_neighbour_faces):
  // the host's one mesh is the source of truth for its topology. Edge k of face f is the
  // half-spring corner k -> corner k+1 (face_spring[f] starts at corner 0). O(N + F).
  explicit FaceAdjacency(const mesh::Mesh& m);

  // Faces that have node n as a corner.
  std::span<const std::int32_t> node_faces(std::int32_t n) const { return node_faces_.get(static_cast<std::size_t>(n)); }
  // The face across edge k (corner k -> corner k+1) of face f, or -1 on an open boundary.
  std::int32_t edge_neighbour(std::int32_t f, int k) const {
    return edge_nbr_[static_cast<std::size_t>(f) * 3 + static_cast<std::size_t>(k)];
  }
  // Appends the node-neighbour faces of f (sharing exactly one corner, [0110]) to out, each once.
  void node_neighbours(std::span<const Triangle> triangles, std::int32_t f, std::vector<std::int32_t>& out) const;

  std::size_t node_count() const { return node_faces_.size(); }

  // After a local edit of `m` (a cut): the node and face counts of `m`, the face lists of `nodes` and the
  // edge neighbours of `faces` and of the faces across their edges read again from `m`, as the Mesh
  // constructor reads them. The caller names every node whose face list and every face whose corners or
  // edge neighbours may have changed. O(listed nodes' degrees + listed faces).
  void update(const mesh::Mesh& m, std::span<const std::int32_t> nodes, std::span<const std::int32_t> faces);

 private:
  NodeLists node_faces_;
  std::vector<std::int32_t> edge_nbr_;
};

}  // namespace hapticsim::contact
