// The cut opens ([0115], [0119]): after a cut the new nodes E and F (two copies of one crossing point)
// are pulled apart by their own sides' springs. The mesh is pre-tensioned (k_r < 1, [0042]) so the
// tissue is under tension as real tissue is; new springs take the face's k_r.
//
// The deformation is a small local relaxation written here with the shared spring law
// (core/spring_force.hpp: edge springs and home springs, semi-implicit Euler with viscous damping),
// because host/physics' method-300 Propagator works on its own SpringSystem built from positions and
// triangles rather than on mesh::Mesh; the new nodes are the originally displaced set it would get.
#include <gtest/gtest.h>

#include "core/spring_force.hpp"
#include "cut_test_util.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace hapticsim::cutting::test {
namespace {

void relax(Mesh& m, int steps, double dt) {
  std::vector<Vec3d> force(m.node_count());
  for (int it = 0; it < steps; ++it) {
    std::fill(force.begin(), force.end(), Vec3d{});
    for (Index e = 0; e < m.edge_count(); ++e) {
      const Index a = m.hs_origin[2 * e], b = m.hs_origin[2 * e + 1];
      const core::SpringParams<double> sp{m.ks[e], 0.0, m.rest_length[e]};
      const Vec3d f = core::spring_force(m.position[a], m.position[b], sp, 0.0, dt);
      force[a] += f;
      force[b] -= f;
    }
    for (Index v = 0; v < m.node_count(); ++v) {
      const core::SpringParams<double> hp{m.home_ks[v], 0.0, 0.0};
      force[v] += core::spring_force(m.position[v], m.home[v], hp, 0.0, dt);
      force[v] -= m.velocity[v] * 0.2;  // viscous damping to settle
      m.velocity[v] += force[v] * (dt / m.mass[v]);
      m.position[v] += m.velocity[v] * dt;
    }
  }
}

TEST(Opening, EAndFMoveApartUnderDeformation) {
  const auto sf = mesh::make_grid(10, 10, 0.1, 0.1);
  mesh::Material mat;
  mat.kr = 0.8;
  mat.ks = 10.0;
  mat.home_ks = 2.0;
  mat.node_mass = 1e-3;
  Mesh m = mesh::build_mesh(sf.nodes, sf.faces, mat);
  // Let the pre-tensioned mesh settle first, so any motion after the cut is the cut's doing.
  relax(m, 800, 1e-3);
  for (auto& v : m.velocity) v = Vec3d{};
  for (Index v = 0; v < m.node_count(); ++v) m.home[v] = m.position[v];

  CutSession s(m);
  Index start = kNone;
  const Vec3d p0 = v2(-0.0261, 0.0013);
  for (Index f = 0; f < m.face_count() && start == kNone; ++f) {
    const auto& n = m.face_nodes[f];
    if (inside_tri(p0, m.position[n[0]], m.position[n[1]], m.position[n[2]])) start = f;
  }
  ASSERT_NE(start, kNone);
  s.begin(start, p0);
  s.advance(v2(0.0263, 0.0017));
  ASSERT_GE(s.transitions().size(), 3u);
  const Vec3d crossing = s.transitions()[1].point;  // an edge crossing in the middle of the cut
  ASSERT_FALSE(s.transitions()[1].through_node);
  std::vector<Index> displaced(s.displaced_nodes().begin(), s.displaced_nodes().end());
  s.end();
  ASSERT_MESH_VALID(m);
  std::vector<Index> copies;
  for (Index v = 0; v < m.node_count(); ++v)
    if (norm(m.position[v] - crossing) < 1e-12) copies.push_back(v);
  ASSERT_EQ(copies.size(), 2u);  // E and F
  EXPECT_FALSE(displaced.empty());
  const double before = norm(m.position[copies[0]] - m.position[copies[1]]);
  relax(m, 1500, 1e-3);
  const double after = norm(m.position[copies[0]] - m.position[copies[1]]);
  EXPECT_EQ(before, 0.0);
  EXPECT_GT(after, 0.05 * 0.01);  // more than 5 % of a 1 cm cell
  // ... and they move apart across the cut (the cut runs along x): one goes up, one down.
  EXPECT_LT((m.position[copies[0]].y - crossing.y) * (m.position[copies[1]].y - crossing.y), 0.0);
}

}  // namespace
}  // namespace hapticsim::cutting::test
