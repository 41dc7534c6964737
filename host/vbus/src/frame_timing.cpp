#include "vbus/frame_timing.hpp"

#include <span>

namespace hapticsim::vbus {
namespace {

using transport::CanFrame;

constexpr std::uint32_t kErrorFrameBits = 6 + 6 + 8 + 3;

protocol::FrameFormat format_of(const CanFrame& f) noexcept {
  protocol::FrameFormat out;
  out.id = f.id;
  out.extended = f.extended();
  out.fd = f.fd();
  out.brs = f.brs();
  out.esi = (f.flags & transport::kFlagEsi) != 0;
  out.rtr = f.rtr();
  return out;
}

}  // namespace

FrameBits frame_bits(const CanFrame& f, Stuffing stuffing) noexcept {
  return protocol::frame_bits(format_of(f), f.len, std::span<const std::uint8_t>(f.data.data(), f.len), stuffing);
}

std::int64_t frame_duration_ns(const CanFrame& f, const BusTiming& t) noexcept {
  if (t.nominal_bps == 0) return 0;
  return protocol::bits_to_ns(frame_bits(f, t.stuffing), t.nominal_bps, t.data_bps);
}

std::int64_t corrupted_frame_duration_ns(const CanFrame& f, const BusTiming& t) noexcept {
  if (t.nominal_bps == 0) return 0;
  const FrameBits b = frame_bits(f, t.stuffing);
  return bits_to_ns(b.nominal_bits - protocol::kFrameEofAndIfsBits + kErrorFrameBits, t.nominal_bps) +
         bits_to_ns(b.data_bits, t.data_bps);
}

std::uint32_t arbitration_key(const CanFrame& f) noexcept {
  if (f.extended()) {
    const std::uint32_t base = (f.id >> 18) & 0x7FFu;
    return (base << 21) | (1u << 20) | (1u << 19) | ((f.id & 0x3FFFFu) << 1) | (f.rtr() ? 1u : 0u);
  }
  // Standard: after the base id comes RTR (FD: RRS, always 0), then IDE = 0; nothing after matters.
  return ((f.id & 0x7FFu) << 21) | ((f.rtr() && !f.fd()) ? (1u << 20) : 0u);
}

}  // namespace hapticsim::vbus
