// Bit timing of the board's FDCAN profiles (1 Mbit/s nominal, 5 Mbit/s data at 170 MHz).
#include <gtest/gtest.h>

#include "app/can_bit_timing.hpp"

namespace fw = hapticsim::fw;

namespace {
void expect_exact(const fw::BitTiming& t, std::uint32_t clock, std::uint32_t rate, std::uint32_t sp_permille,
                  const fw::BitTimingLimits& lim) {
  ASSERT_TRUE(t.ok);
  EXPECT_EQ(static_cast<std::uint64_t>(t.prescaler) * t.tq_per_bit() * rate, clock);
  const double sp = 1000.0 * (1.0 + t.tseg1) / t.tq_per_bit();
  EXPECT_NEAR(sp, sp_permille, 1000.0 / t.tq_per_bit());
  EXPECT_LE(t.tseg1, lim.max_tseg1);
  EXPECT_LE(t.tseg2, lim.max_tseg2);
  EXPECT_GE(t.tseg2, 1u);
  EXPECT_LE(t.sjw, t.tseg2);
}
}  // namespace

TEST(CanBitTiming, FdProfileAt170MHz) {
  constexpr fw::BitTiming nom = fw::compute_bit_timing(170'000'000, 1'000'000, 800, fw::kFdcanNominalLimits);
  constexpr fw::BitTiming dat = fw::compute_bit_timing(170'000'000, 5'000'000, 750, fw::kFdcanDataLimits);
  static_assert(nom.ok && dat.ok);
  expect_exact(nom, 170'000'000, 1'000'000, 800, fw::kFdcanNominalLimits);
  expect_exact(dat, 170'000'000, 5'000'000, 750, fw::kFdcanDataLimits);
  EXPECT_EQ(nom.prescaler, 1u);
  EXPECT_EQ(nom.tq_per_bit(), 170u);
  EXPECT_EQ(dat.tq_per_bit(), 34u);
}

TEST(CanBitTiming, ImpossibleRatesAreReportedNotRounded) {
  // 170 MHz has no integer division into 3 Mbit/s bits.
  EXPECT_FALSE(fw::compute_bit_timing(170'000'000, 3'000'000, 800, fw::kFdcanDataLimits).ok);
  // Too fast for at least 8 quanta per bit.
  EXPECT_FALSE(fw::compute_bit_timing(16'000'000, 4'000'000, 800, fw::kFdcanDataLimits).ok);
  EXPECT_FALSE(fw::compute_bit_timing(170'000'000, 0, 800, fw::kFdcanNominalLimits).ok);
  EXPECT_FALSE(fw::compute_bit_timing(170'000'000, 1'000'000, 1000, fw::kFdcanNominalLimits).ok);
}

TEST(CanBitTiming, SlowRatesUseALargerPrescaler) {
  const fw::BitTiming t = fw::compute_bit_timing(170'000'000, 125'000, 875, fw::kFdcanNominalLimits);
  expect_exact(t, 170'000'000, 125'000, 875, fw::kFdcanNominalLimits);
  EXPECT_GT(t.prescaler, 1u);
}
