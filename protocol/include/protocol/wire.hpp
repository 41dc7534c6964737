// Byte-level reading and writing of message payloads: little-endian, packed, bounds-checked, no heap.
// The generated codec (spec_messages.hpp) is a straight sequence of these calls.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

namespace hapticsim::protocol {

// Round to nearest (ties away from zero) and clamp into Int; NaN becomes 0. Either case sets `saturated`, so a
// field never silently wraps: the message's saturation flag tells the receiver the value is a bound, not a reading.
template <typename Int>
constexpr Int quantize(float value, float resolution, bool& saturated) noexcept {
  constexpr float lo = static_cast<float>(std::numeric_limits<Int>::min());
  constexpr float hi = static_cast<float>(std::numeric_limits<Int>::max());
  const float q = value / resolution;
  if (!(q == q)) {  // NaN (no <cmath>: keeps this constexpr)
    saturated = true;
    return 0;
  }
  if (q <= lo - 0.5f) {
    saturated = true;
    return std::numeric_limits<Int>::min();
  }
  if (q >= hi + 0.5f) {
    saturated = true;
    return std::numeric_limits<Int>::max();
  }
  const float r = q >= 0.0f ? q + 0.5f : q - 0.5f;
  // r is inside (lo - 1, hi + 1); the cast truncates toward zero, which completes round-half-away.
  const auto wide = static_cast<std::int32_t>(r);
  if (wide > static_cast<std::int32_t>(std::numeric_limits<Int>::max())) {
    saturated = true;
    return std::numeric_limits<Int>::max();
  }
  if (wide < static_cast<std::int32_t>(std::numeric_limits<Int>::min())) {
    saturated = true;
    return std::numeric_limits<Int>::min();
  }
  return static_cast<Int>(wide);
}

class Writer {
 public:
  constexpr explicit Writer(std::span<std::uint8_t> out) noexcept : out_(out) {}

  // Checked = false skips the per-byte bounds check after reserve(n) has checked the whole block (the generated
  // struct codecs do that per array element: the hot path of the node streams).
  [[nodiscard]] constexpr bool reserve(std::size_t n) noexcept {
    if (pos_ > out_.size() || out_.size() - pos_ < n) {
      overflow_ = true;
      return false;
    }
    return true;
  }
  template <bool Checked = true>
  constexpr void u8(std::uint8_t v) noexcept {
    if constexpr (Checked) {
      if (pos_ >= out_.size()) {
        overflow_ = true;
        return;
      }
    }
    out_[pos_++] = v;
  }
  template <bool Checked = true>
  constexpr void u16(std::uint16_t v) noexcept {
    u8<Checked>(static_cast<std::uint8_t>(v & 0xFFu));
    u8<Checked>(static_cast<std::uint8_t>(v >> 8));
  }
  template <bool Checked = true>
  constexpr void u32(std::uint32_t v) noexcept {
    u16<Checked>(static_cast<std::uint16_t>(v & 0xFFFFu));
    u16<Checked>(static_cast<std::uint16_t>(v >> 16));
  }
  template <bool Checked = true>
  constexpr void u64(std::uint64_t v) noexcept {
    u32<Checked>(static_cast<std::uint32_t>(v & 0xFFFFFFFFu));
    u32<Checked>(static_cast<std::uint32_t>(v >> 32));
  }
  template <bool Checked = true>
  constexpr void i8(std::int8_t v) noexcept { u8<Checked>(static_cast<std::uint8_t>(v)); }
  template <bool Checked = true>
  constexpr void i16(std::int16_t v) noexcept { u16<Checked>(static_cast<std::uint16_t>(v)); }
  template <bool Checked = true>
  constexpr void i32(std::int32_t v) noexcept { u32<Checked>(static_cast<std::uint32_t>(v)); }
  template <bool Checked = true>
  constexpr void f32(float v) noexcept {
    if (!(v == v) || v > std::numeric_limits<float>::max() || v < -std::numeric_limits<float>::max()) {
      non_finite_ = true;
    }
    u32<Checked>(std::bit_cast<std::uint32_t>(v));
  }
  template <typename Int, bool Checked = true>
  constexpr void fixed(float value, float resolution, bool& saturated) noexcept {
    const Int q = quantize<Int>(value, resolution, saturated);
    if constexpr (sizeof(Int) == 1) {
      u8<Checked>(static_cast<std::uint8_t>(q));
    } else {
      u16<Checked>(static_cast<std::uint16_t>(q));
    }
  }

  [[nodiscard]] constexpr std::size_t size() const noexcept { return pos_; }
  [[nodiscard]] constexpr bool overflow() const noexcept { return overflow_; }
  [[nodiscard]] constexpr bool non_finite() const noexcept { return non_finite_; }

