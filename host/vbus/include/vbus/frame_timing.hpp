// How long a CAN or CAN FD frame holds the bus (ISO 11898-1 frame layout).
//
// Classic frame (standard id): SOF, 11 id bits, RTR, IDE, r0, 4 DLC, 8n data, 15 CRC   <- dynamic bit stuffing
//                              CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 IFS    <- 13 fixed bits
// extended id: SOF, 11 base id, SRR, IDE, 18 id, RTR, r1, r0, 4 DLC, 8n data, 15 CRC, then the same 13 bits.
// CAN FD: SOF, id (+ SRR IDE 18 for extended), RRS, IDE, FDF, res, BRS          <- arbitration phase (nominal rate)
//         ESI, 4 DLC, 8n data                                                   <- data phase (data rate if BRS)
//         4-bit stuff count + CRC-17 (n <= 16) or CRC-21, with fixed stuff bits before the count and after every
//         4th bit (6 resp. 7 of them), then the same 13 tail bits at the nominal rate.
// A stuff bit follows every 5 equal bits of the dynamic region. Stuffing::kExact stuffs the real bit pattern
// (for classic frames including the real CRC-15); kWorstCase uses the bound floor((n - 1) / 4) for a dynamic
// region of n bits; kNone counts no stuff bits (the lower bound).
#pragma once

#include <cstdint>

#include "transport/can_frame.hpp"

namespace hapticsim::vbus {

enum class Stuffing : std::uint8_t { kExact, kWorstCase, kNone };

struct FrameBits {
  std::uint32_t nominal_bits = 0;  // bits sent at the nominal (arbitration) rate, stuff bits included
  std::uint32_t data_bits = 0;     // bits sent at the data rate (FD with BRS only), stuff bits included
  std::uint32_t stuff_bits = 0;    // dynamic stuff bits (already counted in the two totals above)
  [[nodiscard]] constexpr std::uint32_t total() const noexcept { return nominal_bits + data_bits; }
};

struct BusTiming {
  std::uint32_t nominal_bps = 1'000'000;  // 0 = an ideal bus: frames take no time
  std::uint32_t data_bps = 5'000'000;     // FD data phase rate when BRS is set
  Stuffing stuffing = Stuffing::kExact;
};

// Bits on the wire for one frame, split by the rate they are sent at.
[[nodiscard]] FrameBits frame_bits(const transport::CanFrame& f, Stuffing stuffing) noexcept;

// Duration in ns of the frame including the 3-bit intermission (so back-to-back frames tile the bus).
[[nodiscard]] std::int64_t frame_duration_ns(const transport::CanFrame& f, const BusTiming& t) noexcept;

// Time the bus is held by a transmission that fails its CRC check: the frame up to the ACK delimiter, then an
// error flag (6), the other nodes' superposed flags (up to 6 more), the error delimiter (8) and intermission (3).
[[nodiscard]] std::int64_t corrupted_frame_duration_ns(const transport::CanFrame& f, const BusTiming& t) noexcept;

// ns for `bits` bits at `bps` (rounded to nearest); 0 when bps is 0 (ideal bus).
[[nodiscard]] std::int64_t bits_to_ns(std::uint64_t bits, std::uint32_t bps) noexcept;

// The CAN arbitration order key: a lower key wins. Encodes the bits in the order they appear on the wire
// (11 base id bits, then RTR/SRR, IDE, the 18 extension bits, RTR), so a standard frame beats an extended frame
// with the same base id and a data frame beats a remote frame.
[[nodiscard]] std::uint32_t arbitration_key(const transport::CanFrame& f) noexcept;

// CRC-15/CAN over `count` bits given MSB-first in `bits` (one bit per byte). Exposed for tests.
[[nodiscard]] std::uint16_t crc15(const std::uint8_t* bits, std::uint32_t count) noexcept;

}  // namespace hapticsim::vbus
