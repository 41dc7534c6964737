// The virtual CAN bus server: socketcand protocol on a loopback TCP port, one BusChannel per named channel.
//
// Single-threaded epoll loop. Each client that opens a channel is a node of that bus. Frames a node sends are
// queued on the bus model and, when their transmission ends, written to every other node in raw mode (and to the
// sender too when it asked for echo). A timerfd armed at the bus model's next event (with 1 ns timer slack) keeps
// delivery on time without busy waiting. Control commands (`vbus_*`, see README.md) are accepted on any
// connection. Output to a slow client is buffered up to max_output_bytes, after which frames to that client are
// dropped and counted: one stuck reader never stalls the bus.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vbus/bus_channel.hpp"

namespace hapticsim::vbus {

struct ChannelSpec {
  std::string name;
  BusTiming timing{};
};

struct ServerConfig {
  std::string host = "127.0.0.1";  // loopback only: 127.0.0.1 or ::1
  std::uint16_t port = 0;          // 0: a free port (see Server::port())
  std::vector<ChannelSpec> channels;
  BusChannel::Options options{};
  bool echo_default = false;
  // After answering < rawmode > the server holds frames to that client this long: python-can's handshake reads
  // the < ok > with one recv and compares it exactly, so a frame must not share that read.
  std::int64_t settle_ns = 50'000'000;
  std::size_t max_output_bytes = 8u << 20;
};

class Server {
 public:
  explicit Server(ServerConfig config);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Bind and listen. Returns false with a message naming the address on failure.
  bool start(std::string& error);
  [[nodiscard]] std::uint16_t port() const noexcept { return port_; }
  // Serve until stop() is called (from any thread or a signal handler).
  void run();
  void stop() noexcept;

 private:
  struct Session;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_ = 0;
};

}  // namespace hapticsim::vbus
