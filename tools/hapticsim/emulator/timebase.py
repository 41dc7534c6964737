"""Time bases for the emulator's fast loop.

VirtualClock: lock-step virtual time for deterministic tests; time advances only when the caller steps
it (from a test, from a step message, or to follow the bus clock's frame timestamps). Nothing reads the
wall clock, so a run gives the same numbers on a loaded CI machine as on an idle one.

RealTimeClock: a fixed-rate loop (1 kHz by default) against time.perf_counter with absolute deadlines
(no drift accumulates) and a final short spin for precision; it records each tick's lateness so the run
can report its jitter (p50/p99/max) and the missed deadlines.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np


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
    ticks: int = 0
    missed: int = 0
    late_s: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, float]:
        a = np.asarray(self.late_s) if self.late_s else np.zeros(1)
        return {"ticks": float(self.ticks), "missed": float(self.missed),
                "p50_us": float(np.percentile(a, 50) * 1e6), "p99_us": float(np.percentile(a, 99) * 1e6),
                "max_us": float(a.max() * 1e6)}


class RealTimeClock:
    def __init__(self, period_s: float = 1e-3, spin_s: float = 2e-4, keep: int = 100_000) -> None:
        self.period_s = period_s
        self.spin_s = spin_s
        self.keep = keep
        self.t0 = time.perf_counter()
        self.ticks = 0
        self.stats = JitterStats()

    @property
    def now(self) -> float:
        return time.perf_counter() - self.t0

    def wait_next(self) -> float:
        """Sleeps until the next deadline; a deadline already past counts as missed and the loop
        re-anchors instead of bursting to catch up (a haptic loop must not run ticks back to back)."""
        self.ticks += 1
        deadline = self.t0 + self.ticks * self.period_s
        now = time.perf_counter()
        if now > deadline + self.period_s:
            self.stats.missed += 1
            self.t0 = now - self.ticks * self.period_s
            deadline = now
        remaining = deadline - now - self.spin_s
        if remaining > 0:
            time.sleep(remaining)
        while time.perf_counter() < deadline:
            pass
        late = time.perf_counter() - deadline
        self.stats.ticks += 1
        if len(self.stats.late_s) < self.keep:
            self.stats.late_s.append(late)
        return self.now
