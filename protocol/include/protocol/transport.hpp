// Framing of messages onto CAN frames, for both profiles.
//
// A message whose payload fits one frame of the profile (64 B CAN FD, 8 B classic) and that the spec does not mark
// multi_frame travels alone: the frame data is the payload, zero-padded up to the next valid CAN FD length.
// Every other message is a multi-frame transfer. Each of its frames starts with a 3-byte header
//     [transfer_id u8][frame_index u16 LE]
// followed by the next bytes of the transfer stream
//     [payload length u16 LE][payload ...][CRC-16/CCITT-FALSE of the payload, u16 LE]
// All frames but the last are full (64 or 8 bytes); the last is as short as its CAN FD length allows. Frame 0
// therefore always carries the length, the receiver knows the frame count in advance, and every frame's length
// is checkable. transfer_id increments per transfer and message id, so a repeated frame or a replayed transfer is
// recognised (see reassembler.hpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "protocol/crc16.hpp"
#include "protocol/error.hpp"
#include "protocol/spec_messages.hpp"
#include "protocol/wire.hpp"

namespace hapticsim::protocol {

enum class Profile : std::uint8_t { kFd, kClassic };

inline constexpr std::size_t kMultiFrameHeader = 3;
inline constexpr std::size_t kMultiFrameStartExtra = 2;  // length field in frame 0
inline constexpr std::size_t kMultiFrameCrc = 2;

constexpr std::size_t frame_capacity(Profile p) noexcept { return p == Profile::kFd ? 64 : 8; }

// True when messages with this id travel as multi-frame transfers in profile p (false for unknown ids).
constexpr bool is_multi_frame(std::uint16_t id, Profile p) noexcept {
  const std::size_t mx = max_payload_size(id);
  return mx != 0 && (spec_multi_frame(id) || mx > frame_capacity(p));
}

// Length a frame must have when it carries `used` bytes in profile p.
constexpr std::size_t frame_length_for(std::size_t used, Profile p) noexcept {
  return p == Profile::kFd ? fd_round_up(used) : used;
}

struct Frame {
  std::uint16_t id{0};
  std::uint8_t len{0};
  bool fd{false};
  std::array<std::uint8_t, 64> data{};

  [[nodiscard]] constexpr std::span<const std::uint8_t> bytes() const noexcept { return {data.data(), len}; }
};

// Splits one payload into the frames of a multi-frame transfer. O(payload) time, no allocation; the payload must
// outlive the segmenter.
class Segmenter {
 public:
  constexpr Segmenter(std::uint16_t id, std::span<const std::uint8_t> payload, std::uint8_t transfer_id,
                      Profile profile) noexcept
      : id_(id), payload_(payload), tid_(transfer_id), profile_(profile), crc_(crc16(payload)) {}

  [[nodiscard]] constexpr std::size_t stream_size() const noexcept {
    return kMultiFrameStartExtra + payload_.size() + kMultiFrameCrc;
  }
  [[nodiscard]] constexpr std::size_t per_frame() const noexcept { return frame_capacity(profile_) - kMultiFrameHeader; }
  [[nodiscard]] constexpr std::size_t frame_count() const noexcept {
    return (stream_size() + per_frame() - 1) / per_frame();
  }

  // Writes the next frame; false when all frames were produced.
  constexpr bool next(Frame& f) noexcept {
    if (index_ >= frame_count()) return false;
    const std::size_t start = index_ * per_frame();
    const std::size_t left = stream_size() - start;
    const std::size_t n = left < per_frame() ? left : per_frame();
    f.id = id_;
    f.fd = profile_ == Profile::kFd;
    f.data = {};
    f.data[0] = tid_;
    f.data[1] = static_cast<std::uint8_t>(index_ & 0xFFu);
    f.data[2] = static_cast<std::uint8_t>(index_ >> 8);
    for (std::size_t i = 0; i < n; ++i) f.data[kMultiFrameHeader + i] = stream_byte(start + i);
    f.len = static_cast<std::uint8_t>(frame_length_for(kMultiFrameHeader + n, profile_));
    ++index_;
    return true;
  }

 private:
  [[nodiscard]] constexpr std::uint8_t stream_byte(std::size_t s) const noexcept {
    const std::size_t n = payload_.size();
    if (s == 0) return static_cast<std::uint8_t>(n & 0xFFu);
    if (s == 1) return static_cast<std::uint8_t>(n >> 8);
    if (s < 2 + n) return payload_[s - 2];
    return s == 2 + n ? static_cast<std::uint8_t>(crc_ & 0xFFu) : static_cast<std::uint8_t>(crc_ >> 8);
  }

  std::uint16_t id_;
  std::span<const std::uint8_t> payload_;
  std::uint8_t tid_;
  Profile profile_;
  std::uint16_t crc_;
  std::size_t index_{0};
};

// Encodes a message and hands each frame to sink(const Frame&). `transfer_id` is the caller's counter for this
// message id; it is incremented after a multi-frame transfer. Stack use: Msg::kMaxSize + one Frame.
template <typename Msg, typename Sink>
constexpr EncodeResult send(const Msg& m, Profile profile, std::uint8_t& transfer_id, Sink&& sink) noexcept {
  std::array<std::uint8_t, Msg::kMaxSize> buf{};
  const EncodeResult r = encode(m, std::span<std::uint8_t>(buf));
  if (r.error != Error::kOk) return r;
  const std::span<const std::uint8_t> payload(buf.data(), r.size);
  Frame f{};
  if (!is_multi_frame(Msg::kId, profile)) {
    f.id = Msg::kId;
    f.fd = profile == Profile::kFd;
    for (std::size_t i = 0; i < payload.size(); ++i) f.data[i] = payload[i];
    f.len = static_cast<std::uint8_t>(frame_length_for(payload.size(), profile));
    sink(static_cast<const Frame&>(f));
    return r;
  }
  Segmenter seg(Msg::kId, payload, transfer_id, profile);
  while (seg.next(f)) sink(static_cast<const Frame&>(f));
  transfer_id = static_cast<std::uint8_t>(transfer_id + 1u);
  return r;
}

}  // namespace hapticsim::protocol
