// Equations (1)-(2) of [0055] as implemented in core/spring_force.hpp.
#include "core/spring_force.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace hc = hapticsim::core;

template <typename T>
class SpringForceTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(SpringForceTest, Scalars);

TYPED_TEST(SpringForceTest, StretchedSpringPullsTowardsTerminal) {
  using T = TypeParam;
  const hc::SpringParams<T> s{T(100), T(0), T(1)};
  T len{};
  const auto f = hc::spring_force<T>({0, 0, 0}, {T(1.5), 0, 0}, s, T(1.5), T(1e-3), &len);
  EXPECT_NEAR(len, T(1.5), T(1e-6));
  EXPECT_NEAR(f.x, T(50), T(1e-4));  // k_s (L - L_R) along +x
  EXPECT_EQ(f.y, T(0));
  EXPECT_EQ(f.z, T(0));
}

TYPED_TEST(SpringForceTest, CompressedSpringPushesAway) {
  using T = TypeParam;
  const hc::SpringParams<T> s{T(10), T(0), T(2)};
  const auto f = hc::spring_force<T>({0, 0, 0}, {0, T(1), 0}, s, T(1), T(1e-3));
  EXPECT_NEAR(f.y, T(-10), T(1e-5));
}

TYPED_TEST(SpringForceTest, DampingOpposesLengthening) {
  using T = TypeParam;
  // Spring at rest length but lengthening: the damper pulls the node towards the terminal.
  const hc::SpringParams<T> s{T(10), T(2), T(1)};
  const auto f = hc::spring_force<T>({0, 0, 0}, {T(1), 0, 0}, s, T(0.99), T(0.01));
  EXPECT_NEAR(f.x, T(2) * T(0.01) / T(0.01), T(1e-4));
}

TYPED_TEST(SpringForceTest, ZeroLengthHomeSpringGivesZeroNotNaN) {
  using T = TypeParam;
  const hc::SpringParams<T> s{T(1e7), T(5), T(0)};
  const hc::Vec3<T> p{T(0.25), T(-1), T(3)};
  const auto f = hc::spring_force<T>(p, p, s, T(0), T(1e-4));
  EXPECT_TRUE(hc::is_finite(f));
  EXPECT_EQ(f, (hc::Vec3<T>{}));
  // Subnormal separation: still no NaN or Inf.
  const hc::Vec3<T> q{p.x + std::numeric_limits<T>::denorm_min(), p.y, p.z};
  EXPECT_TRUE(hc::is_finite(hc::spring_force<T>(p, q, s, T(0), T(1e-4))));
}

TYPED_TEST(SpringForceTest, PowerLawIsOddInExtension) {
  using T = TypeParam;
  const hc::SpringParams<T> s{T(3), T(0), T(1)};
  const T dt = T(1e-3);
  const T stretched = hc::spring_scalar(s, T(1.5), T(1.5), dt, hc::ForceLaw::kPower, T(2));
  const T compressed = hc::spring_scalar(s, T(0.5), T(0.5), dt, hc::ForceLaw::kPower, T(2));
  EXPECT_NEAR(stretched, T(3) * T(0.25), T(1e-6));
  EXPECT_NEAR(compressed, -stretched, T(1e-6));
}
