// CAN bit-timing search, done at compile time for the board's FDCAN (nominal 1 Mbit/s, data 5 Mbit/s) so a
// clock or bit-rate change that cannot be met exactly fails the build instead of running off-rate.
// Values are in time quanta (tq), not the minus-one register encodings.
#pragma once

#include <cstdint>

namespace hapticsim::fw {

struct BitTimingLimits {
  std::uint32_t max_prescaler;
  std::uint32_t max_tseg1;  // tq, propagation + phase 1
  std::uint32_t max_tseg2;  // tq, phase 2
  std::uint32_t max_sjw;
};

// FDCAN on the STM32G4 (RM0440 NBTP / DBTP field widths).
inline constexpr BitTimingLimits kFdcanNominalLimits{512, 256, 128, 128};
inline constexpr BitTimingLimits kFdcanDataLimits{32, 32, 16, 16};

struct BitTiming {
  bool ok = false;
  std::uint32_t prescaler = 0;
  std::uint32_t tseg1 = 0;
  std::uint32_t tseg2 = 0;
  std::uint32_t sjw = 0;
  std::uint32_t tq_per_bit() const { return 1 + tseg1 + tseg2; }
};

// Smallest prescaler whose bit divides the clock exactly into 8..(1+max_tseg1+max_tseg2) tq, with the
// sample point as close as the integers allow to sample_permille (e.g. 800 = 80 %). The smallest
// prescaler gives the most quanta per bit, hence the finest sample-point placement and resynchronisation.
constexpr BitTiming compute_bit_timing(std::uint32_t clock_hz, std::uint32_t bitrate, std::uint32_t sample_permille,
                                       const BitTimingLimits& lim) {
  BitTiming t;
  if (bitrate == 0 || sample_permille == 0 || sample_permille >= 1000) return t;
  for (std::uint32_t p = 1; p <= lim.max_prescaler; ++p) {
    const std::uint64_t per = static_cast<std::uint64_t>(p) * bitrate;
    if (clock_hz % per != 0) continue;
    const std::uint64_t tq = clock_hz / per;
    if (tq < 8 || tq > 1 + lim.max_tseg1 + lim.max_tseg2) continue;
    // Sample point = (1 + tseg1) / tq, rounded to the nearest quantum.
    const std::uint64_t before = (tq * sample_permille + 500) / 1000;
    if (before < 2) continue;
    std::uint64_t tseg1 = before - 1;
    std::uint64_t tseg2 = tq - before;
    if (tseg2 < 1) continue;
    if (tseg1 > lim.max_tseg1) continue;
    if (tseg2 > lim.max_tseg2) continue;
    t.ok = true;
    t.prescaler = p;
    t.tseg1 = static_cast<std::uint32_t>(tseg1);
    t.tseg2 = static_cast<std::uint32_t>(tseg2);
    t.sjw = static_cast<std::uint32_t>(tseg2 < lim.max_sjw ? tseg2 : lim.max_sjw);
    return t;
  }
  return t;
}

}  // namespace hapticsim::fw
