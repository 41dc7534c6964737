// CAN frames over a byte stream (UART0 of the QEMU image <-> hapticsim.vbus.uart_bridge), following
// tools/hapticsim/vbus/UART_FRAMING.md exactly:
//   packet = type_flags u8 | can_id u32 LE | length u8 | data | CRC-16/CCITT-FALSE u16 BE (over all before it)
//   wire   = COBS(packet) 0x00
// Only standard-id frames are passed up (the protocol uses 11-bit ids); extended ones are counted and dropped.
// Encoding and decoding are O(frame), allocation-free; the decoder is fed one byte at a time from the UART.
#pragma once

#include <cstddef>
#include <cstdint>

#include "protocol/transport.hpp"

namespace hapticsim::fw {

inline constexpr std::size_t kUartMaxPacket = 1 + 4 + 1 + 64 + 2;       // 72
inline constexpr std::size_t kUartMaxEncoded = kUartMaxPacket + 1;      // COBS adds one byte below 254
inline constexpr std::size_t kUartMaxWire = kUartMaxEncoded + 1;        // plus the 0x00 delimiter

// Writes the wire bytes of `f` (COBS packet + delimiter) to out[0..kUartMaxWire); returns their count, or 0
// when the frame is not encodable (length not valid for its format). FD frames are sent with BRS.
std::size_t uart_encode_frame(const protocol::Frame& f, std::uint8_t* out);

struct UartLinkCounters {
  std::uint32_t frames = 0;
  std::uint32_t dropped = 0;   // malformed packets of any kind (see UART_FRAMING.md's list)
  std::uint32_t ignored = 0;   // well-formed but not for us: extended ids, reserved packet types
};

class UartFrameDecoder {
 public:
  // Feeds one received byte; true when it completed a valid frame, written to *out.
  bool push(std::uint8_t byte, protocol::Frame* out);
  const UartLinkCounters& counters() const { return counters_; }

 private:
  bool finish(protocol::Frame* out);
  std::uint8_t buf_[kUartMaxEncoded]{};
  std::size_t n_ = 0;
  bool overflow_ = false;
  UartLinkCounters counters_{};
};

}  // namespace hapticsim::fw
