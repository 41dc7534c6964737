// Robustness of CutSession: cuts through nodes and along edges, tiny moves, reversals, open
// boundaries, cutting a region twice, slivers, a cut that separates the mesh, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "cut_test_util.hpp"
#include "hapticsim/cutting/error.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace hapticsim::cutting::test {
namespace {

// 6 x 4 cells of 1 cm on [-3, 3] x [-2, 2] cm.
Mesh grid(double kr = 1.0) {
  const auto s = mesh::make_grid(6, 4, 0.06, 0.04);
  mesh::Material mat;
  mat.kr = kr;
  return mesh::build_mesh(s.nodes, s.faces, mat);
}

Index face_at(const Mesh& m, const Vec3d& p) {
  for (Index f = 0; f < m.face_count(); ++f) {
    const auto& n = m.face_nodes[f];
    if (inside_tri(p, m.position[n[0]], m.position[n[1]], m.position[n[2]])) return f;
  }
  return kNone;
}

// Connected pieces of the mesh, counted through faces sharing an edge.
std::size_t pieces(const Mesh& m) {
  std::vector<char> seen(m.face_count(), 0);
  std::size_t count = 0;
  for (Index f0 = 0; f0 < m.face_count(); ++f0) {
    if (seen[f0]) continue;
    ++count;
    std::vector<Index> stack{f0};
    seen[f0] = 1;
    while (!stack.empty()) {
      const Index f = stack.back();
      stack.pop_back();
      for (Index g : mesh::edge_neighbour_faces(m, f))
        if (g != kNone && !seen[g]) {
          seen[g] = 1;
          stack.push_back(g);
        }
    }
  }
  return count;
}

void cut_path(Mesh& m, const std::vector<Vec3d>& path, CutSession& s) {
  const Index f = face_at(m, path[0]);
  ASSERT_NE(f, kNone);
  s.begin(f, path[0]);
  ASSERT_MESH_VALID(m);
  for (std::size_t i = 1; i < path.size(); ++i) {
    s.advance(path[i]);
    ASSERT_MESH_VALID(m);
  }
  s.end();
  ASSERT_MESH_VALID(m);
}

TEST(Robustness, CutExactlyThroughNodesAndAlongEdges) {
  Mesh m = grid();
  CutSession s(m);
  // From inside a cell through the grid nodes (0,0) and (1,0) cm, then along the grid line y = 0.
  cut_path(m, {v2(-0.005, 0.004), v2(0.0, 0.0), v2(0.01, 0.0), v2(0.02, 0.0), v2(0.025, 0.003)}, s);
  EXPECT_GT(s.stats().transitions, 2u);
}

TEST(Robustness, VeryShortSegmentsMoveOnlyTheTip) {
  Mesh m = grid();
  CutSession s(m);
  const Vec3d p0 = v2(0.0021, 0.0013);
  s.begin(face_at(m, p0), p0);
  s.advance(v2(-0.004, 0.0013));  // into a neighbour
  ASSERT_EQ(s.phase(), Phase::kCutting);
  const std::size_t nodes = m.node_count(), faces = m.face_count();
  for (int i = 1; i <= 1000; ++i) {
    EXPECT_EQ(s.advance(v2(-0.004 + 1e-9 * i, 0.0013)), 0u);
  }
  EXPECT_EQ(m.node_count(), nodes);
  EXPECT_EQ(m.face_count(), faces);
  EXPECT_NEAR(m.position[s.tip()].x, -0.004 + 1e-6, 1e-3);
  ASSERT_MESH_VALID(m);
}

TEST(Robustness, ToolReversingInsideAFace) {
  Mesh m = grid();
  CutSession s(m);
  const Vec3d a = v2(0.0021, 0.0013), b = v2(-0.0021, 0.0013);
  std::vector<Vec3d> path{a};
  for (int i = 0; i < 20; ++i) {  // zig-zag inside one cell and back and forth across its edge
    path.push_back(i % 2 ? a : b);
    path.push_back(v2(-0.0025 + 0.0001 * i, 0.0015));
  }
  cut_path(m, path, s);
}

TEST(Robustness, CutAcrossAndAlongTheOpenBoundary) {
  Mesh m = grid();
  CutSession s(m);
  const Vec3d p0 = v2(0.0021, -0.0147);
  s.begin(face_at(m, p0), p0);
  s.advance(v2(0.0021, -0.03));  // off the bottom edge (y = -2 cm)
  ASSERT_MESH_VALID(m);
  EXPECT_EQ(s.phase(), Phase::kOffMesh);
  EXPECT_EQ(s.advance(v2(0.01, 0.0)), 0u);  // nothing more once off the mesh
  s.end();
  // Along the boundary itself, node to node.
  CutSession t(m);
  cut_path(m, {v2(-0.0155, -0.0185), v2(-0.02, -0.02), v2(-0.01, -0.02), v2(0.0, -0.02), v2(0.0, -0.015)}, t);
}

TEST(Robustness, CuttingTheSameRegionTwice) {
  Mesh m = grid();
  CutSession s(m);
  cut_path(m, {v2(-0.0243, 0.0031), v2(0.0243, 0.0031)}, s);
  cut_path(m, {v2(-0.0243, 0.0029), v2(0.0243, 0.0029)}, s);      // alongside, just below
  cut_path(m, {v2(0.0012, -0.0171), v2(0.0012, 0.0171)}, s);      // across both
  cut_path(m, {v2(0.0052, 0.0171), v2(-0.0052, -0.0171)}, s);
}

TEST(Robustness, SliversAreAvoidedBySnapping) {
  Mesh m = grid();
  CutSession s(m);
  const std::size_t n0 = m.node_count();
  // Crossing x = 0 cm at 0.5 % of a cell from the node (0, 0): goes through the node, no new node there.
  cut_path(m, {v2(-0.0043, 0.0003), v2(0.0043, -0.00005)}, s);
  for (Index v = static_cast<Index>(n0); v < m.node_count(); ++v) {
    const Vec3d p = m.home[v];
    for (Index c = 0; c < n0; ++c) {
      const double d = norm(p - m.home[c]);
      EXPECT_TRUE(d < 1e-12 || d > 0.05 * 0.01) << "new node " << v << " " << d << " m from node " << c;
    }
  }
}

TEST(Robustness, CutSeparatingAPieceKeepsBothValid) {
  Mesh m = grid();
  ASSERT_EQ(pieces(m), 1u);
  CutSession s(m);
  // From the left boundary (x = -3 cm) to the right one, slightly wavy.
  cut_path(m, {v2(-0.0299, 0.0033), v2(-0.01, 0.0041), v2(0.01, 0.0027), v2(0.035, 0.0037)}, s);
  EXPECT_EQ(pieces(m), 2u);
  // Each piece on its own is a valid mesh: rebuilt from its faces alone, it passes the builder's
  // full validation (manifold, oriented, no unused node) and the invariants checker.
  std::vector<int> comp(m.face_count(), -1);
  for (Index f0 = 0; f0 < m.face_count(); ++f0) {
    if (comp[f0] >= 0) continue;
    const int id = comp[f0] = f0 == 0 ? 0 : 1;
    std::vector<Index> stack{f0};
    while (!stack.empty()) {
      const Index f = stack.back();
      stack.pop_back();
      for (Index g : mesh::edge_neighbour_faces(m, f))
        if (g != kNone && comp[g] < 0) {
          comp[g] = id;
          stack.push_back(g);
        }
    }
  }
  for (int id = 0; id < 2; ++id) {
    std::vector<Index> local(m.node_count(), kNone);
    std::vector<Vec3d> nodes;
    std::vector<mesh::Triangle> tris;
    for (Index f = 0; f < m.face_count(); ++f) {
      if (comp[f] != id) continue;
      mesh::Triangle t{};
      for (std::size_t c = 0; c < 3; ++c) {
        const Index v = m.face_nodes[f][c];
        if (local[v] == kNone) {
          local[v] = static_cast<Index>(nodes.size());
          nodes.push_back(m.position[v]);
        }
        t[c] = local[v];
      }
      tris.push_back(t);
    }
    ASSERT_FALSE(tris.empty());
    Mesh piece;
    ASSERT_NO_THROW(piece = mesh::build_mesh(nodes, tris, mesh::Material{})) << "piece " << id;
    EXPECT_MESH_VALID(piece);
  }
}

TEST(Robustness, BadInputIsAClearError) {
  Mesh m = grid();
  CutSession s(m);
  auto message = [&](auto&& fn) {
    try {
      fn();
    } catch (const CutError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] { s.begin(10000, v2(0, 0)); }).find("begin() face 10000"), std::string::npos);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message([&] { s.begin(0, {nan, 0, 0}); }).find("non-finite"), std::string::npos);
  s.begin(0, m.position[m.face_nodes[0][0]] * 0.4 + m.position[m.face_nodes[0][1]] * 0.3 +
                 m.position[m.face_nodes[0][2]] * 0.3);
  EXPECT_NE(message([&] { s.begin(0, v2(0, 0)); }).find("running cut"), std::string::npos);
  EXPECT_EQ(s.advance({nan, nan, nan}), 0u);  // a NaN tool point is ignored
  s.end();
  EXPECT_MESH_VALID(m);
  EXPECT_NE(message([&] { CutSession bad(m, CutConfig{.snap = 0.7}); }).find("cut.snap"), std::string::npos);
  EXPECT_NE(message([&] { CutSession bad(m, CutConfig{.tip_margin = 0.0}); }).find("cut.tip_margin"),
            std::string::npos);
}

