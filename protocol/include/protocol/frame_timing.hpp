// How long a CAN or CAN FD frame holds the bus: the project's one frame-time model (ISO 11898-1:2015 layout).
//
// The virtual bus times every frame with it (exact stuffing of the real bits), the host's bus-load figure uses
// worst_case_frame_time_ns(), and the Python bus-load report reads the worst-case table that
// protocol_frame_table (tools/frame_table.cpp) prints from it into generated/frame_bits.json.
//
// Classic frame (standard id): SOF, 11 id bits, RTR, IDE, r0, 4 DLC, 8n data, 15 CRC   <- dynamic bit stuffing
//                              CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 IFS    <- 13 fixed bits
// extended id: SOF, 11 base id, SRR, IDE, 18 id, RTR, r1, r0, 4 DLC, 8n data, 15 CRC, then the same 13 bits.
// CAN FD: SOF, id (+ SRR IDE 18 for extended), RRS, IDE, FDF, res, BRS   <- arbitration phase, dynamic stuffing
//         ESI, 4 DLC, 8n data                                            <- data phase, dynamic stuffing
//         4-bit stuff count + CRC-17 (n <= 16) or CRC-21, with fixed stuff bits before the count and after every
//         4th bit (6 resp. 7 of them), CRC delimiter                      <- data phase
//         ACK slot, ACK delimiter, 7 EOF, 3 IFS                          <- nominal rate
// With BRS the data phase goes at the data rate. The rate changes at the sample points of BRS and of the CRC
// delimiter, so counting BRS at the nominal rate and the CRC delimiter at the data rate gives their exact sum.
// A stuff bit follows every 5 equal bits of a dynamic region and goes at the rate of the bit before it.
// Stuffing::kExact stuffs the real bit pattern (classic frames with their real CRC-15); kWorstCase uses the
// bound floor((n - 1) / 4) for a dynamic region of n bits; kNone counts no stuff bits (the lower bound).
// Every count includes the 3-bit intermission, so back-to-back frames tile the bus.
//
// Header-only and constexpr, no heap: the figures below are checked at compile time by the tests.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace hapticsim::protocol {

enum class Stuffing : std::uint8_t { kExact, kWorstCase, kNone };

struct FrameBits {
  std::uint32_t nominal_bits = 0;  // bits sent at the nominal (arbitration) rate, stuff bits included
  std::uint32_t data_bits = 0;     // bits sent at the data rate (FD with BRS only), stuff bits included
  std::uint32_t stuff_bits = 0;    // dynamic stuff bits (already counted in the two totals above)
  [[nodiscard]] constexpr std::uint32_t total() const noexcept { return nominal_bits + data_bits; }
  friend constexpr bool operator==(const FrameBits&, const FrameBits&) = default;
};

// Everything about a frame but its data that changes its length on the wire.
struct FrameFormat {
  std::uint32_t id = 0;  // 11-bit or (extended) 29-bit identifier
  bool extended = false;
  bool fd = false;
  bool brs = false;  // FD only: data phase at the data rate
  bool esi = false;  // FD only
  bool rtr = false;  // classic only: a remote frame carries a DLC but no data
};

inline constexpr std::uint32_t kFrameTailBits = 13;    // CRC delimiter, ACK slot, ACK delimiter, 7 EOF, 3 IFS
inline constexpr std::uint32_t kFrameEofAndIfsBits = 10;  // 7 EOF, 3 IFS

// CRC-15/CAN over `count` bits given MSB first in `bits` (one bit per element).
[[nodiscard]] constexpr std::uint16_t crc15(const std::uint8_t* bits, std::uint32_t count) noexcept {
  std::uint32_t crc = 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::uint32_t next = (bits[i] & 1u) ^ ((crc >> 14) & 1u);
    crc = (crc << 1) & 0x7FFFu;
    if (next != 0) crc ^= 0x4599u;
  }
  return static_cast<std::uint16_t>(crc);
}

// The data length a frame of `len` bytes has on the wire: FD rounds up to 0..8, 12, 16, 20, 24, 32, 48, 64
// (the padding is sent), classic is at most 8; longer lengths count as the longest.
[[nodiscard]] constexpr std::uint32_t wire_length(std::size_t len, bool fd) noexcept {
  if (len <= 8) return static_cast<std::uint32_t>(len);
  if (!fd) return 8;
  constexpr std::array<std::uint32_t, 7> kLong{12, 16, 20, 24, 32, 48, 64};
  for (const std::uint32_t l : kLong) {
    if (len <= l) return l;
  }
  return 64;
}

