// The closed set of results of every protocol operation: the codec never throws, never allocates, it returns one
// of these. Kept small on purpose (libcanard style) so callers can switch over it exhaustively.
#pragma once

#include <cstdint>

namespace hapticsim::protocol {

enum class Error : std::uint8_t {
  kOk = 0,
  kTooShort,        // payload ends before the message does
  kBadLength,       // frame length is not what the message/profile allows (trailing bytes, bad DLC, header)
  kBufferTooSmall,  // encoder output buffer is shorter than the encoded message
  kBadEnum,         // an enumeration byte holds an undefined value
  kBadFlags,        // a flag set has bits the spec does not define
  kBadCount,        // an array count exceeds its capacity
  kNonFinite,       // a float32 field is NaN or infinite
  kUnknownId,       // CAN identifier is not part of the message set
  kCrc,             // multi-frame CRC mismatch
  kOutOfOrder,      // multi-frame: frame index is not the next one (a frame was lost); transfer dropped
  kDuplicate,       // multi-frame: the frame (or a whole completed transfer) was seen already; ignored
  kNoStart,         // multi-frame: continuation frame without a transfer in progress (stale)
  kTimeout,         // multi-frame: the transfer in progress timed out before this frame; dropped
  kTooLong,         // multi-frame: announced length exceeds the receiver capacity
  kNoSlot,          // multi-frame: every reassembly slot is busy with a live transfer
  kOutOfRange,      // a field breaks its spec `valid` rule or an index span (reserved value, beyond a capacity)
};

// Short stable name, for logs and test messages.
constexpr const char* error_name(Error e) noexcept {
  switch (e) {
    case Error::kOk: return "ok";
    case Error::kTooShort: return "too_short";
    case Error::kBadLength: return "bad_length";
    case Error::kBufferTooSmall: return "buffer_too_small";
    case Error::kBadEnum: return "bad_enum";
    case Error::kBadFlags: return "bad_flags";
    case Error::kBadCount: return "bad_count";
    case Error::kNonFinite: return "non_finite";
    case Error::kUnknownId: return "unknown_id";
    case Error::kCrc: return "crc";
    case Error::kOutOfOrder: return "out_of_order";
    case Error::kDuplicate: return "duplicate";
    case Error::kNoStart: return "no_start";
    case Error::kTimeout: return "timeout";
    case Error::kTooLong: return "too_long";
    case Error::kNoSlot: return "no_slot";
    case Error::kOutOfRange: return "out_of_range";
  }
  return "unknown";
}

// Result of encoding one message payload.
struct EncodeResult {
  Error error{Error::kOk};
  std::uint16_t size{0};   // bytes written
  bool saturated{false};   // a fixed-point field was clamped (or was NaN and sent as 0)
};

}  // namespace hapticsim::protocol
