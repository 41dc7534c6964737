"""One fidelity case on the real system: the virtual CAN bus, the host simulator and a device, on a scripted hand.

The device logs every tick (its measured tool point, the force it renders, contact, face, patch id), the host
its summary and its force log (each board force next to the host's held-node reference). Every process started
here is stopped here; the bus binds 127.0.0.1 on a free port.
"""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hapticsim.demo.orchestrator import find_host_binary
from hapticsim.vbus.server_process import VbusServer

FloatArray = npt.NDArray[np.float64]


class RunError(RuntimeError):
    pass


@dataclass
class Recording:
    t: FloatArray
    tick: npt.NDArray[np.int64]
    points: FloatArray
    force: FloatArray
    contact: npt.NDArray[np.bool_]
    face: npt.NDArray[np.int64]
    patch_id: npt.NDArray[np.int64]
    summary: dict[str, float]
    missed_ticks_pct: float
    host_reference: FloatArray  # rows of (tick, board f, host reference f) from the force log
    first_cut_tick: int | None


def _stop(p: subprocess.Popen[str], timeout: float = 20.0) -> tuple[str, str]:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        return p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        return p.communicate()


def run_case(scene: Path, scenario: str, contact_point: str, seconds: float, out: Path,
             device: str = "emulator") -> Recording:
    """Runs `scenario` at `contact_point` ("x,y,z", m) on `scene` for `seconds` of device time."""
    host_bin = find_host_binary()
    if host_bin is None:
        raise RunError("the hapticsim host is not built (cmake --build --preset host --target hapticsim)")
    if device != "emulator":
        raise RunError(f"device {device!r}: this benchmark drives the emulator only")
    out.mkdir(parents=True, exist_ok=True)
    summary, force_log, log = out / "summary.json", out / "force.csv", out / "device.csv"
    for f in (summary, force_log, log):
        f.unlink(missing_ok=True)
    with VbusServer(channels=("can0",)) as vbus:
        url = f"socketcand://127.0.0.1:{vbus.port}/can0"
        host = subprocess.Popen([str(host_bin), "--scene", str(scene), "--bus", url, "--seconds", f"{seconds + 60:g}",
                                 "--handshake-timeout", "20", "--summary-json", str(summary), "--force-log",
                                 str(force_log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        emu = subprocess.Popen([sys.executable, "-m", "hapticsim.emulator", "--bus", url, "--scenario", scenario,
                                f"--contact-point={contact_point}", "--duration", f"{seconds:g}", "--no-status",
                                "--log", str(log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 2.0 * seconds + 40.0
        while emu.poll() is None and host.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        eout, eerr = _stop(emu)
        hout, herr = _stop(host)
    if not summary.is_file():
        raise RunError(f"{scene.name} {scenario}: the host wrote no summary: {herr.strip()[-400:]}")
    if not log.is_file() or log.stat().st_size == 0 or len(log.read_text().splitlines()) < 3:
        raise RunError(f"{scene.name} {scenario}: the device wrote no log: {eerr.strip()[-400:]} {herr.strip()[-300:]}")
    d = np.genfromtxt(log, delimiter=",", names=True)
    m = re.search(r"ticks=([0-9.e+]+).*?jitter_missed=([0-9.e+]+)", eout + eerr)
    missed = 100.0 * float(m.group(2)) / max(float(m.group(1)), 1.0) if m else float("nan")
    ref = np.zeros((0, 7))
    first_cut: int | None = None
    if force_log.is_file() and force_log.stat().st_size > 0:
        fl = np.genfromtxt(force_log, delimiter=",", names=True, dtype=None, encoding="utf-8")
        fl = np.atleast_1d(fl)
        if fl.size:
            ref = np.column_stack([fl["tick"], fl["board_fx"], fl["board_fy"], fl["board_fz"], fl["ref_fx"],
                                   fl["ref_fy"], fl["ref_fz"]]).astype(np.float64)
            cuts = [int(r["tick"]) for r in fl if str(r["event"]) == "cut"]
            first_cut = min(cuts) if cuts else None
    return Recording(t=d["t"].astype(np.float64), tick=d["tick"].astype(np.int64),
                     points=np.column_stack([d["meas_x"], d["meas_y"], d["meas_z"]]).astype(np.float64),
                     force=np.column_stack([d["force_x"], d["force_y"], d["force_z"]]).astype(np.float64),
                     contact=d["in_contact"].astype(bool), face=d["face"].astype(np.int64),
                     patch_id=d["patch_id"].astype(np.int64), summary=json.loads(summary.read_text()),
                     missed_ticks_pct=missed, host_reference=ref, first_cut_tick=first_cut)
