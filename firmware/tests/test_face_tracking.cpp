// Block 540 on the patch: current face first, then edge and node neighbours; home or current
// positions; contact ends when the tool point leaves the (home) surface.
#include "core/face_tracking.hpp"

#include <gtest/gtest.h>

#include "technique_rig.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

template <typename T>
class FaceTrackingTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(FaceTrackingTest, Scalars);

TYPED_TEST(FaceTrackingTest, FollowsNeighboursAndEndsAboveTheSurface) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::TestPatch<T> p;
  ht::add_grid(p, g);
  p.finalize();
  const hc::Vec3<T> axis{0, 0, T(1)};
  auto at = [&](T i, T j, T d) { return hc::Vec3<T>{i * g.spacing, j * g.spacing, -d}; };
  const int f0 = ht::grid_face_at(g, T(3.6) * g.spacing, T(3.2) * g.spacing);
  auto r = hc::track_face(p, f0, at(T(3.6), T(3.2), T(0.001)), axis, true, T(0), T(1));
  ASSERT_TRUE(r.hit);
  EXPECT_EQ(r.face, f0);
  EXPECT_FALSE(r.changed);
  // Edge neighbour (across the diagonal).
  r = hc::track_face(p, f0, at(T(3.2), T(3.6), T(0.001)), axis, true, T(0), T(1));
  ASSERT_TRUE(r.hit);
  EXPECT_TRUE(r.changed);
  EXPECT_EQ(r.face, ht::grid_face_at(g, T(3.2) * g.spacing, T(3.6) * g.spacing));
  // Node neighbour (shares only node (4, 4)).
  r = hc::track_face(p, f0, at(T(4.6), T(4.3), T(0.001)), axis, true, T(0), T(1));
  ASSERT_TRUE(r.hit);
  EXPECT_EQ(r.face, ht::grid_face_at(g, T(4.6) * g.spacing, T(4.3) * g.spacing));
  // Too far for block 540 alone; above the surface: no contact.
  EXPECT_FALSE(hc::track_face(p, f0, at(T(1.5), T(1.2), T(0.001)), axis, true, T(0), T(1)).hit);
  EXPECT_FALSE(hc::track_face(p, f0, at(T(3.6), T(3.2), -T(0.001)), axis, true, T(0), T(1)).hit);
  // track_contact falls back to the whole patch and reports the face change.
  const auto c = hc::track_contact(p, f0, at(T(1.5), T(1.2), T(0.001)), axis, false, T(1));
  EXPECT_TRUE(c.in_contact);
  EXPECT_TRUE(c.changed);
  EXPECT_FALSE(hc::track_contact(p, f0, at(T(1.5), T(1.2), -T(0.001)), axis, false, T(1)).in_contact);
}

TYPED_TEST(FaceTrackingTest, HomeOrCurrentPositionsPerTechnique) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  ht::Rig<T> r(g, hc::Technique::kPushFace);
  // Push the face around (3.5, 3.2) deep, then look at a point whose home face differs from the
  // face the axis crosses on the deformed mesh.
  for (int k = 0; k < 3; ++k) r.tick(r.at(T(3.7), T(3.2), T(0.006)));
  const auto probe = r.at(T(3.7), T(3.45), T(0.006));
  const auto home = hc::track_contact(r.p, r.face, probe, r.axis, false, T(1));
  const auto cur = hc::track_contact(r.p, r.face, probe, r.axis, true, T(1));
  ASSERT_TRUE(home.in_contact);
  ASSERT_TRUE(cur.in_contact);
  EXPECT_EQ(home.face, ht::grid_face_at(g, T(3.7) * g.spacing, T(3.45) * g.spacing));
  // The current test finds a face the deformed axis line really crosses.
  const int* fn = r.p.face_node[cur.face];
  EXPECT_TRUE(hc::intersect_line_triangle(probe, r.axis, r.p.pos[fn[0]], r.p.pos[fn[1]], r.p.pos[fn[2]], T(-1), T(1),
                                          hc::FaceSide::kAlongNormal).hit);
}
