// The run's time base: seconds since the session started, from the steady clock. Every part of a session
// reads the same clock, so rate limits, timeouts and the summary's rates agree.
#pragma once
#include <chrono>

namespace hapticsim::app {

class SessionClock {
 public:
  using Clock = std::chrono::steady_clock;
  void start() { t0_ = Clock::now(); }
  [[nodiscard]] double now() const { return seconds_since(t0_); }
  [[nodiscard]] static double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  }

 private:
  Clock::time_point t0_ = Clock::now();
};

}  // namespace hapticsim::app
