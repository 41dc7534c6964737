// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor) over multi-frame payloads.
// Check value: crc16("123456789") == 0x29B1. Byte-wise with a 256-entry table built at compile time (512 B of
// flash on the board): one look-up per byte instead of eight shift-and-xor steps. A 16-bit CRC detects every
// burst error up to 16 bits and all odd bit counts in a transfer; CAN's own frame CRC already guards each frame.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace hapticsim::protocol {

inline constexpr std::uint16_t kCrc16Init = 0xFFFFu;

namespace detail {
constexpr std::array<std::uint16_t, 256> make_crc16_table() noexcept {
  std::array<std::uint16_t, 256> t{};
  for (std::size_t b = 0; b < 256; ++b) {
    auto c = static_cast<std::uint16_t>(b << 8);
    for (int bit = 0; bit < 8; ++bit) {
      c = (c & 0x8000u) != 0 ? static_cast<std::uint16_t>((c << 1) ^ 0x1021u) : static_cast<std::uint16_t>(c << 1);
    }
    t[b] = c;
  }
  return t;
}
inline constexpr std::array<std::uint16_t, 256> kCrc16Table = make_crc16_table();
}  // namespace detail

constexpr std::uint16_t crc16_update(std::uint16_t crc, std::span<const std::uint8_t> data) noexcept {
  for (std::uint8_t byte : data) {
    crc = static_cast<std::uint16_t>((crc << 8) ^ detail::kCrc16Table[((crc >> 8) ^ byte) & 0xFFu]);
  }
  return crc;
}

constexpr std::uint16_t crc16(std::span<const std::uint8_t> data) noexcept { return crc16_update(kCrc16Init, data); }

}  // namespace hapticsim::protocol
