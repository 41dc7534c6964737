// The local patch's extent around a contact face (DESIGN.md "Who does what", [0052]): the face's nodes and their
// level-one-connected nodes (simulated), the far ends of their springs (the level-two ring, held where the host
// says), every spring with at least one simulated end, and every face whose corners all lie in the patch. The
// one selection behind both the host's region patch (ContactWorld) and the board's patch (the protocol patch).
//
// Orders are deterministic: the contact face's corners first, then level one in the order of each corner's
// edges; the ring in discovery order; springs from each simulated node in edge order, each once, with its
// simulated end first; faces with the contact face first. Cost: O(patch springs + patch faces) per select,
// no O(N) work (the node marks are cleared after each call); the node -> edge lists take O(N + E) to build.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "hapticsim/contact/face_adjacency.hpp"
#include "hapticsim/contact/node_lists.hpp"
#include "hapticsim/contact/surface.hpp"
#include "hapticsim/mesh/mesh.hpp"

namespace hapticsim::contact {

struct RegionSpring {
  std::int32_t edge = -1;
  std::int32_t a = -1;  // a simulated node
  std::int32_t b = -1;  // simulated or ring
};

struct PatchRegion {
  std::int32_t face = -1;
  std::vector<std::int32_t> simulated;  // levels 0 and 1
  std::vector<std::int32_t> ring;       // level two
  std::vector<RegionSpring> springs;
  std::vector<std::int32_t> faces;      // faces[0] == face
};

class PatchRegionFinder {
 public:
  // Node -> edge lists from the edge endpoints (edges[e] = {a, b}).
  void build(std::size_t node_count, std::span<const std::array<std::int32_t, 2>> edges);
  // The same read from host/mesh's half-spring navigation (edge e = half-springs 2e, 2e+1).
  void build(const mesh::Mesh& m);

  // The region around `face` of the surface whose triangles and node -> faces lists are given.
  void select(std::int32_t face, std::span<const Triangle> triangles, const FaceAdjacency& adj, PatchRegion& out);

  // After a local edit of `m` (a cut): the edge ends and the edge lists of `nodes` read again from `m`, and of
  // the ends of every edge id that `m` no longer has (the edit's compaction moves the last edges into the holes
  // it leaves). The caller names every node whose edges may have changed. O(listed nodes' degrees + removed
  // edge ids).
  void update(const mesh::Mesh& m, std::span<const std::int32_t> nodes);

  [[nodiscard]] std::span<const std::int32_t> node_edges(std::int32_t n) const { return lists_.get(static_cast<std::size_t>(n)); }
  [[nodiscard]] std::int32_t other_end(std::int32_t e, std::int32_t n) const {
    const auto& ed = edges_[static_cast<std::size_t>(e)];
    return ed[0] == n ? ed[1] : ed[0];
  }

 private:
  NodeLists lists_;
  std::vector<std::array<std::int32_t, 2>> edges_;
  std::vector<std::int32_t> slot_;  // per node: 0 outside, k + 1 simulated node k, -1 ring; cleared after each select
};

}  // namespace hapticsim::contact
