// Reassembly of multi-frame transfers (transport.hpp) with fixed memory.
//
// Contract of feed(id, data, now_us):
//   - single-frame ids: the frame length is checked against the profile, the data is returned as the payload
//     (decode() then checks the zero padding);
//   - multi-frame ids: frames are accepted strictly in order. The result tells what happened to the frame:
//       complete            last frame of a transfer whose CRC matched: payload spans the slot buffer and stays
//                           valid until the next feed() of the same id;
//       kOk, not complete   frame accepted, transfer pending;
//       kDuplicate          the same frame again (CAN retransmission, a bridge echo) or a replay of the transfer
//                           just completed: ignored, the transfer in progress continues;
//       kOutOfOrder         a frame is missing: the transfer is dropped (the sender's next transfer restarts);
//       kNoStart            a continuation without its start (a stale frame of an earlier transfer);
//       kTimeout            the transfer it belongs to was silent for longer than the timeout and was dropped;
//       kBadLength/kTooLong/kCrc/kNoSlot/kUnknownId   malformed or unaffordable input, dropped.
//   A frame 0 with a new transfer id always starts over (the old transfer lost its tail).
// Time: O(frame length + Slots) per frame, plus O(payload) for the CRC of the last frame. Memory: Slots slots of
// Capacity + 2 bytes; no allocation. Each slot serves one message id at a time.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "protocol/crc16.hpp"
#include "protocol/error.hpp"
#include "protocol/transport.hpp"
#include "protocol/wire.hpp"

namespace hapticsim::protocol {

struct FeedResult {
  Error error{Error::kOk};
  bool complete{false};
  std::uint16_t id{0};
  std::span<const std::uint8_t> payload{};
};

template <std::size_t Slots, std::size_t Capacity>
class Reassembler {
  static_assert(Slots >= 1, "at least one slot");
  static_assert(Capacity >= 1 && Capacity <= 0xFFFF, "capacity must fit the 16-bit transfer length");

 public:
  constexpr Reassembler(Profile profile, std::uint64_t timeout_us) noexcept : profile_(profile), timeout_us_(timeout_us) {}

  constexpr FeedResult feed(std::uint16_t id, std::span<const std::uint8_t> data, std::uint64_t now_us) noexcept {
    if (max_payload_size(id) == 0) return fail(id, Error::kUnknownId);
    const std::size_t cap = frame_capacity(profile_);
    if (data.size() > cap || (profile_ == Profile::kFd && !fd_valid_length(data.size()))) {
      return fail(id, Error::kBadLength);
    }
    if (!is_multi_frame(id, profile_)) return {Error::kOk, true, id, data};
    if (data.size() < kMultiFrameHeader) return fail(id, Error::kBadLength);
    const std::uint8_t tid = data[0];
    const std::size_t index = static_cast<std::size_t>(data[1]) | (static_cast<std::size_t>(data[2]) << 8);

    Slot* slot = find(id);
    bool expired = false;
    if (slot != nullptr && slot->active && now_us - slot->last_us > timeout_us_) {
      slot->active = false;
      expired = true;
    }
    if (index == 0) return start(slot, id, tid, data, now_us);
    if (slot == nullptr || !slot->active) {
      if (expired) return fail(id, Error::kTimeout);
      if (slot != nullptr && slot->done_valid && slot->done_tid == tid && now_us - slot->done_us <= timeout_us_) {
        return fail(id, Error::kDuplicate);
      }
      return fail(id, Error::kNoStart);
    }
    if (tid != slot->tid) return fail(id, Error::kNoStart);
    if (index + 1 == slot->next_index) return fail(id, Error::kDuplicate);
    if (index != slot->next_index) {
      slot->active = false;
      return fail(id, Error::kOutOfOrder);
    }
    return append(*slot, data, now_us);
  }

  // Drops transfers silent for longer than the timeout (frees their slots). Optional: feed() also expires lazily.
  constexpr void expire(std::uint64_t now_us) noexcept {
    for (Slot& s : slots_) {
      if (s.active && now_us - s.last_us > timeout_us_) s.active = false;
    }
  }

  [[nodiscard]] constexpr std::size_t active_transfers() const noexcept {
    std::size_t n = 0;
    for (const Slot& s : slots_) n += s.active ? 1u : 0u;
    return n;
  }

