// The running host's method 500 (SceneContact: host/contact's ContactSearch per object with the motion box of
// [0080]) against the brute force over every face of every object, on the example scenes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <vector>

#include "hapticsim/app/scene_contact.hpp"
#include "scene_fixture.hpp"

using namespace hapticsim;

namespace {

std::vector<std::span<const mesh::Vec3d>> views(const std::vector<std::vector<mesh::Vec3d>>& p) {
  return {p.begin(), p.end()};
}

std::vector<std::vector<mesh::Vec3d>> positions_of(const mesh::Scene& scene) {
  std::vector<std::vector<mesh::Vec3d>> pos;
  for (const auto& ob : scene.objects) pos.push_back(ob.mesh.position);
  return pos;
}

// Every face of every object: the nearest crossing (|t|) the axis leaves the surface through.
app::SceneHit brute(const mesh::Scene& scene, const std::vector<std::vector<mesh::Vec3d>>& pos, const mesh::Vec3d& p,
                    const mesh::Vec3d& axis, double reach, double approach) {
  app::SceneHit best;
  const mesh::Vec3d dir = axis * (1.0 / core::norm(axis));
  for (std::size_t o = 0; o < scene.objects.size(); ++o) {
    std::vector<contact::Triangle> tris;
    for (const auto& f : scene.objects[o].mesh.face_nodes) {
      tris.push_back({static_cast<std::int32_t>(f[0]), static_cast<std::int32_t>(f[1]), static_cast<std::int32_t>(f[2])});
    }
    const auto h = contact::find_contact_brute(contact::SurfaceView{pos[o], tris}, p, dir, reach, nullptr, approach);
    if (h.hit && (!best.hit || std::abs(h.t) < std::abs(best.t))) {
      best.hit = true;
      best.object = o;
      best.face = static_cast<mesh::Index>(h.face);
      best.t = h.t;
    }
  }
  return best;
}

}  // namespace

TEST(SceneContact, FindsTheFaceBelowTheToolOnlyWithinReachAndApproach) {
  const auto scene = mesh::load_scene(scene_path("default.toml"));
  auto pos = positions_of(scene);
  app::SceneContact search;
  search.build(scene, views(pos));
  const mesh::Vec3d up{0, 0, 1};
  const auto near = search.find({0.02, 0.021, 0.004}, up, 0.02, 0.006);
  ASSERT_TRUE(near.hit);
  EXPECT_NEAR(near.t, -0.004, 1e-9);  // 4 mm ahead of the free tool point
  EXPECT_NEAR(near.point.x, 0.02, 1e-12);
  const auto& m = scene.objects[0].mesh;
  const auto& f = m.face_nodes[near.face];
  double minx = 1, maxx = -1;
  for (auto v : f) {
    minx = std::min(minx, m.position[v].x);
    maxx = std::max(maxx, m.position[v].x);
  }
  EXPECT_LE(minx, 0.02);
  EXPECT_GE(maxx, 0.02);
  // Too far above, off the disc, a degenerate axis or point: no contact.
  EXPECT_FALSE(search.find({0.02, 0.021, 0.01}, up, 0.02, 0.006).hit);
  EXPECT_FALSE(search.find({0.2, 0.0, 0.001}, up, 0.02, 0.006).hit);
  EXPECT_FALSE(search.find({0.02, 0.02, 0.001}, {0, 0, 0}, 0.02, 0.006).hit);
  EXPECT_FALSE(search.find({std::nan(""), 0.02, 0.001}, up, 0.02, 0.006).hit);
  // Already pressed below the surface: found behind the point (towards the handle).
  const auto below = search.find({0.02, 0.021, -0.003}, up, 0.02, 0.006);
  ASSERT_TRUE(below.hit);
  EXPECT_NEAR(below.t, 0.003, 1e-9);
  // The tool axis pointing into the tissue sees the disc's back: the line leaves no face along it.
  EXPECT_FALSE(search.find({0.02, 0.021, 0.004}, {0, 0, -1}, 0.02, 0.006).hit);
}

TEST(SceneContact, SuggestedPointIsOnAnUpFacingSurfaceOfEveryExampleScene) {
  for (const char* name : {"default.toml", "grid.toml", "layered_organ.toml", "tetrahedron.toml", "organ_cm.toml"}) {
    const auto scene = mesh::load_scene(scene_path(name));
    auto pos = positions_of(scene);
    app::SceneContact search;
    search.build(scene, views(pos));
    const auto p = app::suggest_contact_point(scene);
    const auto hit = search.find(p + mesh::Vec3d{0, 0, 0.002}, {0, 0, 1}, 0.02, 0.006);
    ASSERT_TRUE(hit.hit) << name;
    EXPECT_NEAR(hit.t, -0.002, 1e-6) << name;
    // On a node: a mesh node's loaded position; mid-edge: halfway between two nodes of one face, on the surface too.
    const auto n = app::suggest_contact_point(scene, app::ContactKind::kNode);
    const auto& m = scene.objects[0].mesh;
    EXPECT_TRUE(std::any_of(m.position.begin(), m.position.end(), [&](const mesh::Vec3d& h) { return core::norm(h - n) == 0.0; }))
        << name;
    const auto e = app::suggest_contact_point(scene, app::ContactKind::kEdge);
    EXPECT_TRUE(std::any_of(m.face_nodes.begin(), m.face_nodes.end(), [&](const auto& f) {
      for (std::size_t k = 0; k < 3; ++k) {
        if (core::norm((m.position[f[k]] + m.position[f[(k + 1) % 3]]) * 0.5 - e) == 0.0) return true;
      }
      return false;
    })) << name;
  }
}

