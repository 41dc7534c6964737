// Blocks 650/655: combination, normal component, the rendered force ([0095]), friction while sliding, cutting,
// force bar.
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
  // The normal component along the outward normal, plus friction (tangential by nature).
  EXPECT_NEAR(moving.force.x, moving.unit_normal.x * moving.normal + moving.friction.x, T(1e-6));
  EXPECT_NEAR(moving.force.y, moving.unit_normal.y * moving.normal + moving.friction.y, T(1e-6));
  EXPECT_NEAR(moving.force.z, moving.unit_normal.z * moving.normal + moving.friction.z, T(1e-6));
  // The whole vector rendered: the spring force plus the same friction.
  r.prm.rendering = hc::ForceRendering::kVector;
  const auto vector = r.tick(tip);
  EXPECT_NEAR(vector.force.x, vector.spring_force.x + vector.friction.x, T(1e-6));
  EXPECT_NEAR(vector.force.z, vector.spring_force.z + vector.friction.z, T(1e-6));
  EXPECT_LT(vector.friction.x, T(0));
}

TYPED_TEST(HapticForceTest, RenderedForceIsTheNormalComponentOrTheVector) {
  using T = TypeParam;
  const hc::Vec3<T> n{T(0), T(0.6), T(0.8)};
  const hc::Vec3<T> spring{T(1.5), T(-0.5), T(2)};
  const T fn = hc::normal_component(spring, n);
  const hc::Vec3<T> normal = hc::rendered_force(spring, n, fn, hc::ForceRendering::kNormal);
  EXPECT_NEAR(normal.x, T(0), T(1e-6));
  EXPECT_NEAR(normal.y, T(0.6) * T(1.3), T(1e-6));
  EXPECT_NEAR(normal.z, T(0.8) * T(1.3), T(1e-6));
  const hc::Vec3<T> vector = hc::rendered_force(spring, n, fn, hc::ForceRendering::kVector);
  EXPECT_EQ(vector.x, spring.x);
  EXPECT_EQ(vector.y, spring.y);
  EXPECT_EQ(vector.z, spring.z);
  EXPECT_EQ(hc::TechniqueParams<T>{}.rendering, hc::ForceRendering::kNormal);  // [0095] by default
  hc::TechniqueParams<T> bad;
  bad.rendering = static_cast<hc::ForceRendering>(2);
  EXPECT_FALSE(hc::validate(bad).ok());
}

// [0095]: a sticky-node press beside the node (the node sits on a face corner, the tool point inside the face)
// gives a net spring force with a large tangential part; the normal rendering leaves none of it, the vector
// rendering keeps it, and both have the same normal component. Under the default parameters and the boards' lean
// configuration alike (whose lean policy renders bit for bit the same: test_method600_lean.cpp).
TYPED_TEST(HapticForceTest, NormalOnlyForceHasNoTangentialPart) {
  using T = TypeParam;
  const T tol = std::is_same_v<T, float> ? T(1e-6) : T(1e-12);
  ht::GridSpec<T> g;
  g.home_ks = T(100);  // a press that the tissue pushes back on (home springs as stiff as the edges)
  for (const bool lean : {false, true}) {
    T normal_fn = T(0);
    for (const hc::ForceRendering how : {hc::ForceRendering::kNormal, hc::ForceRendering::kVector}) {
      ht::Rig<T> r(g);
      if (lean) r.prm = hc::lean_sticky_params<T>(2);
      r.prm.rendering = how;
      const auto tip = r.at(T(3.3), T(2.6), T(0.002));
      hc::ContactOutput<T> o;
      for (int k = 0; k < (lean ? 400 : 2); ++k) o = r.tick(tip);
      ASSERT_TRUE(o.status.ok());
      ASSERT_GT(o.normal, T(0.05)) << "lean " << lean;
      const hc::Vec3<T> t = o.force - o.unit_normal * hc::dot(o.force, o.unit_normal);
      const hc::Vec3<T> ts = o.spring_force - o.unit_normal * o.normal;
      EXPECT_GT(hc::norm(ts), T(0.5) * o.normal) << "the press must have a tangential spring force";
      EXPECT_NEAR(o.unit_normal.z, T(1), tol);  // the sheet's outward normal
      if (how == hc::ForceRendering::kNormal) {
        EXPECT_LE(hc::norm(t), tol * o.normal) << "lean " << lean;
        EXPECT_NEAR(hc::dot(o.force, o.unit_normal), o.normal, tol * o.normal);
        normal_fn = o.normal;
      } else {
        EXPECT_NEAR(hc::norm(t), hc::norm(ts), tol * hc::norm(ts)) << "lean " << lean;
        EXPECT_NEAR(o.normal, normal_fn, tol * o.normal);  // the same press, the same normal component
      }
    }
  }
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
