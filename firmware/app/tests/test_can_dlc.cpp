#include <gtest/gtest.h>

#include "app/can_dlc.hpp"

namespace fw = hapticsim::fw;

TEST(CanDlc, RoundTripsEveryDlc) {
  for (std::uint8_t d = 0; d < 16; ++d) EXPECT_EQ(fw::can_len_to_dlc(fw::can_dlc_to_len(d)), d);
}

TEST(CanDlc, LengthsRoundUpToTheNextFdSize) {
  EXPECT_EQ(fw::can_len_to_dlc(9), 9);    // 12 bytes
  EXPECT_EQ(fw::can_len_to_dlc(33), 14);  // 48 bytes
  EXPECT_EQ(fw::can_dlc_to_len(fw::can_len_to_dlc(49)), 64);
  EXPECT_EQ(fw::can_len_to_dlc(1000), 15);
}