 private:
  std::span<std::uint8_t> out_;
  std::size_t pos_{0};
  bool overflow_{false};
  bool non_finite_{false};
};

// Reads past the end return 0 and latch overrun(); the decoder checks once at the end (and before using a count).
class Reader {
 public:
  constexpr explicit Reader(std::span<const std::uint8_t> in) noexcept : in_(in) {}

  // As Writer: require(n) checks a whole block once, then Checked = false reads skip the per-byte check.
  [[nodiscard]] constexpr bool require(std::size_t n) noexcept {
    if (pos_ > in_.size() || in_.size() - pos_ < n) {
      overrun_ = true;
      return false;
    }
    return true;
  }
  template <bool Checked = true>
  constexpr std::uint8_t u8() noexcept {
    if constexpr (Checked) {
      if (pos_ >= in_.size()) {
        overrun_ = true;
        return 0;
      }
    }
    return in_[pos_++];
  }
  template <bool Checked = true>
  constexpr std::uint16_t u16() noexcept {
    const std::uint16_t lo = u8<Checked>();
    const std::uint16_t hi = u8<Checked>();
    return static_cast<std::uint16_t>(lo | static_cast<std::uint16_t>(hi << 8));
  }
  template <bool Checked = true>
  constexpr std::uint32_t u32() noexcept {
    const std::uint32_t lo = u16<Checked>();
    const std::uint32_t hi = u16<Checked>();
    return lo | (hi << 16);
  }
  template <bool Checked = true>
  constexpr std::uint64_t u64() noexcept {
    const std::uint64_t lo = u32<Checked>();
    const std::uint64_t hi = u32<Checked>();
    return lo | (hi << 32);
  }
  template <bool Checked = true>
  constexpr std::int8_t i8() noexcept { return static_cast<std::int8_t>(u8<Checked>()); }
  template <bool Checked = true>
  constexpr std::int16_t i16() noexcept { return static_cast<std::int16_t>(u16<Checked>()); }
  template <bool Checked = true>
  constexpr std::int32_t i32() noexcept { return static_cast<std::int32_t>(u32<Checked>()); }
  template <bool Checked = true>
  constexpr float f32() noexcept {
    const float v = std::bit_cast<float>(u32<Checked>());
    if (!(v == v) || v > std::numeric_limits<float>::max() || v < -std::numeric_limits<float>::max()) {
      non_finite_ = true;
      return 0.0f;
    }
    return v;
  }
  template <typename Int, bool Checked = true>
  constexpr float fixed(float resolution) noexcept {
    if constexpr (sizeof(Int) == 1) {
      return static_cast<float>(static_cast<Int>(u8<Checked>())) * resolution;
    } else {
      return static_cast<float>(static_cast<Int>(u16<Checked>())) * resolution;
    }
  }

  [[nodiscard]] constexpr std::size_t consumed() const noexcept { return pos_; }
  [[nodiscard]] constexpr std::size_t remaining() const noexcept { return pos_ >= in_.size() ? 0 : in_.size() - pos_; }
  [[nodiscard]] constexpr bool overrun() const noexcept { return overrun_; }
  [[nodiscard]] constexpr bool non_finite() const noexcept { return non_finite_; }
  [[nodiscard]] constexpr std::span<const std::uint8_t> rest() const noexcept {
    return pos_ >= in_.size() ? std::span<const std::uint8_t>{} : in_.subspan(pos_);
  }

 private:
  std::span<const std::uint8_t> in_;
  std::size_t pos_{0};
  bool overrun_{false};
  bool non_finite_{false};
};

// CAN FD lengths: 0..8, 12, 16, 20, 24, 32, 48, 64. Smallest valid length holding n bytes (n <= 64).
constexpr std::size_t fd_round_up(std::size_t n) noexcept {
  if (n <= 8) return n;
  if (n <= 12) return 12;
  if (n <= 16) return 16;
  if (n <= 20) return 20;
  if (n <= 24) return 24;
  if (n <= 32) return 32;
  if (n <= 48) return 48;
  return 64;
}

constexpr bool fd_valid_length(std::size_t n) noexcept { return n <= 64 && fd_round_up(n) == n; }

// After a payload is decoded: the rest of the frame may only be the zero padding up to the next CAN FD length.
constexpr bool padding_ok(const Reader& r, std::size_t frame_len) noexcept {
  if (r.remaining() == 0) return true;
  if (frame_len != fd_round_up(r.consumed())) return false;
  for (std::uint8_t b : r.rest()) {
    if (b != 0) return false;
  }
  return true;
}

}  // namespace hapticsim::protocol
