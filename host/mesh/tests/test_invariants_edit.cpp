// The invariants checker catches every kind of corruption it claims to, and edge splits (the first
// topology edit a cut needs) keep the invariants on interior and boundary edges.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "hapticsim/mesh/edit.hpp"
#include "hapticsim/mesh/invariants.hpp"
#include "hapticsim/mesh/stats.hpp"
#include "random_meshes.hpp"

namespace hm = hapticsim::mesh;
using hm::Index;

namespace {

hm::Mesh grid() {
  const hm::Surface s = hm::make_grid(4, 3, 1, 1);
  return hm::build_mesh(s.nodes, s.faces, {});
}

bool reports(const hm::Mesh& m, const std::string& needle) {
  for (const hm::Issue& i : hm::check_invariants(m)) {
    EXPECT_EQ(i.kind, hm::IssueKind::kBrokenInvariant);
    if (hm::format_issue(i, {}).find(needle) != std::string::npos) return true;
  }
  return false;
}

TEST(Invariants, CleanMeshesPass) {
  std::mt19937 rng(3);
  for (int i = 0; i < 20; ++i) {
    const hm::Surface s = hm::testing::random_surface(rng);
    EXPECT_TRUE(hm::check_invariants(hm::build_mesh(s.nodes, s.faces, {})).empty());
  }
}

TEST(Invariants, DetectsCorruption) {
  {
    hm::Mesh m = grid();
    m.mass.pop_back();
    EXPECT_TRUE(reports(m, "mass = size"));
  }
  {
    hm::Mesh m = grid();
    m.hs_next[0] = m.hs_next[1];
    EXPECT_FALSE(hm::check_invariants(m).empty());
    EXPECT_TRUE(reports(m, "prev(next)"));
  }
  {
    hm::Mesh m = grid();
    m.hs_origin[4] = static_cast<Index>(m.node_count() + 3);
    EXPECT_TRUE(reports(m, "origin"));
  }
  {
    hm::Mesh m = grid();
    m.hs_face[m.face_spring[2]] = 3;  // a face loop member pointing at another face
    EXPECT_TRUE(reports(m, "face"));
  }
  {
    hm::Mesh m = grid();
    m.face_nodes[1] = {m.face_nodes[1][1], m.face_nodes[1][2], m.face_nodes[1][0]};  // rotated against face_spring
    EXPECT_TRUE(reports(m, "corner 0"));
  }
  {
    hm::Mesh m = grid();
    // A boundary node storing an interior half-spring: the rotation still works, but the contract breaks.
    Index v = 0;
    m.node_spring[v] = hm::next_around_node(m, m.node_spring[v]);
    EXPECT_TRUE(reports(m, "is interior"));
  }
  {
    // A face with no half-springs left (e.g. a cut that forgot to delete it) and its loop re-labelled.
    hm::Mesh m = grid();
    const auto hs = hm::face_springs(m, 0);
    for (Index h : hs) m.hs_face[h] = 1;
    EXPECT_TRUE(reports(m, "have it as left face"));
  }
  {
    hm::Mesh m = grid();
    m.ks[3] = 0.0;
    EXPECT_TRUE(reports(m, "ks 0"));
  }
  {
    hm::Mesh m = grid();
    m.rest_length[2] = std::nan("");
    EXPECT_TRUE(reports(m, "rest length"));
  }
  {
    hm::Mesh m = grid();
    m.position[5].x = std::numeric_limits<double>::infinity();
    EXPECT_TRUE(reports(m, "non-finite"));
  }
  {
    hm::Mesh m = grid();
    m.hs_face[0] = hm::kNone;
    m.hs_face[1] = hm::kNone;
    EXPECT_TRUE(reports(m, "no face on either side"));
  }
}

TEST(Edit, SplitInteriorEdge) {
  hm::Mesh m = grid();
  // Find an interior half-spring.
  Index h = 0;
  while (hm::is_boundary_edge(m, hm::edge_of(h))) h += 2;
  const Index a = m.hs_origin[h], b = hm::terminal_node(m, h);
  const double rest = m.rest_length[hm::edge_of(h)];
  const hm::MeshStats before = hm::compute_stats(m);
  const Index w = hm::split_edge(m, h, 0.25, 2e-3);
  ASSERT_TRUE(hm::check_invariants(m).empty());
  const hm::MeshStats after = hm::compute_stats(m);
  EXPECT_EQ(after.nodes, before.nodes + 1);
  EXPECT_EQ(after.edges, before.edges + 3);
  EXPECT_EQ(after.faces, before.faces + 2);
  EXPECT_EQ(after.euler_characteristic, before.euler_characteristic);
  EXPECT_EQ(after.boundary_edges, before.boundary_edges);
  EXPECT_DOUBLE_EQ(m.mass[w], 2e-3);
  EXPECT_NEAR(norm(m.home[w] - (m.home[a] * 0.75 + m.home[b] * 0.25)), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.rest_length[hm::edge_of(h)], 0.25 * rest);
  std::vector<Index> nb;
  hm::node_neighbours(m, w, nb);
  EXPECT_EQ(nb.size(), 4u);
  EXPECT_FALSE(hm::is_boundary_node(m, w));
}

TEST(Edit, SplitBoundaryEdgeBothDirections) {
  for (int side = 0; side < 2; ++side) {
    hm::Mesh m = grid();
    Index e = 0;
    while (!hm::is_boundary_edge(m, e)) ++e;
    Index h = hm::half_of(e);
    if (hm::is_boundary_half(m, h) != (side == 0)) h ^= 1u;  // split from the boundary side, then the face side
    const hm::MeshStats before = hm::compute_stats(m);
    const Index w = hm::split_edge(m, h, 0.5, 1e-3);
    ASSERT_TRUE(hm::check_invariants(m).empty()) << "side " << side;
    const hm::MeshStats after = hm::compute_stats(m);
    EXPECT_EQ(after.boundary_edges, before.boundary_edges + 1);
    EXPECT_EQ(after.boundary_loops, 1u);
    EXPECT_EQ(after.faces, before.faces + 1);
    EXPECT_TRUE(hm::is_boundary_node(m, w));
  }
}

TEST(Edit, ManyRandomSplitsOnRandomMeshesKeepInvariants) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 15; ++trial) {
    const hm::Surface s = hm::testing::random_surface(rng);
    hm::Mesh m = hm::build_mesh(s.nodes, s.faces, {});
    const long chi = hm::compute_stats(m).euler_characteristic;
    for (int i = 0; i < 30; ++i) {
      const Index h = std::uniform_int_distribution<Index>(0, static_cast<Index>(m.half_spring_count() - 1))(rng);
      const double t = std::uniform_real_distribution<double>(0.1, 0.9)(rng);
      (void)hm::split_edge(m, h, t, 1e-3);
    }
    const std::vector<hm::Issue> issues = hm::check_invariants(m);
    ASSERT_TRUE(issues.empty()) << hm::format_issue(issues.front(), {});
    EXPECT_EQ(hm::compute_stats(m).euler_characteristic, chi);
    // The mesh is still a valid input: rebuild it from its own arrays.
    EXPECT_NO_THROW((void)hm::build_mesh(m.home, m.face_nodes, {}));
  }
}

TEST(Edit, SplitRejectsBadArguments) {
  hm::Mesh m = grid();
  EXPECT_THROW((void)hm::split_edge(m, static_cast<Index>(m.half_spring_count()), 0.5, 1e-3), std::out_of_range);
  EXPECT_THROW((void)hm::split_edge(m, 0, 0.0, 1e-3), std::invalid_argument);
  EXPECT_THROW((void)hm::split_edge(m, 0, 1.0, 1e-3), std::invalid_argument);
  EXPECT_TRUE(hm::check_invariants(m).empty());
}

}  // namespace
