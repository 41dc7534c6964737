// Method 300 beyond the region patch through host/physics (PhysicsBridge): a press propagates past
// the patch, the whole-mesh force settles on the converged full-mesh reference (and below the
// rigid-ring force), and after the release the displaced nodes relax home with the energy falling.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hapticsim/contact/contact_world.hpp"
#include "hapticsim/contact/full_mesh_reference.hpp"
#include "hapticsim/contact/mesh_adapter.hpp"
#include "hapticsim/contact/physics_bridge.hpp"
#include "hapticsim/mesh/build.hpp"
#include "hapticsim/mesh/generators.hpp"
#include "hapticsim/physics/mesh_adapter.hpp"
#include "test_tissue.hpp"

namespace hc = hapticsim::core;
namespace hcn = hapticsim::contact;
namespace hm = hapticsim::mesh;
namespace hp = hapticsim::physics;

namespace {

hm::Mesh tissue(unsigned n = 16) { return hcn::testing::damped_grid_tissue(n); }
hcn::SessionParams converged(hc::Technique t) { return hcn::testing::converged_session(t); }

hp::PropagationConfig engine() {
  hp::PropagationConfig c;
  c.dt = 5e-4;  // well inside 2 sqrt(m / sum k) = 2 ms for these nodes
  c.integrator = hp::Integrator::kSymplecticEuler;
  c.groups[0].min_displacement = 1e-11;
  return c;
}

const hcn::Vec3 kUp{0, 0, 1};

}  // namespace

TEST(PhysicsBridge, PressPropagatesBeyondThePatchAndSettlesOnTheFullMeshForce) {
  const hm::Mesh m = tissue();
  const hcn::Vec3 tip{0.0012, 0.0009, -0.003};
  for (const auto tech : {hc::Technique::kStickyNode, hc::Technique::kShrinkFace, hc::Technique::kPushFace}) {
    // Rigid ring: no propagation.
    hcn::SpringMesh rigid_mesh = hcn::spring_mesh_from(m);
    hcn::ContactWorld rigid(rigid_mesh, m);
    hcn::ToolPointSession rs(converged(tech));
    hcn::PointResult rr;
    for (int k = 0; k < 3; ++k) rr = rigid.tick(rs, tip, kUp, 5e-4);
    ASSERT_TRUE(rr.in_contact);

    // Real propagation (method 300 through host/physics) for 0.2 s of ticks.
    hcn::SpringMesh mesh = hcn::spring_mesh_from(m);
    hcn::ContactWorld world(mesh, m);
    hcn::PhysicsBridge bridge(mesh, hp::from_mesh(m), engine());
    bridge.attach(world);
    hcn::ToolPointSession s(converged(tech));
    hcn::PointResult r;
    for (int k = 0; k < 400; ++k) r = world.tick(s, tip, kUp, 5e-4);
    ASSERT_TRUE(r.in_contact);
    // The wave left the patch: nodes outside it moved.
    std::vector<bool> in_patch(mesh.position.size(), false);
    for (int i = 0; i < s.patch().node_count; ++i) in_patch[static_cast<std::size_t>(s.patch().node_id[i])] = true;
    double outside = 0;
    for (std::size_t i = 0; i < mesh.position.size(); ++i)
      if (!in_patch[i]) outside = std::max(outside, hc::norm(mesh.position[i] - mesh.home[i]));
    EXPECT_GT(outside, 2e-5);

    // The converged full-mesh reference at the same tool point.
    hcn::SpringMesh ref_mesh = hcn::spring_mesh_from(m);
    hcn::ContactWorld ref_world(ref_mesh, m);
    hcn::FullMeshReference ref(ref_mesh, ref_world, hp::from_mesh(m));
    hcn::ToolPointSession qs(converged(tech));
    const hcn::ReferenceSample q = ref.sample(qs, tip, kUp, 5e-4);
    ASSERT_TRUE(q.converged);
    const double f_prop = hc::norm(r.out.force), f_rigid = hc::norm(rr.out.force), f_ref = hc::norm(q.point.out.force);
    std::printf("[ whole mesh ] %s: rigid ring %.5f N, method 300 propagation %.5f N, converged full mesh %.5f N "
                "(propagation/reference - 1 = %+.2e, rigid/reference = %.3f)\n",
                tech == hc::Technique::kStickyNode ? "sticky_node" : tech == hc::Technique::kShrinkFace ? "shrink_face" : "push_face",
                f_rigid, f_prop, f_ref, f_prop / f_ref - 1, f_rigid / f_ref);
    // Letting the ring move makes the tissue softer: the rigid ring over-estimates the force.
    EXPECT_GT(f_rigid, 1.02 * f_ref);
    EXPECT_NEAR(f_prop, f_ref, 2e-3 * f_ref);
  }
}

