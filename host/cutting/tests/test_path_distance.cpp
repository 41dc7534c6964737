// The cut follows the tool: in the home configuration the cut polyline (CutSession::path(), the points its new
// edges join) lies within 0.25 mean edge lengths of the tool's path projected on the surface (Hausdorff distance),
// for straight and curved strokes and for strokes that start on a node or on an edge.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "cut_test_util.hpp"
#include "hapticsim/cutting/path_distance.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace hapticsim::cutting::test {
namespace {

TEST(PathDistance, HausdorffOfPolylines) {
  const std::vector<Vec3d> a{{0, 0, 0}, {1, 0, 0}}, b{{0, 0.1, 0}, {1, 0.1, 0}};
  EXPECT_NEAR(hausdorff_distance(a, b, 0.01), 0.1, 1e-12);
  // A polyline that goes out and back is far from the segment at its turning point only.
  const std::vector<Vec3d> c{{0, 0, 0}, {0.5, 0.3, 0}, {1, 0, 0}};
  EXPECT_NEAR(hausdorff_distance(a, c, 0.001), 0.3, 1e-9);
  // Directed parts differ: the longer segment's far end is 0.5 from the shorter one.
  const std::vector<Vec3d> d{{0, 0, 0}, {0.5, 0, 0}};
  EXPECT_NEAR(hausdorff_distance(a, d, 0.01), 0.5, 1e-12);
  // A cut that stops halfway along the tool's path does not stray from it, but the path goes 0.5 beyond the cut.
  EXPECT_NEAR(directed_distance(d, a, 0.01), 0.0, 1e-12);
  EXPECT_NEAR(directed_distance(a, d, 0.01), 0.5, 1e-12);
  EXPECT_TRUE(std::isinf(directed_distance({}, a, 0.01)));
  EXPECT_NEAR(distance_to_polyline({2, 0, 0}, a), 1.0, 1e-12);
  EXPECT_TRUE(std::isinf(hausdorff_distance(a, {}, 0.01)));
}

// A 10 x 10 grid on 0.1 m (edges 1 cm and their diagonals).
Mesh grid() {
  const auto sf = mesh::make_grid(10, 10, 0.1, 0.1);
  return mesh::build_mesh(sf.nodes, sf.faces, mesh::Material{});
}

Index face_at(const Mesh& m, const Vec3d& p) {
  Index best = kNone;
  double worst_best = -1;
  for (Index f = 0; f < m.face_count(); ++f) {
    const auto& n = m.face_nodes[f];
    // The face whose smallest barycentric coordinate of p is largest: p inside (or on its boundary).
    const Vec3d a = m.home[n[0]], b = m.home[n[1]], c = m.home[n[2]];
    const double area = cross(b - a, c - a).z;
    const double l0 = cross(b - p, c - p).z / area, l1 = cross(c - p, a - p).z / area, l2 = 1 - l0 - l1;
    const double w = std::fmin(l0, std::fmin(l1, l2));
    if (w > worst_best) {
      worst_best = w;
      best = f;
    }
  }
  return best;
}

// Cuts along tool(t), t in [0, 1], in 0.25 mm steps; returns the Hausdorff distance in mean edge lengths.
double cut_along(const std::function<Vec3d(double)>& tool) {
  Mesh m = grid();
  const double edge = mean_home_edge_length(m);
  CutSession s(m);
  const Vec3d from = tool(0);
  s.begin(face_at(m, from), from);
  std::vector<Vec3d> path{from};
  const int steps = 400;
  for (int i = 1; i <= steps; ++i) {
    const Vec3d p = tool(static_cast<double>(i) / steps);
    path.push_back(p);
    s.advance(p);
  }
  EXPECT_TRUE(s.active()) << "the stroke stays inside the grid";
  s.end();
  EXPECT_TRUE(mesh::check_invariants(m).empty());
  EXPECT_GT(s.stats().transitions, 5u);
  return hausdorff_distance(s.path(), path, 0.01 * edge) / edge;
}

TEST(PathDistance, AStraightStrokeIsCutWithinAQuarterEdge) {
  const Vec3d a{-0.0285, 0.0043, 0}, b{0.0315, 0.0211, 0};
  EXPECT_LE(cut_along([&](double t) { return a + (b - a) * t; }), 0.25);
}

TEST(PathDistance, ACurvedStrokeIsCutWithinAQuarterEdge) {
  // A half circle of radius 2.7 cm around a point off the grid lines.
  EXPECT_LE(cut_along([](double t) {
              const double ang = 3.14159265358979323846 * (0.1 + 0.8 * t);
              return Vec3d{0.0013 + 0.027 * std::cos(ang), -0.0121 + 0.027 * std::sin(ang), 0};
            }),
            0.25);
}

TEST(PathDistance, AStrokeFromANodeIsCutWithinAQuarterEdge) {
  const Mesh m = grid();
  const Vec3d a = m.home[m.face_nodes[face_at(m, {0.0013, 0.0017, 0})][0]];  // a grid node
  const Vec3d b = a + Vec3d{0.031, 0.017, 0};
  EXPECT_LE(cut_along([&](double t) { return a + (b - a) * t; }), 0.25);
}

TEST(PathDistance, AStrokeFromAnEdgeIsCutWithinAQuarterEdge) {
  const Mesh m = grid();
  const auto& n = m.face_nodes[face_at(m, {-0.0113, 0.0047, 0})];
  const Vec3d a = (m.home[n[0]] + m.home[n[1]]) * 0.5;  // an edge's midpoint
  const Vec3d b = a + Vec3d{0.027, -0.021, 0};
  EXPECT_LE(cut_along([&](double t) { return a + (b - a) * t; }), 0.25);
}

}  // namespace
}  // namespace hapticsim::cutting::test
