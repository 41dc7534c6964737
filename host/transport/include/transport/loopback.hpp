// In-process loopback bus for unit tests: every frame one endpoint sends is received by every other endpoint of
// the same LoopbackBus (and by the sender too when echo is on, like SocketCAN's CAN_RAW_RECV_OWN_MSGS).
// No timing model and no faults: it is the ideal bus. Thread-safe (one mutex per bus).
#pragma once

#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include "transport/frame_ring.hpp"
#include "transport/transport.hpp"

namespace hapticsim::transport {

class LoopbackEndpoint;

class LoopbackBus {
 public:
  struct Shared;
  explicit LoopbackBus(bool echo = false);
  ~LoopbackBus();
  LoopbackBus(const LoopbackBus&) = delete;
  LoopbackBus& operator=(const LoopbackBus&) = delete;
  // A new endpoint with a receive queue of rx_capacity frames. Endpoints may outlive the bus object.
  [[nodiscard]] std::unique_ptr<LoopbackEndpoint> connect(std::size_t rx_capacity = 1024);

 private:
  std::shared_ptr<Shared> shared_;
};

class LoopbackEndpoint final : public Transport {
 public:
  LoopbackEndpoint(std::shared_ptr<LoopbackBus::Shared> bus, std::size_t rx_capacity);
  ~LoopbackEndpoint() override;
  Status send(const CanFrame& frame) override;
  std::size_t receive(std::span<CanFrame> out) override;
  void poll(std::chrono::nanoseconds timeout) override;
  [[nodiscard]] LinkState state() const override { return LinkState::kReady; }
  [[nodiscard]] TransportStats stats() const override;

 private:
  friend class LoopbackBus;
  std::shared_ptr<LoopbackBus::Shared> bus_;
  FrameRing rx_;  // guarded by bus_->mutex
  TransportStats stats_{};  // guarded by bus_->mutex
};

}  // namespace hapticsim::transport
