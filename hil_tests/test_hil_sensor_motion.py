"""The bench's device-time motion for the QEMU sensor link, against a scripted link (no QEMU): every pose
must be the commanded path evaluated at the board time of the previous acknowledgement, however slowly the
board's clock runs against the wall clock. Runs for every --device."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from .devices.sensor_motion import AXIS, DeviceTimeMotion, min_jerk


class ScriptedLink:
    """Acknowledges each sample with a board tick that advances `ticks_per_sample` (a slow or fast board)."""

    def __init__(self, ticks_per_sample: int) -> None:
        self.ticks_per_sample = ticks_per_sample
        self.tick = 1000
        self.seq = 0
        self.sent: list[tuple[int, tuple[float, ...], tuple[float, ...]]] = []   # (tick before, point, axis)
        self.lock = threading.Lock()
        self.closed = False

    def send_pose(self, point: tuple[float, float, float], axis: tuple[float, float, float]) -> int:
        with self.lock:
            self.seq += 1
            self.sent.append((self.tick, tuple(point), tuple(axis)))
            return self.seq

    def wait_ack(self, seq: int, timeout: float = 10.0) -> int:
        if self.closed:
            raise OSError("closed")
        with self.lock:
            self.tick += self.ticks_per_sample
            return self.tick

    def close(self) -> None:
        self.closed = True


def test_min_jerk_profile() -> None:
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == pytest.approx(0.5)
    assert min_jerk(-1.0) == 0.0 and min_jerk(2.0) == 1.0
    s = np.linspace(0, 1, 101)
    v = np.array([min_jerk(float(x)) for x in s])
    assert np.all(np.diff(v) >= 0.0)


@pytest.mark.parametrize("ticks_per_sample", [3, 400], ids=["fast-board", "slow-board"])
def test_poses_follow_the_path_in_device_time(ticks_per_sample: int) -> None:
    rate = 10000.0
    link = ScriptedLink(ticks_per_sample)
    start, end = (0.0, 0.0, 0.01), (0.004, -0.002, 0.0)
    m = DeviceTimeMotion(link, start, rate)
    m.start()
    try:
        m.move(end, 0.2)            # 0.2 s of DEVICE time = 2000 ticks
        t0 = m.seg_t0
        deadline = time.monotonic() + 20.0
        while link.tick < 1000 + 2400 + 2 * ticks_per_sample and time.monotonic() < deadline:
            time.sleep(0.002)
        assert m.error is None
    finally:
        m.stop()
    assert link.closed
    a, b = np.array(start), np.array(end)
    moving = [(tk, np.array(p)) for tk, p, _ax in link.sent if tk / rate >= t0]
    assert len(moving) >= 3
    for tk, p in moving:
        # The pose sent after an acknowledgement at tick tk is the path at device time tk / rate.
        s = (tk / rate - t0) / 0.2
        assert p == pytest.approx(a + (b - a) * min_jerk(s), abs=1e-12)
    assert moving[-1][1] == pytest.approx(b)
    assert all(ax == AXIS for _tk, _p, ax in link.sent)


def test_follow_streams_a_path_in_device_time() -> None:
    rate = 10000.0
    link = ScriptedLink(50)
    m = DeviceTimeMotion(link, (0.0, 0.0, 0.01), rate)
    m.start()
    try:
        m.follow(lambda t: (t, -2.0 * t, 0.01))
        t0 = m.path_t0
        deadline = time.monotonic() + 20.0
        while m.path_elapsed() < 0.1 and time.monotonic() < deadline:
            time.sleep(0.002)
        assert m.error is None
    finally:
        m.stop()
    following = [(tk, p) for tk, p, _ax in link.sent if tk / rate > t0]
    assert len(following) >= 10
    for tk, p in following:
        t = tk / rate - t0
        assert p == pytest.approx((t, -2.0 * t, 0.01), abs=1e-12)