 private:
  struct Slot {
    bool used{false};
    bool active{false};
    bool done_valid{false};
    std::uint16_t id{0};
    std::uint8_t tid{0};
    std::uint8_t done_tid{0};
    std::size_t next_index{0};
    std::size_t length{0};    // payload bytes announced
    std::size_t received{0};  // stream bytes after the length field (payload + CRC) stored so far
    std::uint64_t last_us{0};
    std::uint64_t done_us{0};
    std::array<std::uint8_t, Capacity + kMultiFrameCrc> buf{};
  };

  static constexpr FeedResult fail(std::uint16_t id, Error e) noexcept { return {e, false, id, {}}; }

  constexpr Slot* find(std::uint16_t id) noexcept {
    for (Slot& s : slots_) {
      if (s.used && s.id == id) return &s;
    }
    return nullptr;
  }

  constexpr Slot* claim(std::uint16_t id, std::uint64_t now_us) noexcept {
    Slot* idle = nullptr;
    for (Slot& s : slots_) {
      if (!s.used) {
        s = Slot{};
        s.used = true;
        s.id = id;
        return &s;
      }
      const bool free_now = !s.active || now_us - s.last_us > timeout_us_;
      if (free_now && (idle == nullptr || s.last_us < idle->last_us)) idle = &s;
    }
    if (idle == nullptr) return nullptr;
    idle->used = true;
    idle->active = false;
    idle->done_valid = false;
    idle->id = id;
    return idle;
  }

  constexpr FeedResult start(Slot* slot, std::uint16_t id, std::uint8_t tid, std::span<const std::uint8_t> data,
                             std::uint64_t now_us) noexcept {
    if (data.size() < kMultiFrameHeader + kMultiFrameStartExtra) return fail(id, Error::kBadLength);
    const std::size_t length = static_cast<std::size_t>(data[3]) | (static_cast<std::size_t>(data[4]) << 8);
    if (length > Capacity || length > max_payload_size(id)) return fail(id, Error::kTooLong);
    if (slot != nullptr) {
      if (slot->active && slot->tid == tid) return fail(id, Error::kDuplicate);
      if (!slot->active && slot->done_valid && slot->done_tid == tid && now_us - slot->done_us <= timeout_us_) {
        return fail(id, Error::kDuplicate);
      }
    } else {
      slot = claim(id, now_us);
      if (slot == nullptr) return fail(id, Error::kNoSlot);
    }
    slot->active = true;
    slot->tid = tid;
    slot->next_index = 0;
    slot->length = length;
    slot->received = 0;
    return append(*slot, data, now_us);
  }

  constexpr FeedResult append(Slot& s, std::span<const std::uint8_t> data, std::uint64_t now_us) noexcept {
    const std::size_t per = frame_capacity(profile_) - kMultiFrameHeader;
    const std::size_t stream = kMultiFrameStartExtra + s.length + kMultiFrameCrc;
    const std::size_t offset = s.next_index * per;
    const std::size_t left = stream - offset;
    const std::size_t n = left < per ? left : per;
    if (data.size() != frame_length_for(kMultiFrameHeader + n, profile_)) {
      s.active = false;
      return fail(s.id, Error::kBadLength);
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t pos = offset + i;
      if (pos >= kMultiFrameStartExtra) s.buf[pos - kMultiFrameStartExtra] = data[kMultiFrameHeader + i];
    }
    s.received = offset + n;
    s.last_us = now_us;
    ++s.next_index;
    if (s.received < stream) return {Error::kOk, false, s.id, {}};
    s.active = false;
    s.done_valid = true;
    s.done_tid = s.tid;
    s.done_us = now_us;
    const std::span<const std::uint8_t> payload(s.buf.data(), s.length);
    const std::uint16_t want = static_cast<std::uint16_t>(s.buf[s.length] | (s.buf[s.length + 1] << 8));
    if (crc16(payload) != want) return fail(s.id, Error::kCrc);
    return {Error::kOk, true, s.id, payload};
  }

  Profile profile_;
  std::uint64_t timeout_us_;
  std::array<Slot, Slots> slots_{};
};

}  // namespace hapticsim::protocol
