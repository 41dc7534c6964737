#include "vbus/frame_timing.hpp"

#include <array>

namespace hapticsim::vbus {
namespace {

using transport::CanFrame;

constexpr std::uint32_t kTailBits = 13;  // CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 IFS
constexpr std::uint32_t kEofAndIfs = 10;
constexpr std::uint32_t kErrorFrameBits = 6 + 6 + 8 + 3;

// Unstuffed bits of the dynamic region, one per byte (the longest: extended classic with 8 bytes and CRC is
// 54 + 64 + 15 = 133; extended FD with 64 bytes is 36 + 5 + 512 = 553).
struct BitStream {
  std::array<std::uint8_t, 600> bits{};
  std::uint32_t n = 0;
  std::uint32_t arbitration_end = 0;  // bits [0, arbitration_end) go at the nominal rate
  void push(std::uint32_t value, int width) noexcept {
    for (int i = width - 1; i >= 0; --i) bits[n++] = static_cast<std::uint8_t>((value >> i) & 1u);
  }
};

void build_dynamic_region(const CanFrame& f, BitStream& s) {
  const std::uint32_t base = f.extended() ? (f.id >> 18) & 0x7FFu : f.id & 0x7FFu;
  const std::uint32_t dlc = transport::length_to_dlc(f.len);
  s.push(0, 1);  // SOF
  s.push(base, 11);
  if (f.fd()) {
    if (f.extended()) {
      s.push(1, 1);  // SRR
      s.push(1, 1);  // IDE
      s.push(f.id & 0x3FFFFu, 18);
    }
    s.push(0, 1);  // RRS
    if (!f.extended()) s.push(0, 1);  // IDE
    s.push(1, 1);  // FDF
    s.push(0, 1);  // res
    s.push(f.brs() ? 1u : 0u, 1);
    s.arbitration_end = s.n;  // the rate switches at the BRS sample point
    s.push((f.flags & transport::kFlagEsi) != 0 ? 1u : 0u, 1);
    s.push(dlc, 4);
  } else {
    if (f.extended()) {
      s.push(1, 1);  // SRR
      s.push(1, 1);  // IDE
      s.push(f.id & 0x3FFFFu, 18);
      s.push(f.rtr() ? 1u : 0u, 1);
      s.push(0, 2);  // r1 r0
    } else {
      s.push(f.rtr() ? 1u : 0u, 1);
      s.push(0, 2);  // IDE r0
    }
    s.push(dlc, 4);
  }
  const std::uint32_t payload = f.rtr() ? 0u : f.len;
  for (std::uint32_t i = 0; i < payload; ++i) s.push(f.data[i], 8);
  if (!f.fd()) {
    const std::uint16_t crc = crc15(s.bits.data(), s.n);
    s.push(crc, 15);
    s.arbitration_end = s.n;  // classic: everything at the nominal rate
  }
}

// Stuff bits of the dynamic region, split by phase (a stuff bit belongs to the phase of the bit it follows).
void count_stuffing(const BitStream& s, std::uint32_t& in_arbitration, std::uint32_t& in_data) {
  in_arbitration = in_data = 0;
  std::uint8_t last = 2;
  int run = 0;
  for (std::uint32_t i = 0; i < s.n; ++i) {
    const std::uint8_t b = s.bits[i];
    if (b == last) {
      ++run;
    } else {
      last = b;
      run = 1;
    }
    if (run == 5) {
      (i < s.arbitration_end ? in_arbitration : in_data) += 1;
      last = static_cast<std::uint8_t>(b ^ 1u);  // the stuff bit starts the next run
      run = 1;
    }
  }
}

}  // namespace

std::uint16_t crc15(const std::uint8_t* bits, std::uint32_t count) noexcept {
  std::uint32_t crc = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint32_t next = (bits[i] & 1u) ^ ((crc >> 14) & 1u);
    crc = (crc << 1) & 0x7FFFu;
    if (next != 0) crc ^= 0x4599u;
  }
  return static_cast<std::uint16_t>(crc);
}

FrameBits frame_bits(const CanFrame& f, Stuffing stuffing) noexcept {
  BitStream s;
  build_dynamic_region(f, s);
  std::uint32_t stuff_arb = 0;
  std::uint32_t stuff_data = 0;
  switch (stuffing) {
    case Stuffing::kExact:
      count_stuffing(s, stuff_arb, stuff_data);
      break;
    case Stuffing::kWorstCase: {
      const std::uint32_t total = (s.n - 1) / 4;
      stuff_arb = s.arbitration_end == s.n ? total : (s.arbitration_end - 1) / 4;
      stuff_data = total - stuff_arb;
      break;
    }
    case Stuffing::kNone:
      break;
  }
  std::uint32_t arb = s.arbitration_end + stuff_arb;
  std::uint32_t data = (s.n - s.arbitration_end) + stuff_data;
  if (f.fd()) {
    // Stuff count (3 bits + parity) and CRC, with fixed stuff bits.
    const std::uint32_t crc_len = f.len <= 16 ? 17u : 21u;
    const std::uint32_t field = 4 + crc_len;
    data += field + 1 + field / 4;
  }
  FrameBits out;
  out.stuff_bits = stuff_arb + stuff_data;
  if (f.fd() && f.brs()) {
    out.nominal_bits = arb + kTailBits;
    out.data_bits = data;
  } else {
    out.nominal_bits = arb + data + kTailBits;
  }
  return out;
}

std::int64_t bits_to_ns(std::uint64_t bits, std::uint32_t bps) noexcept {
  if (bps == 0) return 0;
  return static_cast<std::int64_t>((bits * 1'000'000'000ull + bps / 2) / bps);
}

std::int64_t frame_duration_ns(const CanFrame& f, const BusTiming& t) noexcept {
  if (t.nominal_bps == 0) return 0;
  const FrameBits b = frame_bits(f, t.stuffing);
  return bits_to_ns(b.nominal_bits, t.nominal_bps) + bits_to_ns(b.data_bits, t.data_bps);
}

std::int64_t corrupted_frame_duration_ns(const CanFrame& f, const BusTiming& t) noexcept {
  if (t.nominal_bps == 0) return 0;
  const FrameBits b = frame_bits(f, t.stuffing);
  return bits_to_ns(b.nominal_bits - kEofAndIfs + kErrorFrameBits, t.nominal_bps) + bits_to_ns(b.data_bits, t.data_bps);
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
