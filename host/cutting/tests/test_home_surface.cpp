// Where a cut is drawn and where its new nodes rest (CutConfig::home_on_surface). A tool pressed into the
// tissue deforms the faces it cuts: they sink and shear sideways. With the default rule the cut follows the
// tool's path on the undeformed surface and every new node's home lies on that surface, so the incision
// relaxes back to it; with the literal reading of [0115] the path bends with the deformation and the homes
// stay where the tool pressed them.
#include <gtest/gtest.h>

#include <cmath>

#include "cut_test_util.hpp"
#include "hapticsim/mesh/generators.hpp"

namespace hapticsim::cutting::test {
namespace {

constexpr double kEdge = 0.01;  // the 10 x 10 grid on 0.1 m
constexpr double kPathY = 0.0043;

// A dent under the path: the nodes near it sink by up to 0.8 edges and shear by up to 0.4 edges across it.
Mesh pressed_grid() {
  const auto sf = mesh::make_grid(10, 10, 0.1, 0.1);
  Mesh m = mesh::build_mesh(sf.nodes, sf.faces, mesh::Material{});
  for (Index v = 0; v < m.node_count(); ++v) {
    const Vec3d h = m.home[v];
    const double dy = h.y - kPathY;
    const double g = std::exp(-dy * dy / (2 * (1.5 * kEdge) * (1.5 * kEdge)));
    m.position[v] = h + Vec3d{0.0, 0.4 * kEdge * g, -0.8 * kEdge * g};
  }
  return m;
}

double distance_to_segment(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
  const Vec3d ab = b - a;
  const double t = std::fmin(1.0, std::fmax(0.0, dot(p - a, ab) / dot(ab, ab)));
  return norm(p - (a + ab * t));
}

struct Stroke {
  std::size_t nodes_before = 0;
  Vec3d from{-0.0285, kPathY, 0.0}, to{0.0315, kPathY, 0.0};  // off the grid lines
};

// Draws the stroke with the tool 0.6 edges under the home surface, in 0.5 mm steps.
Stroke cut_along(Mesh& m, CutSession& s) {
  Stroke k;
  k.nodes_before = m.node_count();
  const Vec3d depth{0.0, 0.0, -0.6 * kEdge};
  Index start = kNone;
  for (Index f = 0; f < m.face_count() && start == kNone; ++f) {
    const auto& n = m.face_nodes[f];
    if (inside_tri(k.from, m.home[n[0]], m.home[n[1]], m.home[n[2]])) start = f;
  }
  EXPECT_NE(start, kNone);
  s.begin(start, k.from + depth);
  for (int i = 1; i <= 120; ++i) s.advance(k.from + (k.to - k.from) * (i / 120.0) + depth);
  s.end();
  return k;
}

TEST(HomeSurface, TheCutFollowsTheToolPathOnTheUndeformedSurfaceAndRestsThere) {
  Mesh m = pressed_grid();
  CutSession s(m);
  const Stroke k = cut_along(m, s);
  ASSERT_MESH_VALID(m);
  ASSERT_GT(m.node_count(), k.nodes_before + 8);
  double worst = 0;
  for (Index v = static_cast<Index>(k.nodes_before); v < m.node_count(); ++v) {
    if (m.node_spring[v] == kNone) continue;
    EXPECT_NEAR(m.home[v].z, 0.0, 1e-12) << "node " << v << " rests off the undeformed surface";
    worst = std::fmax(worst, distance_to_segment(m.home[v], k.from, k.to));
  }
  // The incision, in the home configuration, lies along the tool's path projected onto the surface.
  EXPECT_LE(worst, 0.25 * kEdge);
  EXPECT_NEAR(s.stats().length, norm(k.to - k.from), 0.15 * norm(k.to - k.from));
}

TEST(HomeSurface, TheLiteralRuleKeepsTheDentAndBendsThePathWithTheDeformation) {
  Mesh m = pressed_grid();
  CutConfig cfg;
  cfg.home_on_surface = false;
  CutSession s(m, cfg);
  const Stroke k = cut_along(m, s);
  ASSERT_MESH_VALID(m);
  double deepest = 0, worst = 0;
  for (Index v = static_cast<Index>(k.nodes_before); v < m.node_count(); ++v) {
    if (m.node_spring[v] == kNone) continue;
    deepest = std::fmax(deepest, -m.home[v].z);
    worst = std::fmax(worst, distance_to_segment(m.home[v], k.from, k.to));
  }
  EXPECT_GT(deepest, 0.5 * kEdge);  // the homes stay in the dent
  EXPECT_GT(worst, 0.25 * kEdge);   // and off the projected path
}

}  // namespace
}  // namespace hapticsim::cutting::test