namespace detail {

[[nodiscard]] constexpr std::uint32_t dlc_of(std::uint32_t wire_len) noexcept {
  constexpr std::array<std::uint32_t, 7> kLong{12, 16, 20, 24, 32, 48, 64};
  if (wire_len <= 8) return wire_len;
  std::uint32_t dlc = 9;
  for (const std::uint32_t l : kLong) {
    if (wire_len <= l) return dlc;
    ++dlc;
  }
  return 15;
}

// Unstuffed bits of the dynamic region, one per element (the longest: extended FD with 64 bytes is
// 36 + 5 + 512 = 553 bits).
struct BitStream {
  std::array<std::uint8_t, 600> bits{};
  std::uint32_t n = 0;
  std::uint32_t arbitration_end = 0;  // bits [0, arbitration_end) go at the nominal rate
  constexpr void push(std::uint32_t value, int width) noexcept {
    for (int i = width - 1; i >= 0; --i) bits[n++] = static_cast<std::uint8_t>((value >> i) & 1u);
  }
};

// SOF up to the end of the data (classic: and the CRC-15); bytes past data.size() are zero padding.
constexpr void build_dynamic_region(const FrameFormat& f, std::span<const std::uint8_t> data, std::uint32_t len,
                                    BitStream& s) noexcept {
  const std::uint32_t base = f.extended ? (f.id >> 18) & 0x7FFu : f.id & 0x7FFu;
  s.push(0, 1);  // SOF
  s.push(base, 11);
  if (f.fd) {
    if (f.extended) {
      s.push(1, 1);  // SRR
      s.push(1, 1);  // IDE
      s.push(f.id & 0x3FFFFu, 18);
    }
    s.push(0, 1);  // RRS
    if (!f.extended) s.push(0, 1);  // IDE
    s.push(1, 1);  // FDF
    s.push(0, 1);  // res
    s.push(f.brs ? 1u : 0u, 1);
    s.arbitration_end = s.n;
    s.push(f.esi ? 1u : 0u, 1);
    s.push(dlc_of(len), 4);
  } else {
    if (f.extended) {
      s.push(1, 1);  // SRR
      s.push(1, 1);  // IDE
      s.push(f.id & 0x3FFFFu, 18);
      s.push(f.rtr ? 1u : 0u, 1);
      s.push(0, 2);  // r1 r0
    } else {
      s.push(f.rtr ? 1u : 0u, 1);
      s.push(0, 2);  // IDE r0
    }
    s.push(len, 4);
  }
  const std::uint32_t payload = (f.rtr && !f.fd) ? 0u : len;
  for (std::uint32_t i = 0; i < payload; ++i) s.push(i < data.size() ? data[i] : 0u, 8);
  if (!f.fd) {
    const std::uint16_t crc = crc15(s.bits.data(), s.n);
    s.push(crc, 15);
    s.arbitration_end = s.n;  // classic: everything at the nominal rate
  }
}

// Stuff bits of the dynamic region, split by the phase of the bit each one follows.
constexpr void count_stuffing(const BitStream& s, std::uint32_t& in_arbitration, std::uint32_t& in_data) noexcept {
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

}  // namespace detail

// Bits on the wire of one frame of `len` bytes whose first bytes are `data` (the rest, up to wire_length(),
// zero padding), split by the rate they are sent at. The pattern of data matters only for Stuffing::kExact.
[[nodiscard]] constexpr FrameBits frame_bits(const FrameFormat& f, std::size_t len, std::span<const std::uint8_t> data,
                                             Stuffing stuffing) noexcept {
  const std::uint32_t n = wire_length(len, f.fd);
  detail::BitStream s;
  detail::build_dynamic_region(f, data, n, s);
  std::uint32_t stuff_arb = 0;
  std::uint32_t stuff_data = 0;
  switch (stuffing) {
    case Stuffing::kExact:
      detail::count_stuffing(s, stuff_arb, stuff_data);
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
  const std::uint32_t arb = s.arbitration_end + stuff_arb;
  std::uint32_t data_phase = (s.n - s.arbitration_end) + stuff_data;
  std::uint32_t tail = kFrameTailBits;
  if (f.fd) {
    const std::uint32_t field = 4 + (n <= 16 ? 17u : 21u);  // stuff count + CRC
    data_phase += field + (1 + field / 4) + 1;               // its fixed stuff bits, CRC delimiter
    tail -= 1;
  }
  FrameBits out;
  out.stuff_bits = stuff_arb + stuff_data;
  if (f.fd && f.brs) {
    out.nominal_bits = arb + tail;
    out.data_bits = data_phase;
  } else {
    out.nominal_bits = arb + data_phase + tail;
  }
  return out;
}

// Worst-case bits of a data frame with a standard identifier: the bus-load model (the bound holds for any
// identifier and data).
[[nodiscard]] constexpr FrameBits worst_case_frame_bits(std::size_t len, bool fd, bool brs) noexcept {
  FrameFormat f;
  f.fd = fd;
  f.brs = fd && brs;
  return frame_bits(f, len, {}, Stuffing::kWorstCase);
}

// ns for `bits` bits at `bps`, rounded to nearest; 0 when bps is 0 (an ideal bus).
[[nodiscard]] constexpr std::int64_t bits_to_ns(std::uint64_t bits, std::uint32_t bps) noexcept {
  if (bps == 0) return 0;
  return static_cast<std::int64_t>((bits * 1'000'000'000ull + bps / 2) / bps);
}

// ns the frame holds the bus: its nominal bits at nominal_bps, its data-phase bits at data_bps.
[[nodiscard]] constexpr std::int64_t bits_to_ns(const FrameBits& b, std::uint32_t nominal_bps,
                                                std::uint32_t data_bps) noexcept {
  return bits_to_ns(b.nominal_bits, nominal_bps) + bits_to_ns(b.data_bits, data_bps);
}

// Bus time in ns of a standard-id data frame of `len` bytes with worst-case stuffing, intermission included:
// what a frame of the protocol costs the bus. With fd && brs the data phase goes at data_bps; otherwise the
// whole frame goes at nominal_bps and data_bps is unused.
[[nodiscard]] constexpr std::int64_t worst_case_frame_time_ns(std::size_t len, bool fd, bool brs,
                                                              std::uint32_t nominal_bps,
                                                              std::uint32_t data_bps) noexcept {
  return bits_to_ns(worst_case_frame_bits(len, fd, brs), nominal_bps, data_bps);
}

}  // namespace hapticsim::protocol
