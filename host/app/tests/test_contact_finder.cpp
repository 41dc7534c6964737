#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <vector>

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

namespace {

std::vector<std::span<const mesh::Vec3d>> views(const std::vector<std::vector<mesh::Vec3d>>& p) {
  return {p.begin(), p.end()};
}

}  // namespace

// The broad phase must pick exactly the face the brute force picks, for random tool points and axes
// over every example scene, also after the nodes moved (less than the drift bound) since the snapshot.
TEST(ContactFinder, BroadPhaseEqualsBruteForceOnEveryExampleSceneAndAfterDrift) {
  std::mt19937 rng(1234);
  for (const char* name : {"default.toml", "grid.toml", "layered_organ.toml", "tetrahedron.toml"}) {
    const auto scene = mesh::load_scene(scene_path(name));
    std::vector<std::vector<mesh::Vec3d>> pos;
    mesh::Vec3d lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
    for (const auto& ob : scene.objects) {
      pos.push_back(ob.mesh.position);
      for (const auto& p : ob.mesh.position) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
      }
    }
    app::ContactFinder finder(0.004);
    finder.build(scene.objects, views(pos));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    auto random_point = [&] {
      return mesh::Vec3d{lo.x + (hi.x - lo.x) * u(rng), lo.y + (hi.y - lo.y) * u(rng), lo.z + (hi.z - lo.z) * u(rng)};
    };
    int hits = 0;
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        // Deform every node by up to 3.9 mm (within the 4 mm drift bound), no refit.
        std::uniform_real_distribution<double> d(-0.00225, 0.00225);
        for (auto& v : pos)
          for (auto& p : v) p = p + mesh::Vec3d{d(rng), d(rng), d(rng)};
      }
      for (int i = 0; i < 400; ++i) {
        const mesh::Vec3d p = random_point();
        mesh::Vec3d axis{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5};
        if (i % 2 == 0) axis = {0, 0, 1};  // the usual vertical tool as well
        const auto ref = app::find_contact(scene.objects, views(pos), p, axis, 0.006, 0.02);
        const auto got = finder.find(scene.objects, views(pos), p, axis, 0.006, 0.02);
        ASSERT_EQ(got.hit, ref.hit) << name << " query " << i << " pass " << pass;
        if (!ref.hit) continue;
        ++hits;
        EXPECT_EQ(got.object, ref.object) << name << " query " << i;
        EXPECT_EQ(got.face, ref.face) << name << " query " << i;
        EXPECT_DOUBLE_EQ(got.distance, ref.distance) << name << " query " << i;
      }
    }
    EXPECT_GT(hits, 20) << name << ": too few hits to compare";
  }
}

// The point of the broad phase: a query tests a few faces, not all of them; and after a topology or
// a large position change, rebuild()/refit() make it agree again.
TEST(ContactFinder, BroadPhaseTestsFewFacesAndRefitFollowsLargeMoves) {
  const auto scene = mesh::load_scene(scene_path("default.toml"));
  std::vector<std::vector<mesh::Vec3d>> pos{scene.objects[0].mesh.position};
  app::ContactFinder finder(0.001);
  finder.build(scene.objects, views(pos));
  const mesh::Vec3d p{0.012, -0.007, 0.003};
  const auto ref = app::find_contact(scene.objects, views(pos), p, {0, 0, 1}, 0.006, 0.02);
  const auto got = finder.find(scene.objects, views(pos), p, {0, 0, 1}, 0.006, 0.02);
  ASSERT_TRUE(ref.hit);
  EXPECT_EQ(got.face, ref.face);
  EXPECT_GT(finder.last_candidates(), 0u);
  EXPECT_LT(finder.last_candidates(), scene.objects[0].mesh.face_count() / 4);
  // Lift the whole disc by 5 cm, far beyond the drift bound: the old snapshot no longer finds it,
  // the refit one does.
  for (auto& q : pos[0]) q = q + mesh::Vec3d{0, 0, 0.05};
  const mesh::Vec3d p2 = p + mesh::Vec3d{0, 0, 0.05};
  ASSERT_TRUE(app::find_contact(scene.objects, views(pos), p2, {0, 0, 1}, 0.006, 0.02).hit);
  EXPECT_FALSE(finder.find(scene.objects, views(pos), p2, {0, 0, 1}, 0.006, 0.02).hit);
  finder.refit(0, pos[0]);
  const auto after = finder.find(scene.objects, views(pos), p2, {0, 0, 1}, 0.006, 0.02);
  ASSERT_TRUE(after.hit);
  EXPECT_EQ(after.face, ref.face);
}