TEST(PhysicsBridge, ReleasedNodesRelaxHomeThroughMethod300WithFallingEnergy) {
  const hm::Mesh m = tissue();
  hcn::SpringMesh mesh = hcn::spring_mesh_from(m);
  hcn::ContactWorld world(mesh, m);
  hcn::PhysicsBridge bridge(mesh, hp::from_mesh(m), engine());
  bridge.attach(world);
  hcn::ToolPointSession s(converged(hc::Technique::kShrinkFace));
  hcn::PointResult r;
  for (int k = 0; k < 200; ++k) r = world.tick(s, {0.0012, 0.0009, -0.004}, kUp, 5e-4);
  ASSERT_TRUE(r.in_contact);
  r = world.tick(s, {0.0012, 0.0009, 0.002}, kUp, 5e-4);  // lift off
  ASSERT_TRUE(r.ended);
  ASSERT_GE(r.released.size(), 3u);
  EXPECT_TRUE(world.held_nodes().empty());
  // Method 300 from the released nodes ([0106]): energy falls (within the guard's 2 % allowance for
  // the explicit scheme's sampled energy) and every node comes home. 2 s of steps: equation (1)'s
  // damping acts only on changes of length, so a node circling its home at constant home-spring
  // length (excited by the lateral pull of the press) is damped only through its edge springs and the
  // last micrometres take long; the bound is 1 % of the press depth.
  const double e0 = bridge.energy();
  ASSERT_GT(e0, 0);
  double prev = e0;
  int steps = 0, rises = 0;
  while (steps < 4000 && bridge.step()) {
    ++steps;
    const double e = bridge.energy();
    if (e > prev * 1.02 + 1e-18) ++rises;
    prev = std::min(prev, e);
  }
  EXPECT_EQ(rises, 0);
  EXPECT_LT(bridge.energy(), 1e-3 * e0);
  double worst = 0;
  for (std::size_t i = 0; i < mesh.position.size(); ++i) worst = std::max(worst, hc::norm(mesh.position[i] - mesh.home[i]));
  std::printf("[ release  ] %zu nodes released, %d steps of method 300 (2 s), energy %.3e J -> %.3e J, max |p - home| = "
              "%.2e m (press 4 mm)\n", r.released.size(), steps, e0, bridge.energy(), worst);
  EXPECT_LT(worst, 4e-5);
  for (std::size_t i = 0; i < mesh.position.size(); ++i) ASSERT_EQ(mesh.position[i], bridge.system().position[i]) << i;
  // The contact search sees the relaxed surface again.
  world.refit();
  r = world.tick(s, {0.0012, 0.0009, -0.001}, kUp, 5e-4);
  EXPECT_TRUE(r.in_contact);
}

