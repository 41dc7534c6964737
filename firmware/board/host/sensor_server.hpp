// The native board's sensor link: the QEMU image's UART1 protocol (SENSOR_LINK.md: pose samples in, their
// acknowledgements out, in the UART framing of tools/hapticsim/vbus/UART_FRAMING.md) over a TCP server socket
// on loopback, so the same bench client (firmware/tools/qemu_sensor_link.py SensorLink) drives both boards.
// One client at a time; a new connection replaces the old one. Non-blocking: poll() never waits. The decoder
// and the output buffer are fixed-size; an acknowledgement that does not fit is dropped (the bench retries).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "app/uart_frame_link.hpp"
#include "protocol/transport.hpp"

namespace hapticsim::board::native {

class SensorServer {
 public:
  SensorServer() = default;
  ~SensorServer();
  SensorServer(const SensorServer&) = delete;
  SensorServer& operator=(const SensorServer&) = delete;

  // Binds and listens on host:port (port 0: a free one). False with `error` set when that fails.
  bool open(const std::string& host, std::uint16_t port, std::string* error);
  std::uint16_t port() const { return port_; }

  // Accepts a waiting client, reads what it sent and calls on_frame(ctx, frame) for each complete packet;
  // then writes out what is pending.
  void poll(void (*on_frame)(void* ctx, const protocol::Frame& f), void* ctx);
  // Queues one frame to the client (dropped when no client or no room).
  void send(const protocol::Frame& f);

  bool connected() const { return client_ >= 0; }
  std::uint32_t clients() const { return clients_; }
  const fw::UartLinkCounters& rx_counters() const { return rx_.counters(); }

 private:
  void close_client();
  void flush();

  int listen_ = -1;
  int client_ = -1;
  std::uint16_t port_ = 0;
  std::uint32_t clients_ = 0;
  fw::UartFrameDecoder rx_{};
  std::uint8_t out_[4096]{};
  std::size_t out_len_ = 0;
};

}  // namespace hapticsim::board::native
