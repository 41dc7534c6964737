// The native board's stand-in for its tick timer: decides, from a monotonic clock reading, how many fast-loop
// ticks are due. A board's timer interrupt fires every period; a host process can be descheduled, so a late
// wake-up owes several ticks. They run back to back (device time keeps up with the wall clock) up to
// `max_catchup`; ticks owed beyond that are skipped (device time falls behind; a tick storm after a long stall
// would only replay stale poses). Every tick that starts one period or more after its deadline is an overrun.
// Pure arithmetic on the readings it is given: O(1), no allocation, no clock of its own.
#pragma once

#include <cstdint>

namespace hapticsim::board::native {

struct TickStats {
  std::uint64_t ticks = 0;      // ticks run
  std::uint64_t overruns = 0;   // ticks run one period or more after their deadline
  std::uint64_t skipped = 0;    // ticks owed beyond the catch-up bound, not run
  std::int64_t max_late_ns = 0; // largest lateness of a tick's start behind its deadline
};

class TickScheduler {
 public:
  // period_ns > 0, max_catchup >= 1. The first tick is due at start_ns.
  TickScheduler(std::int64_t start_ns, std::int64_t period_ns, std::uint32_t max_catchup)
      : next_ns_(start_ns), period_ns_(period_ns), max_catchup_(max_catchup) {}

  // The ticks to run now (0 when the next deadline has not come); the deadlines they stand for are consumed.
  std::uint32_t due(std::int64_t now_ns) {
    if (now_ns < next_ns_) return 0;
    const std::int64_t owed64 = (now_ns - next_ns_) / period_ns_ + 1;
    std::int64_t run = owed64;
    if (owed64 > static_cast<std::int64_t>(max_catchup_)) {
      run = max_catchup_;
      const std::int64_t skip = owed64 - run;
      stats_.skipped += static_cast<std::uint64_t>(skip);
      next_ns_ += skip * period_ns_;
    }
    // Tick i of this batch starts (about) now, against the deadline next_ns_ + i * period.
    for (std::int64_t i = 0; i < run; ++i) {
      const std::int64_t late = now_ns - (next_ns_ + i * period_ns_);
      if (late > stats_.max_late_ns) stats_.max_late_ns = late;
      if (late >= period_ns_) ++stats_.overruns;
    }
    next_ns_ += run * period_ns_;
    stats_.ticks += static_cast<std::uint64_t>(run);
    return static_cast<std::uint32_t>(run);
  }

  std::int64_t next_deadline_ns() const { return next_ns_; }
  std::int64_t period_ns() const { return period_ns_; }
  const TickStats& stats() const { return stats_; }

 private:
  std::int64_t next_ns_;
  std::int64_t period_ns_;
  std::uint32_t max_catchup_;
  TickStats stats_{};
};

}  // namespace hapticsim::board::native
