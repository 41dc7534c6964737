// Procedural generators: element counts from their formulas, topology (Euler characteristic,
// boundary), orientation (normals +z or outward), invariants, and parameter errors.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/mesh/invariants.hpp"
#include "hapticsim/mesh/stats.hpp"

namespace hm = hapticsim::mesh;
using hapticsim::core::cross;
using hapticsim::core::dot;

namespace {

hm::Vec3d normal(const hm::Mesh& m, hm::Index f) {
  const auto& t = m.face_nodes[f];
  return cross(m.home[t[1]] - m.home[t[0]], m.home[t[2]] - m.home[t[0]]);
}

TEST(Generators, GridCountsBoundaryAndOrientation) {
  for (unsigned nx : {1u, 2u, 7u}) {
    for (unsigned ny : {1u, 5u}) {
      const hm::Surface s = hm::make_grid(nx, ny, 0.3, 0.2);
      const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
      ASSERT_TRUE(hm::check_invariants(m).empty());
      const hm::MeshStats st = hm::compute_stats(m);
      EXPECT_EQ(st.nodes, (nx + 1) * (ny + 1));
      EXPECT_EQ(st.faces, 2 * nx * ny);
      EXPECT_EQ(st.boundary_edges, 2 * (nx + ny));
      EXPECT_EQ(st.boundary_loops, 1u);
      EXPECT_EQ(st.euler_characteristic, 1);
      EXPECT_NEAR(st.bbox_max.x - st.bbox_min.x, 0.3, 1e-15);
      for (hm::Index f = 0; f < m.face_count(); ++f) EXPECT_GT(normal(m, f).z, 0.0);
    }
  }
}

TEST(Generators, DiscCountsAndFig1AShape) {
  for (unsigned rings : {1u, 2u, 5u, 12u}) {
    const hm::Surface s = hm::make_disc(0.05, rings);
    const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
    ASSERT_TRUE(hm::check_invariants(m).empty()) << rings;
    const hm::MeshStats st = hm::compute_stats(m);
    EXPECT_EQ(st.nodes, 1 + 3 * rings * (rings + 1));
    EXPECT_EQ(st.faces, 6 * rings * rings);
    EXPECT_EQ(st.boundary_edges, 6 * rings);
    EXPECT_EQ(st.euler_characteristic, 1);
    for (hm::Index f = 0; f < m.face_count(); ++f) EXPECT_GT(normal(m, f).z, 0.0);
    // Boundary nodes lie on the rim.
    for (hm::Index v = 0; v < m.node_count(); ++v) {
      if (hm::is_boundary_node(m, v)) {
        EXPECT_NEAR(norm(m.home[v]), 0.05, 1e-12);
      }
    }
    // Near-equilateral: the longest edge is under twice the shortest.
    EXPECT_LT(st.edge_max, 2.0 * st.edge_min);
  }
}

TEST(Generators, IcosphereClosedAndOutward) {
  for (unsigned sub = 0; sub <= 4; ++sub) {
    const hm::Surface s = hm::make_icosphere(0.02, sub);
    const hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
    ASSERT_TRUE(hm::check_invariants(m).empty()) << sub;
    const hm::MeshStats st = hm::compute_stats(m);
    const std::size_t p = std::size_t{1} << (2 * sub);
    EXPECT_EQ(st.nodes, 10 * p + 2);
    EXPECT_EQ(st.faces, 20 * p);
    EXPECT_EQ(st.boundary_edges, 0u);
    EXPECT_EQ(st.euler_characteristic, 2);
    for (const hm::Vec3d& v : m.home) EXPECT_NEAR(norm(v), 0.02, 1e-15);
    for (hm::Index f = 0; f < m.face_count(); ++f) EXPECT_GT(dot(normal(m, f), m.home[m.face_nodes[f][0]]), 0.0);
  }
}

TEST(Generators, LayeredOrganNestedSurfaces) {
  const hm::LayeredOrgan o = hm::make_layered_organ({0.06, 0.04, 0.03}, 0.7, 2);
  ASSERT_EQ(o.outer.nodes.size(), o.inner.nodes.size());
  ASSERT_EQ(o.links.size(), o.outer.nodes.size());
  const hm::Mesh outer = hm::build_mesh(o.outer.nodes, o.outer.faces, {});
  const hm::Mesh inner = hm::build_mesh(o.inner.nodes, o.inner.faces, {});
  EXPECT_TRUE(hm::check_invariants(outer).empty());
  EXPECT_TRUE(hm::check_invariants(inner).empty());
  for (const hm::Vec3d& v : o.outer.nodes) {
    const double e = (v.x / 0.06) * (v.x / 0.06) + (v.y / 0.04) * (v.y / 0.04) + (v.z / 0.03) * (v.z / 0.03);
    EXPECT_NEAR(e, 1.0, 1e-12);  // on the ellipsoid
  }
  for (const auto& [a, b] : o.links) {
    EXPECT_NEAR(o.inner.nodes[b].x, 0.7 * o.outer.nodes[a].x, 1e-15);
    EXPECT_GT(norm(o.outer.nodes[a] - o.inner.nodes[b]), 0.0);
  }
}

TEST(Generators, BadParametersNameTheParameter) {
  const auto name_of = [](auto make) {
    try {
      make();
    } catch (const hm::MeshError& e) {
      return e.issues().at(0).element;
    }
    return std::string("no error");
  };
  EXPECT_EQ(name_of([] { (void)hm::make_grid(0, 3, 1, 1); }), "generator.nx");
  EXPECT_EQ(name_of([] { (void)hm::make_grid(3, 3, 1, -1); }), "generator.height");
  EXPECT_EQ(name_of([] { (void)hm::make_disc(0.0, 3); }), "generator.radius");
  EXPECT_EQ(name_of([] { (void)hm::make_disc(1.0, 0); }), "generator.rings");
  EXPECT_EQ(name_of([] { (void)hm::make_icosphere(1.0, 10); }), "generator.subdivisions");
  EXPECT_EQ(name_of([] { (void)hm::make_icosphere(std::nan(""), 1); }), "generator.radius");
  EXPECT_EQ(name_of([] { (void)hm::make_layered_organ({1, 1, 1}, 1.0, 1); }), "generator.inner_scale");
  EXPECT_EQ(name_of([] { (void)hm::make_layered_organ({1, 0, 1}, 0.5, 1); }), "generator.radii");
}

}  // namespace
