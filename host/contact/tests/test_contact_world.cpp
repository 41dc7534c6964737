// The host contact world: contact events, the region patch, the techniques on the whole mesh,
// release to method 300 through the propagate seam, face changes while sliding, tools with several
// points and two tools on one mesh.
#include <gtest/gtest.h>

#include <cstdio>

#include "hapticsim/contact/contact_world.hpp"
#include "test_meshes.hpp"

namespace hc = hapticsim::core;
namespace hcn = hapticsim::contact;
using hcn::Vec3;

namespace {

hcn::SpringMesh grid(int n = 20) { return hcn::make_grid_mesh(n, n, 0.01, 0.0, 100.0, 10.0, 1e-3); }

hcn::SessionParams params(hc::Technique t) {
  hcn::SessionParams p;
  p.technique.technique = t;
  p.technique.max_iterations = 100;
  p.technique.tolerance = 1e-9;
  p.technique.relax.stop_displacement = 1e-10;
  return p;
}

const Vec3 kUp{0, 0, 1};

}  // namespace

TEST(ContactWorld, PressThenReleaseHandsTheDisplacedNodesToMethod300) {
  for (const auto tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace}) {
    hcn::SpringMesh mesh = grid();
    hcn::ContactWorld world(mesh);
    int calls = 0;
    std::size_t last_released = 0;
    world.set_propagate([&](std::span<const std::int32_t> d, hcn::SpringMesh&) {
      ++calls;
      last_released = d.size();
    });
    hcn::ToolPointSession s(params(tech));
    // Above the surface: no contact.
    auto r = world.tick(s, {0.103, 0.098, 0.002}, kUp, 1e-3);
    EXPECT_FALSE(r.in_contact);
    r = world.tick(s, {0.103, 0.098, -0.003}, kUp, 1e-3);
    ASSERT_TRUE(r.in_contact);
    EXPECT_TRUE(r.started);
    EXPECT_GT(r.out.normal, 0.0);
    EXPECT_TRUE(r.out.converged);
    EXPECT_GT(s.patch().node_count, 12);
    // The mesh itself was deformed (written back).
    double deepest = 0;
    for (const auto& p : mesh.position) deepest = std::min(deepest, p.z);
    EXPECT_LT(deepest, -0.001);
    r = world.tick(s, {0.103, 0.098, 0.001}, kUp, 1e-3);  // lift off
    EXPECT_FALSE(r.in_contact);
    EXPECT_TRUE(r.ended);
    EXPECT_GE(r.released.size(), 3u);
    EXPECT_EQ(last_released, r.released.size());
    EXPECT_GE(calls, 2);
    EXPECT_TRUE(s.constrained_nodes().empty());
  }
}

// Slide along the whole mesh: the contact face changes many times, each change re-centres the patch
// (freeing the previous constrained nodes) and the push face force stays continuous.
TEST(ContactWorld, SlidingAcrossManyFacesKeepsContactAndForce) {
  hcn::SpringMesh mesh = grid();
  hcn::ContactWorld world(mesh);
  hcn::SessionParams sp = params(hc::Technique::kPushFace);
  sp.technique.tolerance = 1e-7;  // far below the force changes measured; cheap under sanitizers
  sp.technique.relax.stop_displacement = 1e-9;
  hcn::ToolPointSession s(sp);
  std::int32_t last = -1;
  int changes = 0;
  double prev = -1, worst = 0, sum = 0, at_change = 0, inside = 0;
  const int steps = 640;
  for (int k = 0; k <= steps; ++k) {
    const double x = 0.05 + 0.08 * k / steps;
    const Vec3 tip{x, 0.071 + 0.02 * k / steps, -0.002};
    hcn::PointResult r;
    for (int it = 0; it < 4; ++it) {
      r = world.tick(s, tip, kUp, 1e-3);
      if (r.out.converged) break;
    }
    ASSERT_TRUE(r.in_contact) << k;
    const bool changed = last >= 0 && r.face != last;
    if (changed) ++changes;
    last = r.face;
    const double f = hc::norm(r.out.spring_force);
    if (prev >= 0) {
      worst = std::max(worst, std::fabs(f - prev));
      (changed ? at_change : inside) = std::max(changed ? at_change : inside, std::fabs(f - prev));
    }
    prev = f;
    sum += f;
  }
  const double frac = worst / (sum / (steps + 1));
  std::printf("[ sliding  ] whole mesh, step 1/80 spacing, %d face changes, largest |dF| / mean |F| = %.4f "
              "(at a face change %.2e N, inside a face %.2e N)\n", changes, frac, at_change, inside);
  EXPECT_GT(changes, 15);
  // The ring is rigid here (no physics callback), so re-centring the patch adds a little.
  EXPECT_LT(frac, 0.04);
  EXPECT_LT(at_change, 1.5 * inside);
}