TEST(Robustness, CutThatNeverLeavesItsStartFaceChangesNothing) {
  Mesh m = grid();
  const Mesh before = m;
  CutSession s(m);
  const Vec3d p = v2(0.0021, 0.0013);
  s.begin(face_at(m, p), p);
  s.advance(v2(0.0022, 0.0012));
  s.end();
  EXPECT_EQ(m.face_nodes, before.face_nodes);
  EXPECT_EQ(m.node_count(), before.node_count());
}

TEST(Robustness, CostPerStepIsLocal) {
  // A transition touches only the faces around the crossing: the face count grows by a small
  // constant per transition, whatever the mesh size.
  for (unsigned n : {8u, 64u}) {
    const auto sf = mesh::make_grid(n, n, 0.08, 0.08);
    Mesh m = mesh::build_mesh(sf.nodes, sf.faces, mesh::Material{});
    CutSession s(m);
    const double y = 0.3 * 0.08 / n;
    const Vec3d a = v2(-0.02 + 0.13 * 0.08 / n, y);
    s.begin(face_at(m, a), a);
    s.advance(v2(0.02, y));
    s.end();
    ASSERT_MESH_VALID(m);
    ASSERT_GT(s.stats().transitions, 0u);
    EXPECT_LE(static_cast<double>(s.stats().faces_created) / static_cast<double>(s.stats().transitions), 4.0);
    EXPECT_LE(static_cast<double>(s.stats().nodes_created) / static_cast<double>(s.stats().transitions), 4.0);
  }
}

}  // namespace
}  // namespace hapticsim::cutting::test
