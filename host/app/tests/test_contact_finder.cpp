#include <gtest/gtest.h>

#include <cmath>

#include "hapticsim/app/contact_finder.hpp"
#include "scene_fixture.hpp"

using namespace hapticsim;

TEST(ContactFinder, FindsTheFaceBelowTheToolOnlyWithinReach) {
  const auto scene = mesh::load_scene(scene_path("default.toml"));
  const mesh::Vec3d up{0, 0, 1};
  const auto near = app::find_contact(scene.objects, {0.02, 0.021, 0.004}, up, 0.006, 0.02);
  ASSERT_TRUE(near.hit);
  EXPECT_NEAR(near.distance, 0.004, 1e-9);
  EXPECT_NEAR(near.point.x, 0.02, 1e-12);
  // The face contains the point (its x-y triangle holds it).
  const auto& m = scene.objects[0].mesh;
  const auto& f = m.face_nodes[near.face];
  double minx = 1, maxx = -1;
  for (auto v : f) { minx = std::min(minx, m.position[v].x); maxx = std::max(maxx, m.position[v].x); }
  EXPECT_LE(minx, 0.02);
  EXPECT_GE(maxx, 0.02);
  // Too far above, off the disc, a degenerate axis: no contact.
  EXPECT_FALSE(app::find_contact(scene.objects, {0.02, 0.021, 0.01}, up, 0.006, 0.02).hit);
  EXPECT_FALSE(app::find_contact(scene.objects, {0.2, 0.0, 0.001}, up, 0.006, 0.02).hit);
  EXPECT_FALSE(app::find_contact(scene.objects, {0.02, 0.02, 0.001}, {0, 0, 0}, 0.006, 0.02).hit);
  // Already pressed below the surface: found behind the point.
  const auto below = app::find_contact(scene.objects, {0.02, 0.021, -0.003}, up, 0.006, 0.02);
  ASSERT_TRUE(below.hit);
  EXPECT_NEAR(below.distance, -0.003, 1e-9);
}

TEST(ContactFinder, SuggestedPointIsOnAnUpFacingSurfaceOfEveryExampleScene) {
  for (const char* name : {"default.toml", "grid.toml", "layered_organ.toml", "tetrahedron.toml"}) {
    const auto scene = mesh::load_scene(scene_path(name));
    const auto p = app::suggest_contact_point(scene);
    const auto hit = app::find_contact(scene.objects, p + mesh::Vec3d{0, 0, 0.002}, {0, 0, 1}, 0.006, 0.02);
    ASSERT_TRUE(hit.hit) << name;
    EXPECT_NEAR(hit.distance, 0.002, 1e-6) << name;
  }
}