// A grasper (two jaw points, [0014], [0085]) and a cautery (cutting tool) on one mesh.
TEST(ContactWorld, TwoToolsOneMesh) {
  hcn::SpringMesh mesh = grid(24);
  hcn::ContactWorld world(mesh);
  std::vector<hcn::ToolPointSession> grasper_pts;
  grasper_pts.emplace_back(params(hc::Technique::kStickyNode));
  grasper_pts.emplace_back(params(hc::Technique::kStickyNode));
  std::vector<hcn::ToolPointSession> cautery_pts;
  cautery_pts.emplace_back(params(hc::Technique::kPushFace));

  hc::Tool<double, 2> grasper;
  grasper.kind = hc::ToolKind::kGrasper;
  grasper.point_count = 2;
  grasper.axis = {0, 0, 1};
  hc::Tool<double, 1> cautery;
  cautery.kind = hc::ToolKind::kCuttingTool;
  cautery.axis = {0.1, 0, 1};
  ASSERT_TRUE(cautery.normalise().ok());

  auto place = [&](double depth_g, double depth_c) {
    grasper.points[0] = {0.052, 0.061, -depth_g};
    grasper.points[1] = {0.068, 0.061, -depth_g};
    cautery.points[0] = {0.171, 0.163, -depth_c};
  };
  place(0.002, 0.002);
  auto g = world.tick_tool<2>(grasper_pts, grasper, 1e-3);
  auto c = world.tick_tool<1>(cautery_pts, cautery, 1e-3);
  ASSERT_TRUE(g.any_contact);
  ASSERT_TRUE(c.any_contact);
  EXPECT_TRUE(g.points[0].in_contact && g.points[1].in_contact);
  EXPECT_NE(g.points[0].face, g.points[1].face);
  // The grasper's force is the sum over its points; each point pushes back.
  EXPECT_NEAR(g.force.z, g.points[0].out.force.z + g.points[1].out.force.z, 1e-12);
  EXPECT_GT(g.points[0].out.normal, 0);
  EXPECT_GT(g.points[1].out.normal, 0);
  EXPECT_FALSE(c.cut);
  // Hold the grasper; press the cautery past its cutting threshold.
  cautery.cut_threshold = c.normal * 2.0;
  place(0.002, 0.006);
  g = world.tick_tool<2>(grasper_pts, grasper, 1e-3);
  c = world.tick_tool<1>(cautery_pts, cautery, 1e-3);
  EXPECT_TRUE(c.cut);
  EXPECT_FALSE(g.cut);  // a grasper never cuts
  // Lift the cautery: its nodes are released, the grasper still holds its two sticky nodes.
  const auto held_before = grasper_pts[0].constrained_nodes();
  cautery.points[0].z = 0.01;
  c = world.tick_tool<1>(cautery_pts, cautery, 1e-3);
  EXPECT_FALSE(c.any_contact);
  EXPECT_FALSE(c.points[0].released.empty());
  g = world.tick_tool<2>(grasper_pts, grasper, 1e-3);
  EXPECT_TRUE(g.any_contact);
  EXPECT_EQ(grasper_pts[0].constrained_nodes(), held_before);
  EXPECT_NEAR(mesh.position[static_cast<std::size_t>(held_before[0])].z, -0.002, 1e-8);
}

TEST(ContactWorld, BadInputIsReportedNotCrashed) {
  hcn::SpringMesh mesh = grid(4);
  mesh.mass[7] = -1;
  try {
    hcn::ContactWorld w(mesh, "kidney.toml");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "kidney.toml: mass[7] = -1: expected finite > 0 (kg)");
  }
  mesh = grid(4);
  mesh.edge_params[3].ks = std::numeric_limits<double>::infinity();
  EXPECT_THROW(hcn::ContactWorld(mesh, "x"), std::invalid_argument);
  mesh = grid(4);
  hcn::ContactWorld w(mesh);
  hcn::ToolPointSession s;
  const auto r = w.tick(s, {std::numeric_limits<double>::quiet_NaN(), 0, 0}, kUp, 1e-3);
  EXPECT_FALSE(r.in_contact);
  EXPECT_EQ(r.out.status.field, hc::Field::kToolPoint);
  EXPECT_EQ(w.tick(s, {0.02, 0.02, -0.001}, {0, 0, 0}, 1e-3).out.status.field, hc::Field::kToolAxis);
  // A node of very high valence overflows the region patch: a clear error, not a crash.
  std::vector<Vec3> p{{0, 0, 0}};
  std::vector<hcn::Triangle> t;
  const int fan = 300;
  for (int k = 0; k < fan; ++k) p.push_back({std::cos(2 * M_PI * k / fan), std::sin(2 * M_PI * k / fan), 0});
  for (int k = 0; k < fan; ++k) t.push_back({0, 1 + k, 1 + (k + 1) % fan});
  hcn::SpringMesh m = hcn::make_spring_mesh(p, t, 10, 0, 1, 1e-3);
  hcn::ContactWorld fw(m);
  hcn::ToolPointSession fs;
  EXPECT_THROW(fw.tick(fs, {0.001, 0.0001, -0.001}, kUp, 1e-3), std::length_error);
}

// The patch the host builds for a regular mesh fits the board's default patch capacity.
TEST(ContactWorld, RegionPatchOfARegularMeshFitsTheBoardPatch) {
  hcn::SpringMesh mesh = grid(12);
  hcn::ContactWorld world(mesh);
  hcn::RegionPatch p;
  const int f = world.build_patch(2 * (6 * 12 + 6), p);
  ASSERT_GE(f, 0);
  EXPECT_EQ(p.face_id[f], 2 * (6 * 12 + 6));
  int free_nodes = 0;
  for (int i = 0; i < p.node_count; ++i) free_nodes += p.fixed[i] ? 0 : 1;
  EXPECT_GE(free_nodes, 9);  // the face and its level-one nodes
  EXPECT_LE(p.node_count, hc::Patch<float>::kMaxNodes);
  EXPECT_LE(p.spring_count, hc::Patch<float>::kMaxSprings);
  EXPECT_LE(p.face_count, hc::Patch<float>::kMaxFaces);
  // Every node neighbour of the contact face is in the patch (block 540 needs them).
  int around = 0;
  for (int g = 0; g < p.face_count; ++g) {
    int shared = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) shared += p.face_node[g][a] == p.face_node[f][b];
    around += shared > 0 && g != f;
  }
  EXPECT_EQ(around, 12);  // 3 edge neighbours + 9 node neighbours on this triangulation
}
