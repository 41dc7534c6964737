"""Time bases for the emulator's fast loop.

VirtualClock: lock-step virtual time for deterministic tests; time advances only when the caller steps
it (from a test, from a step message, or to follow the bus clock's frame timestamps). Nothing reads the
wall clock, so a run gives the same numbers on a loaded CI machine as on an idle one.

RealTimeClock: a fixed-rate loop (1 kHz by default) on time.perf_counter_ns with absolute deadlines
(no drift accumulates), a sleep to just before each deadline and a spin for the rest; late ticks are
caught up rather than dropped; it records each tick's lateness so the run can report its jitter
(p50/p99/max) and the missed deadlines.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt


class VirtualClock:
    def __init__(self, period_s: float = 1e-3) -> None:
        self.period_s = period_s
        self.ticks = 0

    @property
    def now(self) -> float:
        return self.ticks * self.period_s

    def wait_next(self) -> float:
        """Advances one tick at once; returns the new time."""
        self.ticks += 1
        return self.now

    def advance_to(self, t: float) -> int:
        """Steps to time t (a bus timestamp); returns how many ticks were due."""
        due = max(0, int(np.floor(t / self.period_s + 1e-9)) - self.ticks)
        return due


@dataclass
class JitterStats:
    """Lateness of each tick's start against its deadline, kept in a preallocated array (no per-tick
    allocation; written at construction, so its pages are not first touched one by one during the run); `missed`: ticks that started a whole period or more late (they ran in a later slot);
    `skipped`: deadlines given up when the loop re-anchored after a stall."""
    keep: int = 100_000
    ticks: int = 0
    missed: int = 0
    skipped: int = 0
    late_ns: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __post_init__(self) -> None:
        if self.late_ns.size == 0:
            self.late_ns = np.full(self.keep, -1, dtype=np.int64)  # np.zeros maps pages it has not touched

    def record(self, late_ns: int, period_ns: int) -> None:
        if self.ticks < self.keep:
            self.late_ns[self.ticks] = late_ns
        self.ticks += 1
        if late_ns >= period_ns:
            self.missed += 1

    @property
    def late_s(self) -> list[float]:
        return (self.late_ns[:min(self.ticks, self.keep)] * 1e-9).tolist()

    def summary(self, last: int | None = None) -> dict[str, float]:
        """Over every kept tick, or the `last` ones (the live status line: cheap enough for 10 Hz)."""
        n = min(self.ticks, self.keep)
        lo = 0 if last is None else max(0, n - last)
        a = self.late_ns[lo:n] * 1e-3 if n > lo else np.zeros(1)
        return {"ticks": float(self.ticks), "missed": float(self.missed), "skipped": float(self.skipped),
                "p50_us": float(np.percentile(a, 50)), "p99_us": float(np.percentile(a, 99)),
                "max_us": float(a.max())}


class RealTimeClock:
    """A fixed-rate loop on integer nanoseconds (time.perf_counter_ns, no float drift).

    Each tick has an absolute deadline t0 + k * period. The loop sleeps until `spin_s` before it (the OS
    wakes a sleeper up to a few hundred microseconds late) and spins the rest on the clock, so the tick
    starts within microseconds of its deadline when the machine lets it. A late tick does not move the
    schedule: the next deadline is still one period after this one's, so a tick that overran is caught up
    by the next ones starting at once and the average rate stays at 1 kHz (a loop that re-anchors after
    every late tick loses those periods for good; `python -m hapticsim.emulator.bench` compares the two). Only a
    stall of more than `max_lag_ticks` periods (a suspended process, a machine far overloaded) re-anchors,
    counting the deadlines it gives up as `skipped`, so the loop never bursts through a long backlog."""

    def __init__(self, period_s: float = 1e-3, spin_s: float = 3e-4, max_lag_ticks: int = 20,
                 keep: int = 100_000) -> None:
        self.period_s = period_s
        self.period_ns = int(round(period_s * 1e9))
        self.spin_ns = int(round(spin_s * 1e9))
        self.max_lag_ns = max_lag_ticks * self.period_ns
        self.t0_ns = time.perf_counter_ns()
        self.deadline_ns = self.t0_ns
        self.ticks = 0
        self.stats = JitterStats(keep)

    @property
    def now(self) -> float:
        return (time.perf_counter_ns() - self.t0_ns) * 1e-9

    def wait_next(self) -> float:
        """Waits for the next deadline; returns the time since start (s)."""
        clock = time.perf_counter_ns
        self.ticks += 1
        deadline = self.deadline_ns + self.period_ns
        now = clock()
        if now - deadline > self.max_lag_ns:
            behind = (now - deadline) // self.period_ns
            self.stats.skipped += int(behind)
            deadline += behind * self.period_ns
        else:
            remaining = deadline - now - self.spin_ns
            if remaining > 0:
                time.sleep(remaining * 1e-9)
            while clock() < deadline:
                pass
        self.deadline_ns = deadline
        self.stats.record(clock() - deadline, self.period_ns)
        return (deadline - self.t0_ns) * 1e-9
