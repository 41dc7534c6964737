// Blocks 650/655: combination, normal component, friction while sliding, cutting, force bar.
#include "core/haptic_force.hpp"

#include <gtest/gtest.h>

#include "technique_rig.hpp"

namespace hc = hapticsim::core;
namespace ht = hapticsim::core::testing;

template <typename T>
class HapticForceTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(HapticForceTest, Scalars);

TYPED_TEST(HapticForceTest, CombinationRules) {
  using T = TypeParam;
  const hc::Vec3<T> f[3] = {{0, 0, T(3)}, {0, 0, T(6)}, {0, 0, T(9)}};
  const T third[3] = {T(1) / T(3), T(1) / T(3), T(1) / T(3)};
  EXPECT_NEAR(hc::combine_forces(f, third, 3, hc::ForceCombine::kAverage).z, T(6), T(1e-5));
  EXPECT_NEAR(hc::combine_forces(f, third, 3, hc::ForceCombine::kSum).z, T(18), T(1e-5));
  // Barycentric at the centre equals the sum, at a vertex the single node.
  EXPECT_NEAR(hc::combine_forces(f, third, 3, hc::ForceCombine::kBarycentric).z, T(18), T(1e-4));
  const T vertex[3] = {0, T(1), 0};
  EXPECT_NEAR(hc::combine_forces(f, vertex, 3, hc::ForceCombine::kBarycentric).z, T(6), T(1e-5));
  // On an edge the third node does not count at all (continuity across the edge).
  const T edge[3] = {T(0.5), T(0.5), 0};
  const hc::Vec3<T> g[3] = {f[0], f[1], {T(100), 0, T(100)}};
  EXPECT_NEAR(hc::combine_forces(g, edge, 3, hc::ForceCombine::kBarycentric).z, T(9), T(1e-5));
}

TYPED_TEST(HapticForceTest, FrictionOpposesSlidingWithMuTimesNormalForce) {
  using T = TypeParam;
  const hc::Vec3<T> n{0, 0, T(1)};
  const auto f = hc::friction_force<T>({T(0.2), 0, T(-0.5)}, n, T(4), T(0.3), T(1e-4));
  EXPECT_LT(f.x, T(0));
  EXPECT_NEAR(f.x, -T(0.3) * T(4), T(1e-3));  // |v_t| >> v_eps: full Coulomb
  EXPECT_EQ(f.z, T(0));                        // no normal part
  EXPECT_EQ(hc::norm(hc::friction_force<T>({}, n, T(4), T(0.3), T(1e-4))), T(0));
  EXPECT_EQ(hc::norm(hc::friction_force<T>({T(1), 0, 0}, n, T(-4), T(0.3), T(1e-4))), T(0));  // not pressing
  // Regularised: continuous through zero speed.
  const auto slow = hc::friction_force<T>({T(1e-6), 0, 0}, n, T(4), T(0.3), T(1e-4));
  EXPECT_LT(std::fabs(slow.x), T(0.3) * T(4) * T(0.02));
}

TYPED_TEST(HapticForceTest, SlidingToolFeelsFaceFrictionInMethod600) {
  using T = TypeParam;
  ht::GridSpec<T> g;
  g.friction = T(0.4);
  ht::Rig<T> r(g, hc::Technique::kPushFace);
  const auto tip = r.at(T(3.3), T(2.6), T(0.003));
  auto still = r.tick(tip);
  still = r.tick(tip);
  EXPECT_EQ(hc::norm(still.friction), T(0));
  r.velocity = {T(0.05), 0, 0};
  const auto moving = r.tick(tip);
  EXPECT_LT(moving.friction.x, T(0));
  EXPECT_NEAR(-moving.friction.x, T(0.4) * moving.normal, T(0.4) * moving.normal * T(0.05));
  EXPECT_NEAR(moving.force.x, moving.spring_force.x + moving.friction.x, T(1e-6));
}

TYPED_TEST(HapticForceTest, CuttingToolCutsAboveThresholdAndFeedbackDrops) {
  using T = TypeParam;
  EXPECT_TRUE(hc::should_cut(true, T(1), T(1.5)));
  EXPECT_FALSE(hc::should_cut(false, T(1), T(1.5)));
  EXPECT_FALSE(hc::should_cut(true, T(0), T(1.5)));
  ht::GridSpec<T> g;
  ht::Rig<T> r(g);
  const auto tip = r.at(T(3.3), T(2.6), T(0.003));
  auto blunt = r.tick(tip);
  blunt = r.tick(tip);
  hc::ContactInput<T> in;
  in.face = r.face;
  const auto tr = hc::track_contact(r.p, r.face, tip, r.axis, false, T(1));
  for (int k = 0; k < 3; ++k) in.bary[k] = tr.bary[k];
  in.tool_point = tip;
  in.cutting_tool = true;
  in.cut_threshold = blunt.normal * T(0.5);
  const auto cut = hc::method600(r.p, r.st, in, r.prm);
  EXPECT_TRUE(cut.cut);
  EXPECT_NEAR(cut.force.z, blunt.force.z * r.prm.cut_feedback_scale, std::fabs(blunt.force.z) * T(1e-3));
  in.cut_threshold = blunt.normal * T(2);
  EXPECT_FALSE(hc::method600(r.p, r.st, in, r.prm).cut);
}

TYPED_TEST(HapticForceTest, ForceBarFraction) {
  using T = TypeParam;
  EXPECT_EQ(hc::force_bar_fraction(T(-1), T(5)), T(0));
  EXPECT_NEAR(hc::force_bar_fraction(T(2), T(5)), T(0.4), T(1e-6));
  EXPECT_EQ(hc::force_bar_fraction(T(7), T(5)), T(1));
  EXPECT_EQ(hc::force_bar_fraction(T(1), T(0)), T(0));
}
