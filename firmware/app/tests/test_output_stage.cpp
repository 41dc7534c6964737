// The actuator boundary: NaN/Inf guard, clamp, slew, enable factor, in that order.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "app/output_stage.hpp"

namespace fw = hapticsim::fw;
using fw::Vec3f;

namespace {
constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
}  // namespace

TEST(OutputStage, NonFiniteRequestsNeverReachTheOutput) {
  fw::OutputStage s(fw::OutputLimits{5.0f, 1e6f, 1e-4f});
  s.step(Vec3f{1.0f, 1.0f, 1.0f}, 1.0f);
  const Vec3f bad[] = {{kNan, 0, 0}, {0, kInf, 0}, {0, 0, -kInf}, {kNan, kNan, kNan}};
  for (const Vec3f& b : bad) {
    const fw::OutputResult r = s.step(b, 1.0f);
    EXPECT_TRUE(r.rejected_non_finite);
    EXPECT_TRUE(std::isfinite(r.force.x) && std::isfinite(r.force.y) && std::isfinite(r.force.z));
    EXPECT_LE(hapticsim::core::norm(r.force), 5.0f);
  }
  EXPECT_EQ(s.non_finite_count(), 4u);
}

TEST(OutputStage, NonFiniteEnableMeansOff) {
  fw::OutputStage s(fw::OutputLimits{5.0f, 1e6f, 1e-4f});
  EXPECT_EQ(s.step(Vec3f{1.0f, 0, 0}, kNan).force, Vec3f{});
  EXPECT_EQ(s.step(Vec3f{1.0f, 0, 0}, 2.0f).force, Vec3f{});
  EXPECT_EQ(s.step(Vec3f{1.0f, 0, 0}, -1.0f).force, Vec3f{});
}

TEST(OutputStage, StiffStepIsClampedThenSlewLimited) {
  // A very stiff contact asks for 1e6 N in one tick: the output may only rise at the slew rate and never
  // beyond the limit.
  fw::OutputStage s(fw::OutputLimits{5.0f, 1000.0f, 1e-4f});  // 0.1 N per tick
  float prev = 0.0f;
  for (int i = 0; i < 100; ++i) {
    const fw::OutputResult r = s.step(Vec3f{0, 1e6f, 0}, 1.0f);
    EXPECT_LE(r.force.y - prev, 0.1f + 1e-5f);
    EXPECT_LE(r.force.y, 5.0f + 1e-5f);
    prev = r.force.y;
  }
  EXPECT_NEAR(prev, 5.0f, 1e-4f);
}

TEST(OutputStage, EnableScalesAfterSlewSoRampDownIsNotSlowed) {
  // Even with a very slow slew rate, enable = 0 gives zero output at once.
  fw::OutputStage s(fw::OutputLimits{5.0f, 100000.0f, 1e-4f});
  s.step(Vec3f{4.0f, 0, 0}, 1.0f);
  s.configure(fw::OutputLimits{5.0f, 1.0f, 1e-4f});
  EXPECT_NEAR(s.step(Vec3f{4.0f, 0, 0}, 0.5f).force.x, 2.0f, 1e-5f);
  EXPECT_EQ(s.step(Vec3f{4.0f, 0, 0}, 0.0f).force, Vec3f{});
}

TEST(OutputStage, TripZeroesImmediatelyAndRampsBackFromZero) {
  fw::OutputStage s(fw::OutputLimits{5.0f, 10000.0f, 1e-4f});  // 1 N per tick
  for (int i = 0; i < 10; ++i) s.step(Vec3f{0, 0, 4.0f}, 1.0f);
  s.trip();
  EXPECT_EQ(s.last_output(), Vec3f{});
  EXPECT_NEAR(s.step(Vec3f{0, 0, 4.0f}, 1.0f).force.z, 1.0f, 1e-5f);
}

TEST(ForceToDuty, SaturatesAndRejectsBrokenCalibration) {
  const float k[3] = {2.0f, 0.0f, 4.0f};
  const fw::AxisDuty d = fw::force_to_duty(Vec3f{1.0f, 3.0f, -100.0f}, k);
  EXPECT_NEAR(d.d[0], 0.5f, 1e-6f);
  EXPECT_EQ(d.d[1], 0.0f);  // zero N at full duty: that axis stays off
  EXPECT_EQ(d.d[2], -1.0f);
}
