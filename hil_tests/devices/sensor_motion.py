"""The bench's "mechanism and hand" for a device without encoders (the QEMU image): tool-pose samples over
the image's sensor link (UART1, firmware/board/qemu-mps2-an386/SENSOR_LINK.md), timed in DEVICE time.

Why device time: QEMU on a loaded machine runs slower than the wall clock (with `-icount` the virtual clock
follows the instruction count). A motion commanded as "3 mm in 0.3 s" must take 0.3 s of the board's own
time, or every press would be a jab on a slow host. Every sample is acknowledged with the board tick of the
first fast-loop tick that ran on it; the next sample is computed at that tick. The board thus never sees a
pose that is ahead of its own clock, however slowly it runs.

Motion commands have the emulator bench's semantics (hil_tests/devices/emulator_board.py): a straight line
from where the tool is now, minimum-jerk profile; a new command pre-empts the rest of the previous one. `follow`
streams a whole path instead (a scripted hand's trajectory, hapticsim.emulator.hand.Trajectory.position), in
device seconds from the call.
"""
from __future__ import annotations

import importlib.util
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np
import numpy.typing as npt

REPO = Path(__file__).resolve().parents[2]
AXIS = (0.0, 0.0, 1.0)         # tool axis, tip -> handle: the bench presses straight down (outward normal +z)
IDLE_PERIOD_S = 0.01           # wall seconds between samples while the tool holds still (keeps the clock fresh)
MOVING_PERIOD_S = 0.002        # and while it moves (each sample waits for its acknowledgement anyway)


def load_sensor_link() -> ModuleType:
    """firmware/tools/qemu_sensor_link.py (a script directory, not a package)."""
    path = REPO / "firmware" / "tools" / "qemu_sensor_link.py"
    if not path.is_file():
        raise FileNotFoundError(f"{path.relative_to(REPO)} not found: the QEMU sensor-link client")
    spec = importlib.util.spec_from_file_location("hil_qemu_sensor_link", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


class DeviceTimeMotion:
    """Owns the sensor-link client and a thread that streams the commanded path, in board ticks."""

    def __init__(self, link: object, start: tuple[float, float, float], loop_rate_hz: float) -> None:
        self.link = link
        self.loop_rate_hz = loop_rate_hz
        self.lock = threading.Lock()
        self.here: npt.NDArray[np.float64] = np.array(start, dtype=np.float64)
        self.seg_from = self.here.copy()
        self.seg_to = self.here.copy()
        self.seg_t0 = 0.0          # device seconds
        self.seg_len = 0.0
        self.device_s = 0.0        # last acknowledged board time (s)
        self.samples = 0
        self.path: Callable[[float], Sequence[float]] | None = None
        self.path_t0 = 0.0
        self.error: str | None = None
        self._stop = threading.Event()
        self._moved = threading.Event()
        self._thread = threading.Thread(target=self._run, name="hil-sensor-motion", daemon=True)

    def start(self, timeout: float = 20.0) -> None:
        """Sends the power-up pose and waits for its acknowledgement (the board's clock is then known)."""
        seq = self.link.send_pose(tuple(self.here), AXIS)   # type: ignore[attr-defined]
        self.device_s = self.link.wait_ack(seq, timeout=timeout) / self.loop_rate_hz  # type: ignore[attr-defined]
        self._thread.start()

    def move(self, to: tuple[float, float, float], seconds: float) -> None:
        with self.lock:
            self.path = None
            self.seg_from = self.here.copy()
            self.seg_to = np.array(to, dtype=np.float64)
            self.seg_t0 = self.device_s
            self.seg_len = max(float(seconds), 1e-4)
        self._moved.set()

    def follow(self, path: Callable[[float], Sequence[float]]) -> None:
        """Streams path(t), t in device seconds since this call, until the next move or follow."""
        with self.lock:
            self.path = path
            self.path_t0 = self.device_s
        self._moved.set()

    def path_elapsed(self) -> float:
        """Device seconds since the last follow()."""
        with self.lock:
            return self.device_s - self.path_t0

    def _target(self, t: float) -> tuple[npt.NDArray[np.float64], bool]:
        with self.lock:
            if self.path is not None:
                return np.asarray(self.path(t - self.path_t0), dtype=np.float64), True
            s = (t - self.seg_t0) / self.seg_len if self.seg_len > 0 else 1.0
            p = self.seg_from + (self.seg_to - self.seg_from) * min_jerk(s)
            return p, s < 1.0

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                p, moving = self._target(self.device_s)
                seq = self.link.send_pose((float(p[0]), float(p[1]), float(p[2])), AXIS)  # type: ignore[attr-defined]
                tick = self.link.wait_ack(seq, timeout=10.0)  # type: ignore[attr-defined]
                with self.lock:
                    self.here = p
                    self.device_s = tick / self.loop_rate_hz
                self.samples += 1
                self._moved.wait(MOVING_PERIOD_S if moving else IDLE_PERIOD_S)
                self._moved.clear()
        except Exception as e:   # the socket closed under us (QEMU stopped) or no ack: reported, not raised
            if not self._stop.is_set():
                self.error = f"sensor link: {e}"

    def stop(self) -> None:
        self._stop.set()
        self._moved.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.5)
        # A thread still blocked on an acknowledgement (QEMU gone) fails on the closed socket and ends.
        close = getattr(self.link, "close", None)
        if close is not None:
            close()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
