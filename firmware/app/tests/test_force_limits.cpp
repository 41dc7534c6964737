// Magnitude clamp and slew-rate limit: the vector keeps its direction, the step is bounded by rate * dt.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>

#include "app/force_clamp.hpp"
#include "app/slew_limiter.hpp"

namespace fw = hapticsim::fw;
using fw::Vec3f;

TEST(ForceClamp, BelowLimitIsUntouched) {
  const Vec3f f{1.0f, -2.0f, 0.5f};
  EXPECT_EQ(fw::clamp_magnitude(f, 5.0f), f);
}

TEST(ForceClamp, AboveLimitKeepsDirection) {
  const Vec3f f{30.0f, 40.0f, 0.0f};  // |f| = 50
  const Vec3f c = fw::clamp_magnitude(f, 5.0f);
  EXPECT_NEAR(hapticsim::core::norm(c), 5.0f, 1e-5f);
  EXPECT_NEAR(c.x, 3.0f, 1e-5f);
  EXPECT_NEAR(c.y, 4.0f, 1e-5f);
}

TEST(ForceClamp, HugeForcesNearFloatMaxDoNotOverflow) {
  // |f|^2 would overflow to inf without the pre-scaling; the direction must survive.
  const Vec3f f{FLT_MAX, FLT_MAX, -FLT_MAX};
  const Vec3f c = fw::clamp_magnitude(f, 2.0f);
  ASSERT_TRUE(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z));
  EXPECT_NEAR(hapticsim::core::norm(c), 2.0f, 1e-5f);
  EXPECT_NEAR(c.x, 2.0f / std::sqrt(3.0f), 1e-5f);
  EXPECT_NEAR(c.z, -2.0f / std::sqrt(3.0f), 1e-5f);
}

TEST(ForceClamp, TinyForcesAndZeroAreExact) {
  EXPECT_EQ(fw::clamp_magnitude(Vec3f{}, 1.0f), Vec3f{});
  const Vec3f tiny{FLT_TRUE_MIN, 0.0f, -FLT_TRUE_MIN};
  EXPECT_EQ(fw::clamp_magnitude(tiny, 1.0f), tiny);
}

TEST(ForceClamp, BothSidesOfTheFastPathRangeAgree) {
  // The clamp takes |f|^2 directly for components in [2^-60, 2^60] and pre-scales outside: on either side of
  // both edges the clamped vector has the limit's length and f's direction, and an unclamped f is returned as is.
  for (const float a : {0x1p60f, std::nextafter(0x1p60f, 0.0f), 0x1p-60f, std::nextafter(0x1p-60f, 1.0f)}) {
    const Vec3f f{a, -0.5f * a, 0.25f * a};
    const float nf = std::sqrt(1.0f + 0.25f + 0.0625f) * a;
    for (const float limit : {0.5f * nf, 2.0f * nf, 1.0f, 1e30f}) {
      const Vec3f c = fw::clamp_magnitude(f, limit);
      if (nf <= limit) {
        EXPECT_EQ(c, f) << "a=" << a << " limit=" << limit;
      } else {
        EXPECT_NEAR(hapticsim::core::norm(c) / limit, 1.0f, 1e-6f) << "a=" << a << " limit=" << limit;
        EXPECT_NEAR(c.y / c.x, -0.5f, 1e-6f);
        EXPECT_NEAR(c.z / c.x, 0.25f, 1e-6f);
      }
    }
  }
}

TEST(ForceClamp, FastRangeTestIsTheTwoFloatCompares) {
  // The clamp's bit-pattern range test against (a < 2^60 && a > 2^-60) on the values it sees (non-negative:
  // an abs value) and a few it must refuse, around both edges.
  const float lim = std::numeric_limits<float>::infinity();
  const float vals[] = {0.0f, FLT_TRUE_MIN, FLT_MIN, 0x1p-61f, std::nextafter(0x1p-60f, 0.0f), 0x1p-60f,
                        std::nextafter(0x1p-60f, 1.0f), 1e-10f, 1.0f, 5.0f, 1e10f, std::nextafter(0x1p60f, 0.0f),
                        0x1p60f, std::nextafter(0x1p60f, lim), 0x1p61f, FLT_MAX, lim,
                        std::numeric_limits<float>::quiet_NaN()};
  int inside = 0;
  for (const float a : vals) {
    EXPECT_EQ(fw::in_fast_clamp_range(a), a < 0x1p60f && a > 0x1p-60f) << a;
    inside += fw::in_fast_clamp_range(a) ? 1 : 0;
  }
  EXPECT_EQ(inside, 6);
}

TEST(ForceClamp, BrokenLimitMeansNoForce) {
  const Vec3f f{1.0f, 1.0f, 1.0f};
  EXPECT_EQ(fw::clamp_magnitude(f, 0.0f), Vec3f{});
  EXPECT_EQ(fw::clamp_magnitude(f, -3.0f), Vec3f{});
  EXPECT_EQ(fw::clamp_magnitude(f, NAN), Vec3f{});
  EXPECT_EQ(fw::clamp_magnitude(f, INFINITY), Vec3f{});
}

TEST(SlewLimiter, StepBecomesRampOfBoundedRate) {
  fw::SlewLimiter s(0.1f);
  Vec3f prev{};
  int ticks = 0;
  while (!(s.output() == Vec3f{0.0f, 0.0f, 2.0f}) && ticks < 1000) {
    const Vec3f out = s.step(Vec3f{0.0f, 0.0f, 2.0f});
    EXPECT_LE(hapticsim::core::norm(out - prev), 0.1f + 1e-6f) << "tick " << ticks;
    prev = out;
    ++ticks;
  }
  EXPECT_GE(ticks, 20);  // 2 N at 0.1 N/tick cannot take fewer than 20 ticks
  EXPECT_LE(ticks, 21);
}

TEST(SlewLimiter, DirectionReversalAtConstantMagnitudeIsLimited) {
  fw::SlewLimiter s(10.0f);
  s.step(Vec3f{1.0f, 0.0f, 0.0f});
  s.set_max_step(0.5f);
  const Vec3f out = s.step(Vec3f{-1.0f, 0.0f, 0.0f});
  EXPECT_NEAR(out.x, 0.5f, 1e-6f);
}

TEST(SlewLimiter, ResetStartsFromZero) {
  fw::SlewLimiter s(100.0f);
  s.step(Vec3f{3.0f, 0.0f, 0.0f});
  s.reset();
  s.set_max_step(1.0f);
  EXPECT_NEAR(s.step(Vec3f{3.0f, 0.0f, 0.0f}).x, 1.0f, 1e-6f);
}
