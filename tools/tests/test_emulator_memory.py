"""The emulator's memory at run time is flat by design: nothing kept per tick, preallocated records written when
they are made (not first touched page by page as a long run fills them)."""
from __future__ import annotations

from pathlib import Path

import can
import numpy as np

from hapticsim.emulator.emulator import Emulator
from hapticsim.emulator.scenarios import make_scenario
from hapticsim.emulator.timebase import RealTimeClock


def resident_kib() -> int:
    for ln in Path("/proc/self/status").read_text().splitlines():
        if ln.startswith("VmRSS:"):
            return int(ln.split()[1])
    raise AssertionError("no VmRSS in /proc/self/status")


def test_the_run_time_emulator_keeps_no_per_tick_trace() -> None:
    bus = can.Bus(interface="virtual", channel="emulator-memory", receive_own_messages=False)
    try:
        emu = Emulator(bus, make_scenario("press-slide", np.zeros(3)))
        emu.step_n(5000)
        tr = emu.closed.trace
        assert [len(getattr(tr, k)) for k in ("t", "target", "position", "measured", "force", "hand_force")] == [0] * 6
        assert np.array_equal(emu.closed.last_measured, emu.mech.measured_position())
    finally:
        bus.shutdown()


def test_the_jitter_record_is_resident_from_the_start() -> None:
    keep = 4_000_000  # 32 MB of int64: far above the noise of this process's resident size
    before = resident_kib()
    clock = RealTimeClock(keep=keep)
    made = resident_kib()
    assert made - before > 0.8 * keep * 8 / 1024, (before, made)
    for _ in range(2000):
        clock.stats.record(1000, clock.period_ns)
    assert resident_kib() - made < 1024
