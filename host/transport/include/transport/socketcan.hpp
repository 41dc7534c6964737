// Linux SocketCAN transport (CAN_RAW with CAN FD frames enabled) for real benches and vcan.
//
// Non-blocking raw socket bound to one interface. If the interface is missing or goes down the transport closes
// and retries after a back-off, like the socketcand client. Machines without AF_CAN (containers, CI) get
// LinkState::kDisconnected and a reason from last_error(); tests check available() and skip with that reason.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "transport/frame_ring.hpp"
#include "transport/transport.hpp"

namespace hapticsim::transport {

struct SocketCanConfig {
  std::string interface = "can0";
  bool fd_frames = true;         // CAN_RAW_FD_FRAMES: send and receive CAN FD frames
  bool receive_own = false;      // CAN_RAW_RECV_OWN_MSGS
  std::chrono::milliseconds reconnect_interval{200};
  std::size_t rx_capacity = 8192;
};

class SocketCan final : public Transport {
 public:
  explicit SocketCan(SocketCanConfig config);
  ~SocketCan() override;

  // Whether this machine can open CAN_RAW sockets at all; `reason` says why not.
  static bool available(std::string& reason);

  Status send(const CanFrame& frame) override;
  std::size_t receive(std::span<CanFrame> out) override;
  void poll(std::chrono::nanoseconds timeout) override;
  [[nodiscard]] LinkState state() const override { return fd_ >= 0 ? LinkState::kReady : LinkState::kDisconnected; }
  [[nodiscard]] TransportStats stats() const override { return stats_; }
  [[nodiscard]] const std::string& last_error() const noexcept { return last_error_; }

 private:
  void try_open();
  void close_socket();
  void read_input();

  SocketCanConfig cfg_;
  int fd_ = -1;
  std::int64_t next_attempt_ns_ = 0;
  std::string last_error_;
  FrameRing rx_;
  TransportStats stats_{};
};

}  // namespace hapticsim::transport
