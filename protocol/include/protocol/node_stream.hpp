// Block-scaled node displacements of the patch_state and ring_update streams.
//
// Why: 32 nodes x 3 coordinates x int16 at 1 kHz would need three 64-byte CAN FD frames per update and push the
// default profile past its 40 % budget (protocol/README.md, bus load). A displacement from the home position is
// small and all nodes of one slice move together, so each slice carries int8 components with one shared shift:
// LSB = 10 um * 2^shift, shift 0..12 chosen per slice as the smallest that holds the largest component. The error
// is at most half an LSB: 5 um while the slice moves less than 1.27 mm, 1/254 of the largest component beyond.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "protocol/spec_messages.hpp"

namespace hapticsim::protocol {

inline constexpr float kNodeDeltaLsb = 1.0e-5f;  // m at shift 0
inline constexpr std::uint8_t kNodeDeltaMaxShift = 12;
inline constexpr std::uint8_t kNodeDeltaSaturated = 0x80u;  // bit 7 of the scale byte

constexpr float node_delta_resolution(std::uint8_t scale) noexcept {
  float r = kNodeDeltaLsb;
  const std::uint8_t shift = static_cast<std::uint8_t>(scale & 0x0Fu);
  for (std::uint8_t i = 0; i < shift; ++i) r *= 2.0f;
  return r;
}

// Quantises in[i] into out[i] (out.size() >= in.size()) and returns the scale byte (shift | saturated flag).
// Components beyond the largest shift, and non-finite ones (sent as 0), set the saturated bit.
constexpr std::uint8_t pack_node_deltas(std::span<const std::array<float, 3>> in, std::span<NodeDelta> out) noexcept {
  float largest = 0.0f;
  bool saturated = false;
  for (const auto& d : in) {
    for (float c : d) {
      if (!(c == c)) {
        saturated = true;
        continue;
      }
      const float a = c < 0.0f ? -c : c;
      if (a > largest) largest = a;
    }
  }
  std::uint8_t shift = 0;
  while (shift < kNodeDeltaMaxShift && largest / node_delta_resolution(shift) > 127.49f) ++shift;
  const float res = node_delta_resolution(shift);
  const std::size_t n = in.size() < out.size() ? in.size() : out.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      std::int8_t q = quantize<std::int8_t>(in[i][k], res, saturated);
      if (q == -128) {  // -128 is never sent: the range stays symmetric
        q = -127;
        saturated = true;
      }
      out[i].d[k] = q;
    }
  }
  return static_cast<std::uint8_t>(shift | (saturated ? kNodeDeltaSaturated : 0u));
}

constexpr std::array<float, 3> unpack_node_delta(const NodeDelta& d, std::uint8_t scale) noexcept {
  const float res = node_delta_resolution(scale);
  return {static_cast<float>(d.d[0]) * res, static_cast<float>(d.d[1]) * res, static_cast<float>(d.d[2]) * res};
}

}  // namespace hapticsim::protocol
