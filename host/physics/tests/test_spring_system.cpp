// Building the flat spring system from a node array and a triangle index array ([0039]-[0047]).
#include "hapticsim/physics/spring_system.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <string>

#include "test_util.hpp"

namespace hp = hapticsim::physics;

namespace {

std::string error_of(const auto& fn) {
  try {
    fn();
  } catch (const hp::PhysicsError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(SpringSystem, GridHasOneSpringPerDistinctEdgeAndSymmetricAdjacency) {
  const std::uint32_t nx = 7, ny = 5;
  hp::Material mat;
  mat.rest_ratio = 0.9;
  const hp::SpringSystem s = hp::testing::grid_system(nx, ny, mat);
  EXPECT_EQ(s.node_count(), std::size_t{nx * ny});
  const std::size_t expected = (nx - 1) * ny + nx * (ny - 1) + (nx - 1) * (ny - 1);
  EXPECT_EQ(s.spring_count(), expected);
  std::set<std::pair<std::uint32_t, std::uint32_t>> seen;
  for (std::size_t k = 0; k < s.spring_count(); ++k) {
    EXPECT_LT(s.spring_i[k], s.spring_j[k]);
    EXPECT_TRUE(seen.insert({s.spring_i[k], s.spring_j[k]}).second) << "duplicate spring " << k;
    // [0042]: rest length = k_r |home_i - home_j|
    EXPECT_NEAR(s.rest[k], 0.9 * hapticsim::core::norm(s.home[s.spring_j[k]] - s.home[s.spring_i[k]]), 1e-15);
  }
  std::size_t total = 0;
  for (std::uint32_t n = 0; n < s.node_count(); ++n) {
    for (std::uint32_t k = s.adj_begin[n]; k < s.adj_end[n]; ++k) {
      const std::uint32_t sp = s.adj_spring[k];
      const std::uint32_t other = s.adj_node[k];
      EXPECT_TRUE((s.spring_i[sp] == n && s.spring_j[sp] == other) || (s.spring_j[sp] == n && s.spring_i[sp] == other));
      ++total;
    }
  }
  EXPECT_EQ(total, 2 * s.spring_count());
}

TEST(SpringSystem, MeshConnectingSpringsKeepTheirRestLength) {
  const hp::TriangleMesh m = hp::make_grid(3, 3, 1.0);
  const hp::ExtraSpring extra[] = {{0, 8, 5.0, 0.1, 0.25}};
  const hp::SpringSystem s = hp::build_spring_system(m.positions, m.triangles, {}, extra);
  ASSERT_EQ(s.spring_count(), s.edge_spring_count + 1);
  const std::size_t k = s.spring_count() - 1;
  EXPECT_EQ(s.spring_i[k], 0u);
  EXPECT_EQ(s.spring_j[k], 8u);
  EXPECT_EQ(s.rest[k], 0.25);
  EXPECT_EQ(s.ks[k], 5.0);
  EXPECT_EQ(s.degree(0), 3u + 1u);  // two grid edges + one diagonal + the connecting spring
}

TEST(SpringSystem, BadInputNamesTheElementTheValueAndWhatWasExpected) {
  const std::vector<hp::Vec3d> pos = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const std::vector<hp::Triangle> bad_index = {{0, 1, 2}, {1, 3, 9}};
  EXPECT_EQ(error_of([&] { (void)hp::build_spring_system(pos, bad_index, {}, {}, "liver.obj"); }),
            "liver.obj: triangles[1][2] = 9: expected a node index < 4");
  const std::vector<hp::Triangle> repeated = {{0, 1, 1}};
  EXPECT_NE(error_of([&] { (void)hp::build_spring_system(pos, repeated, {}); }).find("triangles[0] = (0, 1, 1)"),
            std::string::npos);
  std::vector<hp::Vec3d> nan_pos = pos;
  nan_pos[2].y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_of([&] { (void)hp::build_spring_system(nan_pos, {}, {}); }).find("positions[2]"), std::string::npos);
  hp::Material m;
  m.node_mass = -1.0;
  EXPECT_NE(error_of([&] { (void)hp::build_spring_system(pos, {}, m); }).find("material.node_mass = -1: expected a finite value > 0"),
            std::string::npos);
  const hp::ExtraSpring self[] = {{2, 2, 1.0, 0.0, 0.0}};
  EXPECT_NE(error_of([&] { (void)hp::build_spring_system(pos, {}, {}, self); }).find("extra[0] joins node 2 to itself"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)hp::build_spring_system(std::vector<hp::Vec3d>{}, {}, {}); }).find("positions is empty"),
            std::string::npos);
  hp::SpringSystem s = hp::build_spring_system(pos, {}, {});
  s.home_ks[3] = std::numeric_limits<double>::infinity();
  EXPECT_NE(error_of([&] { hp::validate(s, "scene"); }).find("scene: home_ks[3] = inf"), std::string::npos);
}

TEST(SpringSystem, DiscIsCentredAndTriangulated) {
  const hp::TriangleMesh d = hp::make_disc(5.0, 1.0);
  EXPECT_EQ(d.positions[0], (hp::Vec3d{0, 0, 0}));
  EXPECT_GT(d.positions.size(), 80u);
  for (const auto& p : d.positions) EXPECT_LE(hapticsim::core::norm(p), 5.0 + 1e-9);
  const hp::SpringSystem s = hp::build_spring_system(d.positions, d.triangles, {});
  EXPECT_EQ(s.degree(0), 6u);  // an interior node of a triangular lattice
  for (std::size_t k = 0; k < s.spring_count(); ++k) EXPECT_NEAR(s.rest[k], 1.0, 1e-12);
}
