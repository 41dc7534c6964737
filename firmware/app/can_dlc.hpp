// CAN FD data length code <-> payload length (ISO 11898-1: DLC 0..8 literal, then 12..64 bytes).
#pragma once

#include <cstdint>

namespace hapticsim::fw {

constexpr std::uint8_t can_dlc_to_len(std::uint8_t dlc) {
  constexpr std::uint8_t kLen[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  return kLen[dlc & 0xFu];
}

// Smallest DLC whose length holds `len` bytes (the frame is padded); lengths above 64 give DLC 15.
constexpr std::uint8_t can_len_to_dlc(std::uint32_t len) {
  for (std::uint8_t d = 0; d < 16; ++d) {
    if (can_dlc_to_len(d) >= len) return d;
  }
  return 15;
}

}  // namespace hapticsim::fw
