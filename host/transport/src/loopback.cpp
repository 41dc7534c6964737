#include "transport/loopback.hpp"

#include <algorithm>
#include <ctime>

namespace hapticsim::transport {

std::int64_t wall_clock_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

struct LoopbackBus::Shared {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<LoopbackEndpoint*> endpoints;
  bool echo = false;
};

LoopbackBus::LoopbackBus(bool echo) : shared_(std::make_shared<Shared>()) { shared_->echo = echo; }
LoopbackBus::~LoopbackBus() = default;

std::unique_ptr<LoopbackEndpoint> LoopbackBus::connect(std::size_t rx_capacity) {
  return std::make_unique<LoopbackEndpoint>(shared_, rx_capacity);
}

LoopbackEndpoint::LoopbackEndpoint(std::shared_ptr<LoopbackBus::Shared> bus, std::size_t rx_capacity)
    : bus_(std::move(bus)), rx_(rx_capacity) {
  const std::lock_guard<std::mutex> lock(bus_->mutex);
  bus_->endpoints.push_back(this);
}

LoopbackEndpoint::~LoopbackEndpoint() {
  const std::lock_guard<std::mutex> lock(bus_->mutex);
  auto& v = bus_->endpoints;
  v.erase(std::remove(v.begin(), v.end(), this), v.end());
}

Status LoopbackEndpoint::send(const CanFrame& frame) {
  if (!frame_problem(frame).empty()) return Status::kInvalid;
  CanFrame stamped = frame;
  stamped.timestamp_ns = wall_clock_ns();
  {
    const std::lock_guard<std::mutex> lock(bus_->mutex);
    for (LoopbackEndpoint* e : bus_->endpoints) {
      if (e == this && !bus_->echo) continue;
      if (e->rx_.push(stamped)) {
        ++e->stats_.received;
      } else {
        ++e->stats_.rx_overruns;
      }
    }
    ++stats_.sent;
  }
  bus_->cv.notify_all();
  return Status::kOk;
}

std::size_t LoopbackEndpoint::receive(std::span<CanFrame> out) {
  const std::lock_guard<std::mutex> lock(bus_->mutex);
  std::size_t n = 0;
  while (n < out.size() && rx_.pop(out[n])) ++n;
  return n;
}

void LoopbackEndpoint::poll(std::chrono::nanoseconds timeout) {
  std::unique_lock<std::mutex> lock(bus_->mutex);
  bus_->cv.wait_for(lock, timeout, [this] { return !rx_.empty(); });
}

TransportStats LoopbackEndpoint::stats() const {
  const std::lock_guard<std::mutex> lock(bus_->mutex);
  return stats_;
}

}  // namespace hapticsim::transport
