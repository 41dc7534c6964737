// The CAN transport interface the host and the tests use: non-blocking send and receive with timestamps.
//
// Contract (all implementations):
//  - send() never blocks. It either takes the frame (Status::Ok) or says why not; a frame that was refused is
//    not retried by the transport.
//  - receive() never blocks. It first does whatever socket work is pending (connect, handshake, read), then moves
//    up to out.size() frames into out, oldest first, and returns how many. Received frames carry the bus timestamp.
//  - poll(timeout) waits at most `timeout` for a frame or a state change, doing reconnects and flushes meanwhile.
//  - A transport whose peer goes away reconnects by itself (with back-off); state() tells where it is.
//  - No allocation per frame once the queues have reached their capacity at construction.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "transport/can_frame.hpp"

namespace hapticsim::transport {

enum class Status : std::uint8_t {
  kOk,            // taken for transmission
  kWouldBlock,    // the outgoing buffer is full; try again after poll()
  kNotConnected,  // no link right now (connecting, reconnecting, or no interface)
  kInvalid,       // the frame cannot be sent (see frame_problem) or the transport cannot carry it
};

enum class LinkState : std::uint8_t { kDisconnected, kConnecting, kReady };

[[nodiscard]] constexpr const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kWouldBlock: return "would-block";
    case Status::kNotConnected: return "not-connected";
    case Status::kInvalid: return "invalid";
  }
  return "?";
}

struct TransportStats {
  std::uint64_t sent = 0;
  std::uint64_t received = 0;
  std::uint64_t rx_overruns = 0;    // frames lost because the receive queue was full
  std::uint64_t protocol_errors = 0;  // unparseable input from the peer
  std::uint64_t connects = 0;       // successful (re)connections
  std::uint64_t tx_confirmed = 0;   // own frames the bus echoed as transmitted (confirming transports)
  std::uint64_t tx_refused = 0;     // own frames the bus reported dropped (its transmit queue full, bus-off, cut)
};

class Transport {
 public:
  Transport() = default;
  Transport(const Transport&) = delete;
  Transport& operator=(const Transport&) = delete;
  virtual ~Transport() = default;

  virtual Status send(const CanFrame& frame) = 0;
  // Sends `frames` in order, as one write where the transport can, so the frames of one transfer reach the bus
  // together: a sender descheduled or busy between two of them cannot space them out beyond the receiver's
  // reassembly timeout. Returns how many were taken (it stops at the first refused frame).
  virtual std::size_t send_many(std::span<const CanFrame> frames) {
    std::size_t n = 0;
    while (n < frames.size() && send(frames[n]) == Status::kOk) ++n;
    return n;
  }
  virtual std::size_t receive(std::span<CanFrame> out) = 0;
  virtual void poll(std::chrono::nanoseconds timeout) = 0;
  [[nodiscard]] virtual LinkState state() const = 0;
  [[nodiscard]] virtual TransportStats stats() const = 0;
  // How many frames send() takes now without kWouldBlock, so that a multi-frame transfer goes out whole or not at
  // all; SIZE_MAX when the transport cannot tell.
  [[nodiscard]] virtual std::size_t tx_room() const { return std::numeric_limits<std::size_t>::max(); }
  // Whether own frames come back from receive() flagged kFlagOwn once they completed on the bus.
  [[nodiscard]] virtual bool confirms_own() const { return false; }
};

// Wall clock in ns since the Unix epoch: the time base of bus timestamps (socketcand sends gettimeofday time).
[[nodiscard]] std::int64_t wall_clock_ns() noexcept;

}  // namespace hapticsim::transport
