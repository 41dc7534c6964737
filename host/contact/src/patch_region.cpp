#include "hapticsim/contact/patch_region.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace hapticsim::contact {

void PatchRegionFinder::build(std::size_t node_count, std::span<const std::array<std::int32_t, 2>> edges) {
  edges_.assign(edges.begin(), edges.end());
  std::vector<std::int32_t> begin(node_count + 1, 0);
  for (const auto& e : edges_) {
    ++begin[static_cast<std::size_t>(e[0]) + 1];
    ++begin[static_cast<std::size_t>(e[1]) + 1];
  }
  for (std::size_t i = 0; i < node_count; ++i) begin[i + 1] += begin[i];
  std::vector<std::int32_t> list(edges_.size() * 2);
  std::vector<std::int32_t> fill(begin.begin(), begin.end() - 1);
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    list[static_cast<std::size_t>(fill[static_cast<std::size_t>(edges_[e][0])]++)] = static_cast<std::int32_t>(e);
    list[static_cast<std::size_t>(fill[static_cast<std::size_t>(edges_[e][1])]++)] = static_cast<std::int32_t>(e);
  }
  lists_.assign_csr(begin, list);
  slot_.assign(node_count, 0);
}

void PatchRegionFinder::build(const mesh::Mesh& m) {
  const std::size_t n = m.node_count();
  edges_.reserve(m.edge_count() + m.edge_count() / 8 + 256);  // room for a cut's new edges and nodes
  slot_.reserve(n + n / 8 + 256);
  edges_.resize(m.edge_count());
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    edges_[e] = {static_cast<std::int32_t>(m.hs_origin[2 * e]), static_cast<std::int32_t>(m.hs_origin[2 * e + 1])};
  }
  // Node -> edge lists from the half-spring rotation around each node.
  std::vector<std::int32_t> begin(n + 1, 0), list;
  list.reserve(edges_.size() * 2);
  std::vector<mesh::Index> around;
  for (std::size_t i = 0; i < n; ++i) {
    around.clear();
    mesh::node_edges(m, static_cast<mesh::Index>(i), around);
    for (const mesh::Index e : around) list.push_back(static_cast<std::int32_t>(e));
    begin[i + 1] = static_cast<std::int32_t>(list.size());
  }
  lists_.assign_csr(begin, list);
  slot_.assign(n, 0);
}

void PatchRegionFinder::update(const mesh::Mesh& m, std::span<const std::int32_t> nodes) {
  const std::size_t n = m.node_count(), ne = m.edge_count();
  std::vector<std::int32_t> todo(nodes.begin(), nodes.end());
  for (std::size_t e = ne; e < edges_.size(); ++e) {
    for (const std::int32_t v : edges_[e])
      if (static_cast<std::size_t>(v) < n) todo.push_back(v);
  }
  edges_.resize(ne);
  lists_.resize(n);
  slot_.resize(n, 0);
  std::vector<mesh::Index> around;
  std::vector<std::int32_t> list;
  for (const std::int32_t v : todo) {
    around.clear();
    mesh::node_edges(m, static_cast<mesh::Index>(v), around);
    list.assign(around.begin(), around.end());
    lists_.set(static_cast<std::size_t>(v), list);
    for (const mesh::Index e : around) {
      edges_[e] = {static_cast<std::int32_t>(m.hs_origin[2 * e]), static_cast<std::int32_t>(m.hs_origin[2 * e + 1])};
    }
  }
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
