// MeshPhysics on the layered organ ([0130]): its two surfaces are one body, a press on the outer surface moves
// the inner one through the connectors, each node's connector load is the connector in series with the far
// node's home spring, and an object's views and rebuilds keep its own node numbering; a rebuild of
// one layer keeps the other layer's state and motion.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "hapticsim/app/mesh_physics.hpp"
#include "scene_fixture.hpp"

using namespace hapticsim;

namespace {

double max_move(std::span<const mesh::Vec3d> pos, const std::vector<mesh::Vec3d>& home) {
  double m = 0;
  for (std::size_t i = 0; i < pos.size(); ++i) m = std::max(m, core::norm(pos[i] - home[i]));
  return m;
}

}  // namespace

TEST(MeshPhysics, LayeredOrganPropagatesAsOneBodyAndThePressReachesTheInnerLayer) {
  mesh::Scene scene = mesh::load_scene(scene_path("layered_organ.toml"));
  ASSERT_EQ(scene.objects.size(), 2u);
  ASSERT_FALSE(scene.connector_springs.empty());
  app::MeshPhysics ph(scene);
  EXPECT_EQ(ph.body_count(), 1u);
  EXPECT_EQ(ph.offset(0), 0u);
  EXPECT_EQ(ph.offset(1), scene.objects[0].mesh.node_count());
  ASSERT_EQ(ph.positions(1).size(), scene.objects[1].mesh.node_count());
  const auto inner_home = scene.objects[1].mesh.home;
  // Press the outer node nearest the +z pole 3 mm inwards and hold it.
  const auto& outer = scene.objects[0].mesh;
  std::uint32_t top = 0;
  for (std::uint32_t i = 0; i < outer.node_count(); ++i)
    if (outer.home[i].z > outer.home[top].z) top = i;
  const std::vector<std::uint32_t> held{top};
  const std::vector<mesh::Vec3d> at{outer.home[top] + mesh::Vec3d{0, 0, -0.003}};
  for (int k = 0; k < 200; ++k) ph.propagate(0, held, at);
  EXPECT_NEAR(ph.positions(0)[top].z, at[0].z, 1e-12);
  EXPECT_GT(max_move(ph.positions(1), inner_home), 1e-5) << "the inner layer did not move";
  // The view of object 1 is its own numbering: syncing it writes its mesh, not the outer one's.
  ph.sync_mesh(1);
  EXPECT_GT(max_move(scene.objects[1].mesh.position, inner_home), 1e-5);
}

TEST(MeshPhysics, ConnectorLoadIsTheConnectorInSeriesWithTheFarHomeSpring) {
  mesh::Scene scene = mesh::load_scene(scene_path("layered_organ.toml"));
  app::MeshPhysics ph(scene);
  std::vector<double> expect(scene.objects[0].mesh.node_count(), 0.0);
  for (const auto& c : scene.connector_springs) {
    ASSERT_EQ(c.object_a, 0u);
    const double kh = scene.objects[1].mesh.home_ks[c.node_b];
    expect[c.node_a] += c.ks * kh / (c.ks + kh);
  }
  const auto& load = ph.connector_load(0);
  ASSERT_EQ(load.ks.size(), expect.size());
  for (std::size_t i = 0; i < expect.size(); ++i) EXPECT_NEAR(load.ks[i], expect[i], 1e-12) << i;
  EXPECT_GT(*std::max_element(load.ks.begin(), load.ks.end()), 0.0);
}

TEST(MeshPhysics, SeparateObjectsStaySeparateBodies) {
  mesh::Scene scene = mesh::load_scene(scene_path("default.toml"));
  app::MeshPhysics ph(scene);
  EXPECT_EQ(ph.body_count(), scene.objects.size());
  for (std::size_t o = 0; o < scene.objects.size(); ++o) {
    EXPECT_EQ(ph.offset(o), 0u);
    for (const double k : ph.connector_load(o).ks) EXPECT_EQ(k, 0.0);
  }
}

TEST(MeshPhysics, RebuildOfAGrownLayerKeepsTheOtherLayersStateAndMotion) {
  mesh::Scene scene = mesh::load_scene(scene_path("layered_organ.toml"));
  app::MeshPhysics ph(scene);
  auto& outer = scene.objects[0].mesh;
  const std::vector<std::uint32_t> held{0};
  const std::vector<mesh::Vec3d> at{outer.home[0] * 0.95};
  for (int k = 0; k < 30; ++k) ph.propagate(0, held, at);
  ph.release(0);
  (void)ph.body(0).prop->step();  // released: the layers relax on the following steps
  const std::uint32_t inner_base = ph.offset(1);
  std::size_t inner_moving = 0;
  for (const std::uint32_t n : ph.body(0).prop->active_nodes()) inner_moving += n >= inner_base ? 1 : 0;
  ASSERT_GT(inner_moving, 0u) << "the inner layer should still be relaxing";
  const std::vector<mesh::Vec3d> inner_pos(ph.positions(1).begin(), ph.positions(1).end());
  std::vector<mesh::Vec3d> inner_vel(inner_pos.size());
  for (std::size_t i = 0; i < inner_vel.size(); ++i) inner_vel[i] = ph.body(1).sys.velocity[inner_base + i];
  // The outer layer grows by one node (as a cut adds them) and is rebuilt; the caller syncs the others first.
  ph.sync_mesh(0);
  ph.sync_mesh(1);
  outer.position.push_back(outer.home[0]);
  outer.home.push_back(outer.home[0]);
  outer.velocity.push_back({});
  outer.mass.push_back(outer.mass[0]);
  outer.home_ks.push_back(outer.home_ks[0]);
  outer.home_kd.push_back(outer.home_kd[0]);
  outer.node_spring.push_back(mesh::kNone);
  ASSERT_TRUE(ph.stale(0));
  ph.rebuild(0, {});
  EXPECT_FALSE(ph.stale(0));
  EXPECT_EQ(ph.offset(1), inner_base + 1);
  const auto pos = ph.positions(1);
  ASSERT_EQ(pos.size(), inner_pos.size());
  for (std::size_t i = 0; i < pos.size(); ++i) {
    EXPECT_EQ(pos[i], inner_pos[i]) << i;
    EXPECT_EQ(ph.body(1).sys.velocity[ph.offset(1) + i], inner_vel[i]) << i;
  }
  std::size_t still = 0;
  for (const std::uint32_t n : ph.body(0).prop->active_nodes()) still += n >= ph.offset(1) ? 1 : 0;
  EXPECT_EQ(still, inner_moving) << "the inner layer's motion stopped at the rebuild";
}