// The broad phase must pick exactly the face the brute force picks, for random tool points, axes and tool
// motions over every example scene, also after the nodes moved (within the drift bound) since the last refit.
TEST(SceneContact, BroadPhaseEqualsBruteForceOnEveryExampleSceneWithMotionAndDrift) {
  std::mt19937 rng(1234);
  for (const char* name : {"default.toml", "grid.toml", "layered_organ.toml", "tetrahedron.toml", "organ_cm.toml"}) {
    const auto scene = mesh::load_scene(scene_path(name));
    auto pos = positions_of(scene);
    mesh::Vec3d lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
    for (const auto& v : pos) {
      for (const auto& p : v) {
        lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
        hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
      }
    }
    app::SceneContact search(0.004);
    search.build(scene, views(pos));
    std::uniform_real_distribution<double> u(0.0, 1.0);
    auto random_point = [&] {
      return mesh::Vec3d{lo.x + (hi.x - lo.x) * u(rng), lo.y + (hi.y - lo.y) * u(rng), lo.z + (hi.z - lo.z) * u(rng)};
    };
    int hits = 0;
    double t = 0;
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        // Deform every node by up to 3.9 mm (within the 4 mm drift bound), no refit.
        std::uniform_real_distribution<double> d(-0.00225, 0.00225);
        for (auto& v : pos)
          for (auto& p : v) p = p + mesh::Vec3d{d(rng), d(rng), d(rng)};
      }
      for (int i = 0; i < 400; ++i) {
        const mesh::Vec3d p = random_point();
        // A tool history: the last sample some mm away 1 ms ago (fast and slow motions stretch the box).
        t += 1e-3;
        search.track_motion(p + mesh::Vec3d{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5} * 0.004, t - 1e-3);
        search.track_motion(p, t);
        mesh::Vec3d axis{u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5};
        if (i % 2 == 0) axis = {0, 0, 1};  // the usual vertical tool as well
        const auto ref = brute(scene, pos, p, axis, 0.02, 0.006);
        const auto got = search.find(p, axis, 0.02, 0.006);
        ASSERT_EQ(got.hit, ref.hit) << name << " query " << i << " pass " << pass;
        if (!ref.hit) continue;
        ++hits;
        EXPECT_EQ(got.object, ref.object) << name << " query " << i;
        EXPECT_EQ(got.face, ref.face) << name << " query " << i;
        EXPECT_DOUBLE_EQ(got.t, ref.t) << name << " query " << i;
      }
    }
    EXPECT_GT(hits, 20) << name << ": too few hits to compare";
  }
}

// The point of the broad phase: a query tests a few faces, not all of them; after a large position change,
// refit() makes it agree again.
TEST(SceneContact, BroadPhaseTestsFewFacesAndRefitFollowsLargeMoves) {
  const auto scene = mesh::load_scene(scene_path("default.toml"));
  auto pos = positions_of(scene);
  app::SceneContact search(0.001);
  search.build(scene, views(pos));
  const mesh::Vec3d p{0.012, -0.007, 0.003};
  const auto ref = brute(scene, pos, p, {0, 0, 1}, 0.02, 0.006);
  const auto got = search.find(p, {0, 0, 1}, 0.02, 0.006);
  ASSERT_TRUE(ref.hit);
  EXPECT_EQ(got.face, ref.face);
  EXPECT_GT(search.last_candidates(), 0u);
  EXPECT_LT(search.last_candidates(), scene.objects[0].mesh.face_count() / 4);
  // Lift the whole disc by 5 cm, far beyond the drift bound: the old grid no longer finds it, the refit one does.
  for (auto& q : pos[0]) q = q + mesh::Vec3d{0, 0, 0.05};
  const mesh::Vec3d p2 = p + mesh::Vec3d{0, 0, 0.05};
  ASSERT_TRUE(brute(scene, pos, p2, {0, 0, 1}, 0.02, 0.006).hit);
  EXPECT_FALSE(search.find(p2, {0, 0, 1}, 0.02, 0.006).hit);
  search.refit();
  const auto after = search.find(p2, {0, 0, 1}, 0.02, 0.006);
  ASSERT_TRUE(after.hit);
  EXPECT_EQ(after.face, ref.face);
}
