#include "app/host_watchdog.hpp"

namespace hapticsim::fw {

void HostWatchdog::configure(std::uint32_t timeout_ticks, std::uint32_t ramp_ticks) {
  const std::uint32_t new_ramp = ramp_ticks == 0 ? 1u : ramp_ticks;
  // Keep the current enable fraction (rounded down, towards less force) under the new ramp length.
  const std::uint64_t scaled = static_cast<std::uint64_t>(level_) * new_ramp / ramp_ticks_;
  level_ = static_cast<std::uint32_t>(scaled);
  ramp_ticks_ = new_ramp;
  timeout_ticks_ = timeout_ticks == 0 ? 1u : timeout_ticks;
}

void HostWatchdog::arm() {
  status_ = Status::kArmed;
  silent_ = 0;
  fed_ = false;
}

void HostWatchdog::disarm() { status_ = Status::kDisarmed; }

void HostWatchdog::feed() {
  // Takes effect at the next tick: the tick in which traffic arrived is not a silent tick.
  if (status_ == Status::kArmed) fed_ = true;
}

bool HostWatchdog::tick() {
  bool expired_now = false;
  if (status_ == Status::kArmed) {
    if (fed_) {
      silent_ = 0;
      fed_ = false;
    } else if (silent_ < timeout_ticks_) {
      ++silent_;
    }
    if (silent_ >= timeout_ticks_) {
      status_ = Status::kExpired;
      ++expiries_;
      expired_now = true;
    }
  }
  if (status_ == Status::kArmed) {
    if (level_ < ramp_ticks_) ++level_;
  } else if (level_ > 0) {
    --level_;
  }
  return expired_now;
}

}  // namespace hapticsim::fw
