// The cut opens under method 300 ([0115]): the nodes the cut created are the originally displaced
// set X of host/physics' Propagator (block 310, held where the cut made them), then released; the
// propagation through the pre-tensioned mesh pulls E and F apart. Built only when hapticsim_physics
// is part of the build.
#include <gtest/gtest.h>

#include "cut_test_util.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/physics/propagation.hpp"
#include "hapticsim/physics/spring_system.hpp"

namespace hapticsim::cutting::test {
namespace {

// The physics system of a mesh: same node numbering, the mesh's homes, masses, home springs and,
// per edge spring, the mesh edge's constants and rest length (pre-tension and cut springs kept).
physics::SpringSystem system_of(const Mesh& m) {
  std::vector<physics::Triangle> tris(m.face_nodes.begin(), m.face_nodes.end());
  physics::SpringSystem sys = physics::build_spring_system(m.position, tris, physics::Material{}, {}, "cut mesh");
  for (Index v = 0; v < m.node_count(); ++v) {
    sys.home[v] = m.home[v];
    sys.mass[v] = m.mass[v];
    sys.inv_mass[v] = 1.0 / m.mass[v];
    sys.home_ks[v] = m.home_ks[v];
    sys.home_kd[v] = m.home_kd[v];
  }
  for (std::size_t s = 0; s < sys.spring_count(); ++s) {
    Index edge = kNone;
    mesh::for_each_outgoing(m, sys.spring_i[s], [&](Index h) {
      if (m.hs_origin[h ^ 1u] == sys.spring_j[s]) edge = h >> 1;
    });
    EXPECT_NE(edge, kNone);
    if (edge == kNone) continue;
    sys.ks[s] = m.ks[edge];
    sys.kd[s] = m.kd[edge];
    sys.rest[s] = m.rest_length[edge];
  }
  physics::validate(sys, "cut mesh");
  return sys;
}

TEST(OpeningPropagation, NewNodesAreTheDisplacedSetAndEAndFMoveApart) {
  const auto sf = mesh::make_grid(10, 10, 0.1, 0.1);
  mesh::Material mat;
  mat.kr = 0.8;
  Mesh m = mesh::build_mesh(sf.nodes, sf.faces, mat);
  // Settle the pre-tension first (whole mesh, method 300 from every node), then take that as home.
  {
    physics::SpringSystem sys = system_of(m);
    physics::PropagationConfig cfg;
    cfg.dt = 1e-3;
    cfg.groups = {physics::ContinueRule{.min_displacement = 1e-10}};
    physics::Propagator prop(sys, cfg);
    std::vector<std::uint32_t> all(m.node_count());
    for (std::uint32_t v = 0; v < all.size(); ++v) all[v] = v;
    prop.activate(all);
    for (int i = 0; i < 1500 && prop.step(); ++i) {
    }
    for (Index v = 0; v < m.node_count(); ++v) m.position[v] = m.home[v] = sys.position[v];
  }
  CutSession s(m);
  const Vec3d p0 = v2(-0.0261, 0.0013);
  Index start = kNone;
  for (Index f = 0; f < m.face_count() && start == kNone; ++f) {
    const auto& n = m.face_nodes[f];
    if (inside_tri(p0, m.position[n[0]], m.position[n[1]], m.position[n[2]])) start = f;
  }
  ASSERT_NE(start, kNone);
  s.begin(start, p0);
  std::vector<std::uint32_t> displaced;
  s.advance(v2(0.0263, 0.0017));
  ASSERT_GE(s.transitions().size(), 3u);
  const Vec3d crossing = s.transitions()[1].point;
  displaced.assign(s.displaced_nodes().begin(), s.displaced_nodes().end());
  s.end();
  for (Index v : s.displaced_nodes())
    if (std::find(displaced.begin(), displaced.end(), v) == displaced.end()) displaced.push_back(v);
  ASSERT_MESH_VALID(m);
  std::vector<Index> copies;
  for (Index v = 0; v < m.node_count(); ++v)
    if (norm(m.position[v] - crossing) < 1e-12) copies.push_back(v);
  ASSERT_EQ(copies.size(), 2u);
  for (Index c : copies) EXPECT_NE(std::find(displaced.begin(), displaced.end(), c), displaced.end());

  physics::SpringSystem sys = system_of(m);
  physics::PropagationConfig cfg;
  cfg.dt = 1e-3;
  cfg.groups = {physics::ContinueRule{.min_displacement = 1e-10}};
  physics::Propagator prop(sys, cfg);
  std::vector<Vec3d> at;
  for (std::uint32_t v : displaced) at.push_back(sys.position[v]);
  prop.displace(displaced, at);  // block 310: X where the cut created it
  for (int i = 0; i < 10; ++i) prop.step();
  EXPECT_EQ(norm(sys.position[copies[0]] - sys.position[copies[1]]), 0.0);  // held
  prop.release();
  for (int i = 0; i < 1500 && prop.step(); ++i) {
  }
  const Vec3d e = sys.position[copies[0]], f = sys.position[copies[1]];
  EXPECT_GT(norm(e - f), 0.05 * 0.01) << "E and F should open by more than 5 % of a cell";
  EXPECT_LT((e.y - crossing.y) * (f.y - crossing.y), 0.0);  // to opposite sides of the cut
}

}  // namespace
}  // namespace hapticsim::cutting::test
