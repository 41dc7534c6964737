#include <gtest/gtest.h>

#include "app/heartbeat.hpp"

namespace fw = hapticsim::fw;

TEST(Heartbeat, DueEveryPeriodStartingOnTheFirstTick) {
  fw::Heartbeat h(4);
  int due = 0;
  for (int i = 0; i < 40; ++i) {
    const bool d = h.tick();
    EXPECT_EQ(d, i % 4 == 0) << i;
    due += d ? 1 : 0;
  }
  EXPECT_EQ(due, 10);
}

TEST(Heartbeat, SequenceWrapsAt256) {
  fw::Heartbeat h(1);
  std::uint8_t last = 0;
  for (int i = 0; i < 600; ++i) {
    const fw::HeartbeatPayload p = h.make(fw::State::kIdle, 0, 0, static_cast<std::uint32_t>(i));
    EXPECT_EQ(p.sequence, static_cast<std::uint8_t>(i));
    if (i > 0) {
      EXPECT_EQ(static_cast<std::uint8_t>(last + 1), p.sequence);
    }
    last = p.sequence;
  }
}

TEST(Heartbeat, ZeroPeriodMeansEveryTick) {
  fw::Heartbeat h(0);
  EXPECT_EQ(h.period(), 1u);
  EXPECT_TRUE(h.tick());
  EXPECT_TRUE(h.tick());
}