// Sliding with real propagation (one host step of method 300 per tick, the board's loop): the face
// changes re-centre the patch on a ring the physics has moved, so the force must stay as continuous
// at a face change as inside a face.
TEST(PhysicsBridge, SlidingWithPropagationKeepsTheForceContinuousAtFaceChanges) {
  const hm::Mesh m = tissue(12);
  hcn::SpringMesh mesh = hcn::spring_mesh_from(m);
  hcn::ContactWorld world(mesh, m);
  hcn::PhysicsBridge bridge(mesh, hp::from_mesh(m), engine());
  bridge.attach(world);
  hcn::SessionParams sp = converged(hc::Technique::kPushFace);
  sp.technique.tolerance = 1e-9;
  sp.technique.relax.stop_displacement = 1e-10;
  hcn::ToolPointSession s(sp);
  for (int k = 0; k <= 100; ++k) ASSERT_TRUE(world.tick(s, {-0.0102, 0.0013, -0.002 * std::min(k, 20) / 20}, kUp, 5e-4).out.status.ok());
  const int steps = 320;  // 1/80 cell per tick: 2 cm in 0.16 s (12.5 cm/s)
  double prev = -1, at_change = 0, inside = 0, sum = 0;
  int changes = 0;
  std::int32_t last = -1;
  for (int k = 1; k <= steps; ++k) {
    const auto r = world.tick(s, {-0.0102 + 0.02 * k / steps, 0.0013 + 0.004 * k / steps, -0.002}, kUp, 5e-4);
    ASSERT_TRUE(r.in_contact) << k;
    const double f = hc::norm(r.out.force);
    const bool changed = last >= 0 && r.face != last;
    changes += changed ? 1 : 0;
    if (prev >= 0) (changed ? at_change : inside) = std::max(changed ? at_change : inside, std::fabs(f - prev));
    last = r.face;
    prev = f;
    sum += f;
  }
  const double mean = sum / steps;
  std::printf("[ sliding  ] push_face with method 300 propagation, 1/80 cell per tick, %d face changes: largest |dF| / "
              "mean |F| = %.4f (at a face change %.4f, inside a face %.4f)\n",
              changes, std::max(at_change, inside) / mean, at_change / mean, inside / mean);
  EXPECT_GE(changes, 8);
  EXPECT_LT(std::max(at_change, inside) / mean, 0.05);
  EXPECT_LT(at_change, 1.25 * inside + 1e-3 * mean);
}

// A grasper's two jaws through the bridge: each jaw's constrained nodes stay held while the other
// jaw's tick propagates, and releasing one jaw leaves the other's held.
TEST(PhysicsBridge, TwoToolPointsKeepEachOthersConstrainedNodesHeld) {
  const hm::Mesh m = tissue(20);
  hcn::SpringMesh mesh = hcn::spring_mesh_from(m);
  hcn::ContactWorld world(mesh, m);
  hcn::PhysicsBridge bridge(mesh, hp::from_mesh(m), engine());
  bridge.attach(world);
  hcn::ToolPointSession a(converged(hc::Technique::kStickyNode)), b(converged(hc::Technique::kStickyNode));
  const hcn::Vec3 ta{-0.0101, 0.0004, -0.002}, tb{0.0098, -0.0003, -0.002};
  for (int k = 0; k < 50; ++k) {
    ASSERT_TRUE(world.tick(a, ta, kUp, 5e-4).in_contact);
    ASSERT_TRUE(world.tick(b, tb, kUp, 5e-4).in_contact);
  }
  const auto held_a = a.constrained_nodes();
  ASSERT_EQ(held_a.size(), 1u);
  EXPECT_EQ(world.held_nodes().size(), 2u);
  EXPECT_LT(hc::norm(mesh.position[static_cast<std::size_t>(held_a[0])] - ta), 1e-9);
  const auto rb = world.tick(b, {0.0098, -0.0003, 0.003}, kUp, 5e-4);
  EXPECT_TRUE(rb.ended);
  for (int k = 0; k < 100; ++k) bridge.step();
  EXPECT_EQ(world.held_nodes().size(), 1u);
  EXPECT_LT(hc::norm(mesh.position[static_cast<std::size_t>(held_a[0])] - ta), 1e-9);  // still held by jaw a
}

TEST(PhysicsBridge, MismatchedSystemIsAClearError) {
  const hm::Mesh m = tissue(4);
  hcn::SpringMesh mesh = hcn::spring_mesh_from(tissue(5));
  EXPECT_THROW(hcn::PhysicsBridge(mesh, hp::from_mesh(m), engine()), hp::PhysicsError);
  hcn::SpringMesh bad = hcn::spring_mesh_from(m);
  bad.mass[3] = 0;
  try {
    (void)hcn::spring_system_from(bad, "liver.json");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "liver.json: mass[3] = 0: expected finite > 0 (kg)");
  }
}
