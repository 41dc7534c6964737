#include "hapticsim/contact/patch_region.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace hapticsim::contact {

void PatchRegionFinder::build(std::size_t node_count, std::span<const std::array<std::int32_t, 2>> edges) {
  edges_.assign(edges.begin(), edges.end());
  edge_begin_.assign(node_count + 1, 0);
  for (const auto& e : edges_) {
    ++edge_begin_[static_cast<std::size_t>(e[0]) + 1];
    ++edge_begin_[static_cast<std::size_t>(e[1]) + 1];
  }
  for (std::size_t i = 0; i < node_count; ++i) edge_begin_[i + 1] += edge_begin_[i];
  edge_list_.resize(edges_.size() * 2);
  std::vector<std::int32_t> fill(edge_begin_.begin(), edge_begin_.end() - 1);
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    edge_list_[static_cast<std::size_t>(fill[static_cast<std::size_t>(edges_[e][0])]++)] = static_cast<std::int32_t>(e);
    edge_list_[static_cast<std::size_t>(fill[static_cast<std::size_t>(edges_[e][1])]++)] = static_cast<std::int32_t>(e);
  }
  slot_.assign(node_count, 0);
}

void PatchRegionFinder::build(const mesh::Mesh& m) {
  const std::size_t n = m.node_count();
  edges_.resize(m.edge_count());
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    edges_[e] = {static_cast<std::int32_t>(m.hs_origin[2 * e]), static_cast<std::int32_t>(m.hs_origin[2 * e + 1])};
  }
  // Node -> edge lists from the half-spring rotation around each node.
  edge_begin_.assign(n + 1, 0);
  edge_list_.clear();
  edge_list_.reserve(edges_.size() * 2);
  std::vector<mesh::Index> around;
  for (std::size_t i = 0; i < n; ++i) {
    around.clear();
    mesh::node_edges(m, static_cast<mesh::Index>(i), around);
    for (const mesh::Index e : around) edge_list_.push_back(static_cast<std::int32_t>(e));
    edge_begin_[i + 1] = static_cast<std::int32_t>(edge_list_.size());
  }
  slot_.assign(n, 0);
}

void PatchRegionFinder::select(std::int32_t face, std::span<const Triangle> triangles, const FaceAdjacency& adj,
                               PatchRegion& out) {
  if (face < 0 || static_cast<std::size_t>(face) >= triangles.size()) {
    throw std::out_of_range("patch region: face " + std::to_string(face) + ": expected a face index < " +
                            std::to_string(triangles.size()));
  }
  out.face = face;
  out.simulated.clear();
  out.ring.clear();
  out.springs.clear();
  out.faces.clear();
  // slot: 0 outside, k + 1 for simulated node k, -1 for a ring node.
  auto slot = [&](std::int32_t g) -> std::int32_t& { return slot_[static_cast<std::size_t>(g)]; };
  auto add_simulated = [&](std::int32_t g) {
    if (slot(g) != 0) return;
    out.simulated.push_back(g);
    slot(g) = static_cast<std::int32_t>(out.simulated.size());
  };
  const Triangle& tri = triangles[static_cast<std::size_t>(face)];
  for (const std::int32_t g : tri) add_simulated(g);
  for (const std::int32_t g : tri) {  // level one
    for (const std::int32_t e : node_edges(g)) add_simulated(other_end(e, g));
  }
  for (const std::int32_t g : out.simulated) {  // level two: the ring
    for (const std::int32_t e : node_edges(g)) {
      const std::int32_t o = other_end(e, g);
      if (slot(o) == 0) {
        slot(o) = -1;
        out.ring.push_back(o);
      }
    }
  }
  // Springs with a simulated end, once each: one between two simulated nodes from the one listed first.
  for (std::size_t k = 0; k < out.simulated.size(); ++k) {
    const std::int32_t g = out.simulated[k];
    for (const std::int32_t e : node_edges(g)) {
      const std::int32_t o = other_end(e, g);
      if (slot(o) > 0 && static_cast<std::size_t>(slot(o)) <= k) continue;
      out.springs.push_back({e, g, o});
    }
  }
  // Faces whose corners are all in the patch, the contact face first.
  out.faces.push_back(face);
  for (const std::int32_t g : out.simulated) {
    for (const std::int32_t f : adj.node_faces(g)) {
      const Triangle& t = triangles[static_cast<std::size_t>(f)];
      if (slot(t[0]) == 0 || slot(t[1]) == 0 || slot(t[2]) == 0) continue;
      if (std::find(out.faces.begin(), out.faces.end(), f) != out.faces.end()) continue;
      out.faces.push_back(f);
    }
  }
  for (const std::int32_t g : out.simulated) slot(g) = 0;
  for (const std::int32_t g : out.ring) slot(g) = 0;
}

}  // namespace hapticsim::contact
