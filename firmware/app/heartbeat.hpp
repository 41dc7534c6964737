// The board's heartbeat: a status message every `period` ticks carrying a wrapping sequence number,
// the state, the fault flags and the uptime, so the host can see the board alive, notice a reset (uptime
// going back) and notice lost heartbeats (sequence gaps).
#pragma once

#include <cstdint>

#include "app/state_machine.hpp"

namespace hapticsim::fw {

struct HeartbeatPayload {
  std::uint8_t sequence = 0;
  State state = State::kBoot;
  std::uint8_t watchdog_status = 0;   // HostWatchdog::Status
  std::uint32_t fault_flags = 0;
  std::uint32_t uptime_ticks = 0;
};

class Heartbeat {
 public:
  explicit Heartbeat(std::uint32_t period_ticks) { set_period(period_ticks); }
  void set_period(std::uint32_t period_ticks) { period_ = period_ticks == 0 ? 1u : period_ticks; }
  std::uint32_t period() const { return period_; }

  // Once per tick; true on the ticks a heartbeat is due (the first one on the first tick).
  bool tick() {
    const bool due = countdown_ == 0;
    countdown_ = due ? period_ - 1 : countdown_ - 1;
    return due;
  }
  // Builds the next payload and advances the sequence.
  HeartbeatPayload make(State s, std::uint8_t watchdog_status, std::uint32_t faults, std::uint32_t uptime) {
    HeartbeatPayload p{sequence_, s, watchdog_status, faults, uptime};
    sequence_ = static_cast<std::uint8_t>(sequence_ + 1u);
    return p;
  }

 private:
  std::uint32_t period_ = 1;
  std::uint32_t countdown_ = 0;
  std::uint8_t sequence_ = 0;
};

}  // namespace hapticsim::fw
