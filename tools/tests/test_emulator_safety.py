"""Safety layer and state machine of the emulated board: the same behaviour as firmware/app."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from hapticsim.emulator.safety import HostWatchdog, OutputLimits, OutputStage, WatchdogStatus, clamp_magnitude
from hapticsim.emulator.state_machine import Event, State, StateMachine, drives_outputs, next_state


def test_clamp_keeps_direction_and_limits_magnitude() -> None:
    f = np.array([30.0, -40.0, 0.0], dtype=np.float32)
    c = clamp_magnitude(f, 5.0)
    assert np.linalg.norm(c) == pytest.approx(5.0, rel=1e-6)
    assert c / np.linalg.norm(c) == pytest.approx(f / np.linalg.norm(f), rel=1e-6)
    small = np.array([0.1, 0.2, 0.3], dtype=np.float32)
    assert np.array_equal(clamp_magnitude(small, 5.0), small)
    huge = np.array([3e38, 3e38, -3e38], dtype=np.float32)  # |f|^2 would overflow float32
    assert np.linalg.norm(clamp_magnitude(huge, 5.0).astype(np.float64)) == pytest.approx(5.0, rel=1e-6)
    assert not clamp_magnitude(small, float("nan")).any()


def test_output_stage_slew_limit_bounds_every_step() -> None:
    st = OutputStage(OutputLimits(max_force_n=8.0, max_slew_n_per_s=1000.0, tick_period_s=1e-3))
    prev = np.zeros(3)
    for k in range(30):
        target = np.array([0.0, 0.0, 6.0]) if k < 15 else np.array([6.0, 0.0, 0.0])
        out = st.step(target, 1.0).force.astype(np.float64)
        assert np.linalg.norm(out - prev) <= 1.0 + 1e-5  # 1000 N/s * 1 ms
        prev = out
    assert prev[0] > 0.0 and prev[2] < 6.0  # direction change is slewed too


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_request_becomes_zero_and_is_counted(bad: float) -> None:
    st = OutputStage(OutputLimits())
    st.step([0.0, 0.0, 0.3], 1.0)
    r = st.step([bad, 0.0, 1.0], 1.0)
    assert r.rejected_non_finite and st.non_finite == 1
    assert np.all(np.isfinite(r.force))
    assert np.linalg.norm(r.force) < 0.3 + 1e-6  # slewing towards zero, never towards the NaN


def test_enable_after_slew_bounds_time_to_zero() -> None:
    st = OutputStage(OutputLimits(max_force_n=8.0, max_slew_n_per_s=1.0, tick_period_s=1e-3))
    st.slew_out = (0.0, 0.0, 8.0)
    assert not st.step([0, 0, 8.0], 0.0).force.any()  # enable 0 wins over a slow slew


def test_watchdog_expires_ramps_to_zero_within_bound_and_latches() -> None:
    wd = HostWatchdog(timeout_ticks=50, ramp_ticks=20)
    wd.arm()
    for _ in range(30):
        wd.tick()
        wd.feed()
    assert wd.enable == 1.0
    ticks_to_expiry = 0
    while not wd.tick():
        ticks_to_expiry += 1
    assert ticks_to_expiry == 49 and wd.status == WatchdogStatus.EXPIRED
    levels = []
    for _ in range(25):
        wd.feed()  # the host comes back: must NOT clear the latch
        wd.tick()
        levels.append(wd.enable)
    assert levels[18] == 0.0 and max(levels[19:]) == 0.0  # zero within ramp_ticks of the expiry
    assert all(a >= b for a, b in zip(levels, levels[1:]))  # monotone ramp down
    assert wd.status == WatchdogStatus.EXPIRED and wd.expiries == 1
    wd.arm()
    for _ in range(20):
        wd.tick()
    assert wd.enable == 1.0  # soft start after the explicit re-arm


def test_watchdog_cannot_be_configured_off() -> None:
    wd = HostWatchdog(timeout_ticks=0, ramp_ticks=0)
    assert wd.timeout_ticks == 1 and wd.ramp_ticks == 1


EXPECTED = {
    (State.BOOT, Event.BOOT_OK): State.IDLE, (State.BOOT, Event.BOOT_FAILED): State.FAULT,
    (State.BOOT, Event.FAULT): State.FAULT,
    (State.IDLE, Event.ARM): State.READY, (State.IDLE, Event.FAULT): State.FAULT,
    (State.READY, Event.CONTACT_BEGIN): State.IN_CONTACT, (State.READY, Event.DISARM): State.IDLE,
    (State.READY, Event.WATCHDOG_EXPIRED): State.TIMEOUT, (State.READY, Event.FAULT): State.FAULT,
    (State.IN_CONTACT, Event.CONTACT_END): State.READY, (State.IN_CONTACT, Event.DISARM): State.IDLE,
    (State.IN_CONTACT, Event.WATCHDOG_EXPIRED): State.TIMEOUT, (State.IN_CONTACT, Event.FAULT): State.FAULT,
    (State.TIMEOUT, Event.ARM): State.READY, (State.TIMEOUT, Event.DISARM): State.IDLE,
    (State.TIMEOUT, Event.FAULT): State.FAULT,
    (State.FAULT, Event.CLEAR_FAULT): State.IDLE,
}


def test_state_machine_table_is_closed() -> None:
    # Every (state, event) pair: the listed transitions and nothing else (firmware/app/state_machine.hpp).
    for s, e in itertools.product(State, Event):
        to, ok = next_state(s, e)
        if (s, e) in EXPECTED:
            assert ok and to == EXPECTED[(s, e)], (s, e)
        else:
            assert not ok and to == s, (s, e)


def test_state_machine_counts_rejections_and_only_ready_states_drive() -> None:
    sm = StateMachine()
    assert not sm.handle(Event.ARM) and sm.rejected == 1  # cannot arm while booting
    assert sm.handle(Event.BOOT_OK) and sm.handle(Event.ARM)
    assert [s for s in State if drives_outputs(s)] == [State.READY, State.IN_CONTACT]
