// Derived adjacency of Fig. 8A/8B from the stored Fig. 9A subset ([0074]: "many elements can be derived").
#include "hapticsim/mesh/mesh.hpp"

#include <algorithm>

namespace hapticsim::mesh {

namespace {
template <typename V>
std::size_t bytes(const V& v) { return v.capacity() * sizeof(typename V::value_type); }
}  // namespace

std::size_t Mesh::memory_bytes() const {
  return bytes(position) + bytes(home) + bytes(velocity) + bytes(mass) + bytes(home_ks) + bytes(home_kd) +
         bytes(node_spring) + bytes(rest_length) + bytes(ks) + bytes(kd) + bytes(hs_origin) + bytes(hs_face) +
         bytes(hs_next) + bytes(hs_prev) + bytes(face_nodes) + bytes(face_spring);
}

void node_edges(const Mesh& m, Index v, std::vector<Index>& out) {
  out.clear();
  for_each_outgoing(m, v, [&](Index h) { out.push_back(edge_of(h)); });
}

void node_neighbours(const Mesh& m, Index v, std::vector<Index>& out) {
  out.clear();
  for_each_outgoing(m, v, [&](Index h) { out.push_back(terminal_node(m, h)); });
}

void node_faces(const Mesh& m, Index v, std::vector<Index>& out) {
  out.clear();
  for_each_outgoing(m, v, [&](Index h) {
    if (m.hs_face[h] != kNone) out.push_back(m.hs_face[h]);
  });
}

std::array<Index, 3> face_springs(const Mesh& m, Index f) {
  const Index h0 = m.face_spring[f];
  const Index h1 = m.hs_next[h0];
  return {h0, h1, m.hs_next[h1]};
}

std::array<Index, 3> edge_neighbour_faces(const Mesh& m, Index f) {
  const std::array<Index, 3> hs = face_springs(m, f);
  return {right_face(m, hs[0]), right_face(m, hs[1]), right_face(m, hs[2])};
}

void node_neighbour_faces(const Mesh& m, Index f, std::vector<Index>& out) {
  out.clear();
  for (Index v : m.face_nodes[f]) {
    for_each_outgoing(m, v, [&](Index h) {
      const Index g = m.hs_face[h];
      // At most ~3 * degree entries: a linear search beats a set here.
      if (g != kNone && g != f && std::find(out.begin(), out.end(), g) == out.end()) out.push_back(g);
    });
  }
}

}  // namespace hapticsim::mesh
