#include <gtest/gtest.h>

#include <array>

#include "app/stack_guard.hpp"

namespace fw = hapticsim::fw;

TEST(StackGuard, PaintedRegionIsIntactAndUnused) {
  std::array<std::uint32_t, 64> s{};
  fw::stack_paint(s.data(), s.data() + s.size());
  EXPECT_TRUE(fw::stack_canary_intact(s.data(), s.size()));
  EXPECT_EQ(fw::stack_high_water_bytes(s.data(), s.size()), 0u);
}

TEST(StackGuard, HighWaterCountsFromTheLowestWrite) {
  std::array<std::uint32_t, 64> s{};
  fw::stack_paint(s.data(), s.data() + s.size());
  s[40] = 0;  // a frame reached word 40 (stack grows down from index 63)
  EXPECT_EQ(fw::stack_high_water_bytes(s.data(), s.size()), (64u - 40u) * 4u);
  EXPECT_TRUE(fw::stack_canary_intact(s.data(), s.size()));
}

TEST(StackGuard, TouchingAnyCanaryWordTrips) {
  for (std::size_t i = 0; i < fw::kCanaryWords; ++i) {
    std::array<std::uint32_t, 64> s{};
    fw::stack_paint(s.data(), s.data() + s.size());
    s[i] = fw::kStackPaint ^ 1u;
    EXPECT_FALSE(fw::stack_canary_intact(s.data(), s.size())) << i;
  }
  std::array<std::uint32_t, 64> s{};
  fw::stack_paint(s.data(), s.data() + s.size());
  s[fw::kCanaryWords] = 0;  // just above the canary: still intact
  EXPECT_TRUE(fw::stack_canary_intact(s.data(), s.size()));
}
