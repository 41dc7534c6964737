#include "hapticsim/contact/mesh_adapter.hpp"

#include "hapticsim/contact/face_adjacency.hpp"

namespace hapticsim::contact {

SpringMesh spring_mesh_from(const mesh::Mesh& m, double friction) {
  SpringMesh s;
  const std::size_t n = m.node_count();
  s.position = m.position;
  s.home = m.home;
  s.mass = m.mass;
  s.home_spring.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.home_spring[i] = Params{m.home_ks[i], m.home_kd[i], 0.0};
  const std::size_t e = m.edge_count();
  s.edges.resize(e);
  s.edge_params.resize(e);
  for (std::size_t k = 0; k < e; ++k) {
    s.edges[k] = {static_cast<std::int32_t>(m.hs_origin[2 * k]), static_cast<std::int32_t>(m.hs_origin[2 * k + 1])};
    s.edge_params[k] = Params{m.ks[k], m.kd[k], m.rest_length[k]};
  }
  s.triangles.resize(m.face_count());
  for (std::size_t f = 0; f < m.face_count(); ++f) {
    for (std::size_t c = 0; c < 3; ++c) s.triangles[f][c] = static_cast<std::int32_t>(m.face_nodes[f][c]);
  }
  if (friction > 0) s.face_friction.assign(m.face_count(), friction);
  return s;
}

SpringMesh spring_mesh_of_body(const mesh::Scene& scene, std::span<const std::size_t> objects) {
  const mesh::SceneObject& first = scene.objects.at(objects[0]);
  SpringMesh s = spring_mesh_from(first.mesh, first.material.friction);
  std::vector<std::size_t> offset(scene.objects.size(), static_cast<std::size_t>(-1));
  offset[objects[0]] = 0;
  for (std::size_t k = 1; k < objects.size(); ++k) {
    const mesh::Mesh& m = scene.objects.at(objects[k]).mesh;
    const std::size_t base = s.position.size();
    offset[objects[k]] = base;
    s.position.insert(s.position.end(), m.position.begin(), m.position.end());
    s.home.insert(s.home.end(), m.home.begin(), m.home.end());
    s.mass.insert(s.mass.end(), m.mass.begin(), m.mass.end());
    for (std::size_t i = 0; i < m.node_count(); ++i) s.home_spring.push_back(Params{m.home_ks[i], m.home_kd[i], 0.0});
    for (std::size_t e = 0; e < m.edge_count(); ++e) {
      s.edges.push_back({static_cast<std::int32_t>(base + m.hs_origin[2 * e]), static_cast<std::int32_t>(base + m.hs_origin[2 * e + 1])});
      s.edge_params.push_back(Params{m.ks[e], m.kd[e], m.rest_length[e]});
    }
  }
  constexpr std::size_t kOut = static_cast<std::size_t>(-1);
  for (const mesh::ConnectorSpring& c : scene.connector_springs) {
    if (offset.at(c.object_a) == kOut || offset.at(c.object_b) == kOut) continue;
    s.edges.push_back({static_cast<std::int32_t>(offset[c.object_a] + c.node_a), static_cast<std::int32_t>(offset[c.object_b] + c.node_b)});
    s.edge_params.push_back(Params{c.ks, c.kd, c.rest_length});
  }
  return s;
}

void copy_positions(const SpringMesh& from, mesh::Mesh& to) { to.position = from.position; }

// FaceAdjacency from the half-spring mesh: the node records' face lists ([0045]) and the faces across
// each face's springs ([0109]), read with host/mesh's navigation instead of re-deriving them.
FaceAdjacency::FaceAdjacency(const mesh::Mesh& m) {
  const std::size_t n = m.node_count();
  std::vector<std::int32_t> begin(n + 1, 0), items;
  items.reserve(m.face_count() * 3);
  std::vector<mesh::Index> around;
  for (std::size_t i = 0; i < n; ++i) {
    around.clear();
    mesh::node_faces(m, static_cast<mesh::Index>(i), around);
    for (const mesh::Index f : around) items.push_back(static_cast<std::int32_t>(f));
    begin[i + 1] = static_cast<std::int32_t>(items.size());
  }
  node_faces_.assign_csr(begin, items);
  edge_nbr_.reserve(3 * (m.face_count() + m.face_count() / 8 + 256));  // room for a cut's new faces
  edge_nbr_.assign(m.face_count() * 3, -1);
  for (std::size_t f = 0; f < m.face_count(); ++f) {
    const auto nb = mesh::edge_neighbour_faces(m, static_cast<mesh::Index>(f));
    for (std::size_t k = 0; k < 3; ++k) edge_nbr_[f * 3 + k] = nb[k] == mesh::kNone ? -1 : static_cast<std::int32_t>(nb[k]);
  }
}

void FaceAdjacency::update(const mesh::Mesh& m, std::span<const std::int32_t> nodes, std::span<const std::int32_t> faces) {
  node_faces_.resize(m.node_count());
  edge_nbr_.resize(m.face_count() * 3, -1);
  std::vector<mesh::Index> around;
  std::vector<std::int32_t> list;
  for (const std::int32_t v : nodes) {
    around.clear();
    mesh::node_faces(m, static_cast<mesh::Index>(v), around);
    list.assign(around.begin(), around.end());
    node_faces_.set(static_cast<std::size_t>(v), list);
  }
  auto read = [&](std::size_t f) {
    const auto nb = mesh::edge_neighbour_faces(m, static_cast<mesh::Index>(f));
    for (std::size_t k = 0; k < 3; ++k) edge_nbr_[f * 3 + k] = nb[k] == mesh::kNone ? -1 : static_cast<std::int32_t>(nb[k]);
    return nb;
  };
  for (const std::int32_t f : faces) {
    if (static_cast<std::size_t>(f) >= m.face_count()) continue;
    for (const mesh::Index g : read(static_cast<std::size_t>(f)))
      if (g != mesh::kNone) (void)read(g);
  }
}

}  // namespace hapticsim::contact
