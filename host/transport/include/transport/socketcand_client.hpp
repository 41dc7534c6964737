// socketcand client transport: talks to the project's virtual bus (or a real socketcand) over TCP.
//
// Runs the handshake (< hi >, < open CH > / < ok >, < rawmode > / < ok >) without blocking, then carries frames
// as < send >/< frame > (classic) and < fdsend >/< fdframe > (CAN FD). When the server goes away the client
// closes, waits (back-off doubling from reconnect_min to reconnect_max) and connects again; frames offered while
// not ready are refused with Status::kNotConnected rather than queued, because stale control frames replayed
// after a reconnect are worse than lost ones. Remote frames are refused (socketcand raw mode has no RTR form).
// Memory: the receive ring (rx_capacity frames) and the text buffers; nothing per frame after warm-up.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

#include "transport/frame_ring.hpp"
#include "transport/socketcand_codec.hpp"
#include "transport/transport.hpp"

namespace hapticsim::transport {

struct SocketcandConfig {
  std::string host = "127.0.0.1";  // numeric IPv4 or IPv6 address
  std::uint16_t port = 29536;
  std::string channel = "can0";
  std::chrono::milliseconds reconnect_min{20};
  std::chrono::milliseconds reconnect_max{1000};
  std::size_t rx_capacity = 8192;
  std::size_t tx_buffer_bytes = 256 * 1024;  // unsent text beyond this makes send() return kWouldBlock
  bool receive_own = false;  // ask the virtual bus to echo our own frames (its `< vbus_echo on >` extension)
  // > 0: flow control by confirmation. The client asks the virtual bus for its own frames back (`< vbus_echo on >`)
  // and keeps at most this many frames in flight (sent, neither echoed as transmitted nor reported dropped):
  // send() returns kWouldBlock beyond that, so the node's queue on the bus never overflows when it is longer than
  // the window. Echoes are received flagged kFlagOwn. A server without the extension answers with an error and
  // the client carries on without confirmation. A frame in flight longer than confirm_timeout counts as lost.
  std::size_t confirm_window = 0;
  std::chrono::milliseconds confirm_timeout{2000};
};

class SocketcandClient final : public Transport {
 public:
  explicit SocketcandClient(SocketcandConfig config);
  ~SocketcandClient() override;

  Status send(const CanFrame& frame) override;
  // One service pass, every frame appended, one socket write (see Transport::send_many).
  std::size_t send_many(std::span<const CanFrame> frames) override;
  std::size_t receive(std::span<CanFrame> out) override;
  void poll(std::chrono::nanoseconds timeout) override;
  [[nodiscard]] LinkState state() const override;
  [[nodiscard]] TransportStats stats() const override { return stats_; }
  [[nodiscard]] std::size_t tx_room() const override;
  [[nodiscard]] bool confirms_own() const override { return confirming_; }

  // Poll until the link is ready, the server refused the handshake (refused()) or the timeout passes; returns
  // whether it is ready. A refusal ends the wait at once: the server answered and will answer the same again.
  bool wait_ready(std::chrono::nanoseconds timeout);
  // Why the link is not (or no longer) ready: the connect error, the server's own reply to the handshake (e.g.
  // "error open: unknown channel 'x', expected one of can0") or the server closing; empty while ready.
  [[nodiscard]] const std::string& last_error() const noexcept { return last_error_; }
  // The server answered the handshake with something other than ok (an unknown channel, say) since the last
  // ready link. The client still retries in the background: the server may be reconfigured.
  [[nodiscard]] bool refused() const noexcept { return refused_; }
  // The socket (for an external epoll), -1 while disconnected.
  [[nodiscard]] int fd() const noexcept { return fd_; }
  // The local TCP port of the current connection (the virtual bus lists nodes by it), 0 while disconnected.
  [[nodiscard]] std::uint16_t local_port() const noexcept { return local_port_; }
  // Drop the connection now (tests use it); the client reconnects after the back-off.
  void disconnect();

 private:
  enum class Phase : std::uint8_t { kIdle, kConnecting, kAwaitHi, kAwaitOpen, kAwaitRaw, kReady };
  void service();
  Status append(const CanFrame& frame);  // checks and appends one frame's element, no write
  void start_connect(std::int64_t now);
  void check_connect();
  void read_input();
  void handle(std::string_view inner);
  void write_text(std::string_view text);
  void flush();
  void close_link();
  void refuse(std::string_view inner);
  void confirm(CanFrame& f);
  void dropped_by_bus();
  void expire_in_flight(std::int64_t now);

  SocketcandConfig cfg_;
  Phase phase_ = Phase::kIdle;
  int fd_ = -1;
  std::uint16_t local_port_ = 0;
  std::int64_t next_attempt_ns_ = 0;
  std::int64_t backoff_ns_;
  socketcand::ElementReader reader_;
  socketcand::Tokens tokens_;
  std::string out_;
  std::size_t out_pos_ = 0;
  FrameRing rx_;
  TransportStats stats_{};
  std::string last_error_;
  bool refused_ = false;
  FrameRing in_flight_;      // confirm_window: own frames sent and not yet answered (timestamp_ns: mono send time)
  bool confirming_ = false;  // flow control by confirmation is on for this link
  bool echo_asked_ = false;  // < vbus_echo on > sent, its answer not yet read
};

}  // namespace hapticsim::transport
