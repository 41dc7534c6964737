// How long a CAN or CAN FD frame holds the virtual bus: protocol/frame_timing.hpp (the project's one frame-time
// model, ISO 11898-1 layout) applied to a transport::CanFrame, plus the bus's error-frame time and arbitration.
#pragma once

#include <cstdint>

#include "protocol/frame_timing.hpp"
#include "transport/can_frame.hpp"

namespace hapticsim::vbus {

using protocol::bits_to_ns;
using protocol::crc15;
using protocol::FrameBits;
using protocol::Stuffing;

struct BusTiming {
  std::uint32_t nominal_bps = 1'000'000;  // 0 = an ideal bus: frames take no time
  std::uint32_t data_bps = 5'000'000;     // FD data phase rate when BRS is set
  Stuffing stuffing = Stuffing::kExact;
};

// Bits on the wire for one frame (its identifier, flags and data), split by the rate they are sent at.
[[nodiscard]] FrameBits frame_bits(const transport::CanFrame& f, Stuffing stuffing) noexcept;

// Duration in ns of the frame including the 3-bit intermission (so back-to-back frames tile the bus).
[[nodiscard]] std::int64_t frame_duration_ns(const transport::CanFrame& f, const BusTiming& t) noexcept;

// Time the bus is held by a transmission that fails its CRC check: the frame up to the ACK delimiter, then an
// error flag (6), the other nodes' superposed flags (up to 6 more), the error delimiter (8) and intermission (3).
[[nodiscard]] std::int64_t corrupted_frame_duration_ns(const transport::CanFrame& f, const BusTiming& t) noexcept;

// The CAN arbitration order key: a lower key wins. Encodes the bits in the order they appear on the wire
// (11 base id bits, then RTR/SRR, IDE, the 18 extension bits, RTR), so a standard frame beats an extended frame
// with the same base id and a data frame beats a remote frame.
[[nodiscard]] std::uint32_t arbitration_key(const transport::CanFrame& f) noexcept;

}  // namespace hapticsim::vbus
