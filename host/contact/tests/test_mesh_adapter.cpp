// host/contact on the host's one mesh (host/mesh's half-spring Mesh): the adjacency read from the
// Mesh's navigation equals the one derived from the triangle array, and a ContactWorld built on the
// Mesh behaves like one built on the flat arrays.
#include <gtest/gtest.h>

#include <algorithm>

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace hc = hapticsim::core;
namespace hcn = hapticsim::contact;
namespace hm = hapticsim::mesh;

namespace {

hm::Mesh mesh_of(const hm::Surface& s) {
  hm::Material mat;
  mat.node_mass = 1e-3;
  mat.ks = 100;
  mat.kd = 0;
  mat.home_ks = 10;
  mat.home_kd = 0;
  return hm::build_mesh(s.nodes, s.faces, mat, {});
}

void expect_same_adjacency(const hm::Mesh& m) {
  const hcn::SpringMesh sm = hcn::spring_mesh_from(m);
  const hcn::FaceAdjacency from_tris(sm.position.size(), sm.triangles);
  const hcn::FaceAdjacency from_mesh(m);
  ASSERT_EQ(from_mesh.node_count(), from_tris.node_count());
  for (std::size_t n = 0; n < sm.position.size(); ++n) {
    auto a = std::vector<std::int32_t>(from_tris.node_faces(static_cast<std::int32_t>(n)).begin(),
                                       from_tris.node_faces(static_cast<std::int32_t>(n)).end());
    auto b = std::vector<std::int32_t>(from_mesh.node_faces(static_cast<std::int32_t>(n)).begin(),
                                       from_mesh.node_faces(static_cast<std::int32_t>(n)).end());
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    EXPECT_EQ(a, b) << "node " << n;
  }
  for (std::size_t f = 0; f < sm.triangles.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(from_mesh.edge_neighbour(static_cast<std::int32_t>(f), k),
                from_tris.edge_neighbour(static_cast<std::int32_t>(f), k))
          << "face " << f << " edge " << k;
    }
    std::vector<std::int32_t> na, nb;
    from_tris.node_neighbours(sm.triangles, static_cast<std::int32_t>(f), na);
    from_mesh.node_neighbours(sm.triangles, static_cast<std::int32_t>(f), nb);
    std::sort(na.begin(), na.end());
    std::sort(nb.begin(), nb.end());
    EXPECT_EQ(na, nb) << "face " << f;
  }
}

}  // namespace

TEST(MeshAdapter, AdjacencyFromTheHalfSpringMeshEqualsTheTriangleDerivedOne) {
  expect_same_adjacency(mesh_of(hm::make_grid(9, 7, 0.09, 0.07)));   // open boundary
  expect_same_adjacency(mesh_of(hm::make_disc(0.05, 5)));             // valence 6, boundary
  expect_same_adjacency(mesh_of(hm::make_icosphere(0.02, 2)));        // closed
}

TEST(MeshAdapter, SpringMeshCarriesTheMeshArrays) {
  hm::Mesh m = mesh_of(hm::make_grid(4, 3, 0.04, 0.03));
  m.home_ks[5] = 33;
  m.ks[7] = 55;
  const hcn::SpringMesh sm = hcn::spring_mesh_from(m, 0.4);
  EXPECT_NO_THROW(hcn::validate_spring_mesh(sm, "grid"));
  ASSERT_EQ(sm.edges.size(), m.edge_count());
  EXPECT_EQ(sm.home_spring[5].ks, 33);
  EXPECT_EQ(sm.edge_params[7].ks, 55);
  EXPECT_EQ(sm.edges[7][0], static_cast<std::int32_t>(m.hs_origin[14]));
  EXPECT_EQ(sm.edges[7][1], static_cast<std::int32_t>(m.hs_origin[15]));
  ASSERT_EQ(sm.face_friction.size(), m.face_count());
  EXPECT_EQ(sm.face_friction[0], 0.4);
}

// The same press through a world on the Mesh and one on the flat arrays: same face, same force.
TEST(MeshAdapter, WorldOnTheMeshMatchesTheFlatWorld) {
  const hm::Mesh m = mesh_of(hm::make_grid(16, 16, 0.16, 0.16));
  for (const auto tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace}) {
    hcn::SpringMesh a = hcn::spring_mesh_from(m);
    hcn::SpringMesh b = a;
    hcn::ContactWorld on_mesh(a, m, "grid");
    hcn::ContactWorld flat(b, "grid");
    hcn::SessionParams sp;
    sp.technique.technique = tech;
    sp.technique.max_iterations = 200;
    sp.technique.tolerance = 1e-12;
    sp.technique.relax.stop_displacement = 1e-13;
    sp.technique.relax.max_passes = 2000;
    hcn::ToolPointSession sa(sp), sb(sp);
    for (int k = 1; k <= 8; ++k) {
      const hcn::Vec3 tip{0.013 + 0.002 * k, 0.004 + 0.001 * k, -0.0005 * k};
      const auto ra = on_mesh.tick(sa, tip, {0, 0, 1}, 1e-3);
      const auto rb = flat.tick(sb, tip, {0, 0, 1}, 1e-3);
      ASSERT_EQ(ra.in_contact, rb.in_contact) << k;
      ASSERT_TRUE(ra.in_contact) << k;
      EXPECT_EQ(ra.face, rb.face) << k;
      EXPECT_NEAR(ra.out.force.z, rb.out.force.z, 1e-9 + 1e-7 * std::fabs(rb.out.force.z)) << k;
      EXPECT_NEAR(ra.out.force.x, rb.out.force.x, 1e-9 + 1e-7 * std::fabs(rb.out.force.z)) << k;
    }
    EXPECT_GT(sa.constrained_nodes().size(), 0u);
  }
}

TEST(MeshAdapter, MismatchedTopologyIsAClearError) {
  const hm::Mesh m = mesh_of(hm::make_grid(3, 3, 0.03, 0.03));
  hcn::SpringMesh sm = hcn::make_spring_mesh(hcn::spring_mesh_from(m).position, hcn::spring_mesh_from(m).triangles, 10,
                                             0, 1, 1e-3);  // edges sorted, not in the Mesh's edge order
  try {
    hcn::ContactWorld w(sm, m, "organ.toml");
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("organ.toml: edges["), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expected the topology's edge"), std::string::npos) << e.what();
  }
  hcn::SpringMesh fewer = hcn::spring_mesh_from(m);
  fewer.edges.pop_back();
  fewer.edge_params.pop_back();
  EXPECT_THROW(hcn::ContactWorld(fewer, m, "x"), std::invalid_argument);
}
