// Block 520 bounding box ([0080]): follows the motion history.
#include "core/motion_box.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace hc = hapticsim::core;

template <typename T>
class MotionBoxTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(MotionBoxTest, Scalars);

TYPED_TEST(MotionBoxTest, AtRestIsTheBaseCube) {
  using T = TypeParam;
  hc::MotionBoxParams<T> prm;
  const hc::Vec3<T> p{T(1), T(2), T(3)};
  const auto b = hc::motion_box(p, hc::Vec3<T>{}, prm);
  EXPECT_NEAR(b.hi.x - b.lo.x, T(2) * prm.base_half_extent, T(1e-6));
  EXPECT_NEAR(b.hi.z - b.lo.z, T(2) * prm.base_half_extent, T(1e-6));
  EXPECT_TRUE(b.contains(p));
}

TYPED_TEST(MotionBoxTest, LongerAlongMotionAndLargerWhenFast) {
  using T = TypeParam;
  hc::MotionBoxParams<T> prm;
  hc::MotionHistory<T> h;
  const T dt = T(1e-3);
  for (int k = 0; k < 20; ++k) h.update({T(0.001) * static_cast<T>(k), T(0), T(0)}, dt);  // 1 m/s along +x
  ASSERT_GT(h.velocity.x, T(0.9));
  const auto slow = hc::motion_box(h.last, h.velocity * T(0.1), prm);
  const auto fast = hc::motion_box(h.last, h.velocity, prm);
  // Reaches further ahead than behind.
  EXPECT_GT(fast.hi.x - h.last.x, h.last.x - fast.lo.x);
  // Longer in x than across.
  EXPECT_GT(fast.hi.x - fast.lo.x, fast.hi.y - fast.lo.y);
  // Faster: larger in every direction.
  EXPECT_GT(fast.hi.y - fast.lo.y, slow.hi.y - slow.lo.y);
  EXPECT_GT(fast.hi.x - fast.lo.x, slow.hi.x - slow.lo.x);
  // The next tool point (one tick ahead) is inside.
  EXPECT_TRUE(fast.contains(h.last + h.velocity * dt));
}

TYPED_TEST(MotionBoxTest, NonFiniteVelocityFallsBackToTheBaseCube) {
  using T = TypeParam;
  hc::MotionBoxParams<T> prm;
  const T inf = std::numeric_limits<T>::infinity();
  const auto b = hc::motion_box(hc::Vec3<T>{}, hc::Vec3<T>{inf, T(0), T(0)}, prm);
  EXPECT_NEAR(b.hi.x, prm.base_half_extent, T(1e-6));
}
