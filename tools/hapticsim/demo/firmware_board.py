"""The firmware boards as the demo's device: the native board (hapticsim-board-native) or the QEMU image, started
with the HIL bench's own device adapters (hil_tests/devices: the one way the project brings those boards up on a
bus), and moved by the scripted hand's trajectory over their sensor link in the board's own time.

The boards have no encoders and no hand model: the tool point follows the trajectory itself (the emulator's
`--drive script`), each pose computed at the board tick of the previous acknowledgement, so a board that runs
below real time (QEMU on a loaded machine) still gets the script at its own pace.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hapticsim.emulator.scenarios import make_scenario
from hapticsim.vbus.server_process import repo_root


class BoardUnavailable(RuntimeError):
    """The board cannot be started here; the message says why and how to get it."""


def _devices():  # type: ignore[no-untyped-def]
    root = str(repo_root())
    if root not in sys.path:
        sys.path.insert(0, root)
    import hil_tests.devices as devices
    return devices


class FirmwareBoard:
    def __init__(self, kind: str, contact_point: str, scenario: str, seconds: float, log_dir: Path) -> None:
        c = np.array([float(v) for v in contact_point.split(",")], dtype=np.float64)
        self.kind = kind
        self.trajectory = make_scenario(scenario, c)
        self.seconds = seconds
        self.log_dir = log_dir
        self._elapsed = 0.0   # board seconds on the script when stopped
        start = tuple(float(v) for v in self.trajectory.position(0.0))
        devices = _devices()
        self._unavailable = devices.DeviceUnavailable
        self.device = devices.NativeDevice(start) if kind == "native" else devices.QemuDevice(start)

    def start(self, bus_port: int, channel: str = "can0") -> None:
        try:
            self.device.start(bus_port, channel, self.log_dir)
        except self._unavailable as e:
            raise BoardUnavailable(str(e)) from None
        if self.device.motion is None:
            self.device.stop()
            raise BoardUnavailable(self.device.no_motion)
        self.device.motion.follow(lambda t: tuple(float(v) for v in self.trajectory.position(t)))

    def device_seconds(self) -> float:
        m = self.device.motion
        return m.path_elapsed() if m is not None else self._elapsed

    def running(self) -> bool:
        """Alive and the script's --seconds of board time not yet over."""
        return self.device.alive() and self.device_seconds() < self.seconds

    def error(self) -> str | None:
        m = self.device.motion
        if m is not None and m.error is not None:
            return m.error
        return None if self.device.alive() else f"the {self.kind} board stopped (see {self.log_dir})"

    def stop(self) -> None:
        if self.device.motion is not None:
            self._elapsed = self.device.motion.path_elapsed()
        self.device.stop()

    def summary(self) -> str:
        """The board's own account: the native board's final statistics line, else the board time run."""
        log = self.log_dir / "native-board.log"
        if self.kind == "native" and log.is_file():
            final = [ln for ln in log.read_text(errors="replace").splitlines() if ln.startswith("NATIVE_STATS final")]
            if final:
                return f"{self.kind} board: {final[-1]}"
        return f"{self.kind} board: {self.device_seconds():.2f} s of board time on the scripted hand"
