"""One fidelity case on the real system: the virtual CAN bus, the host simulator and a device, on a scripted hand.

The host records the run the same way for every device: its force log (each in-contact force report, raised to
the board's 1 kHz, with its board tick, the tool point, face, patch and the host's held-node reference) and its
summary. Every process started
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
    first_cut_row: int | None   # the first sample after a cut changed the topology


def _stop(p: subprocess.Popen[str], timeout: float = 20.0) -> tuple[str, str]:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        return p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        return p.communicate()


def _host_recording(force_log: Path) -> dict[str, npt.NDArray[np.float64]] | None:
    if not force_log.is_file() or force_log.stat().st_size == 0:
        return None
    fl = np.atleast_1d(np.genfromtxt(force_log, delimiter=",", names=True, dtype=None, encoding="utf-8"))
    if fl.size == 0 or "tool_x" not in (fl.dtype.names or ()):
        return None
    return {k: fl[k] for k in fl.dtype.names or ()}


def run_case(scene: Path, scenario: str, contact_point: str, seconds: float, out: Path,
             device: str = "emulator", host_args: tuple[str, ...] = ()) -> Recording:
    """Runs `scenario` at `contact_point` ("x,y,z", m) on `scene` for `seconds` of device time on `device`
    (emulator, native or qemu); `host_args` go to the host's command line (a configuration under study).

    The recording is the host's, the same for every device: each in-contact force report (raised to 1 kHz) with
    its board tick, the tool point, the contact face and the patch it ran on."""
    host_bin = find_host_binary()
    if host_bin is None:
        raise RunError("the hapticsim host is not built (cmake --build --preset host --target hapticsim)")
    if device not in ("emulator", "native", "qemu"):
        raise RunError(f"device {device!r}: expected emulator, native or qemu")
    out.mkdir(parents=True, exist_ok=True)
    summary, force_log, log = out / "summary.json", out / "force.csv", out / "device.log"
    for f in (summary, force_log, log):
        f.unlink(missing_ok=True)
    board = None
    eout = eerr = ""
    with VbusServer(channels=("can0",)) as vbus:
        url = f"socketcand://127.0.0.1:{vbus.port}/can0"
        host = subprocess.Popen([str(host_bin), "--scene", str(scene), "--bus", url, "--seconds", f"{seconds + 60:g}",
                                 "--handshake-timeout", "30", "--summary-json", str(summary), "--force-log",
                                 str(force_log), "--force-report-rate", "1000", *host_args],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        emu: subprocess.Popen[str] | None = None
        try:
            if device == "emulator":
                emu = subprocess.Popen([sys.executable, "-m", "hapticsim.emulator", "--bus", url, "--scenario",
                                        scenario, f"--contact-point={contact_point}", "--duration", f"{seconds:g}",
                                        "--no-status"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            else:
                from hapticsim.demo.firmware_board import BoardUnavailable, FirmwareBoard
                board = FirmwareBoard(device, contact_point, scenario, seconds, out / "board-logs")
                try:
                    board.start(vbus.port)
                except BoardUnavailable as e:
                    raise RunError(f"device {device}: {e}") from e

            def running() -> bool:
                return emu.poll() is None if emu is not None else board is not None and board.running()

            deadline = time.monotonic() + (8.0 if device == "qemu" else 2.0) * seconds + 40.0
            while running() and host.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            if emu is not None:
                eout, eerr = _stop(emu)
            if board is not None:
                eout = board.summary()
                board.stop()
            _, herr = _stop(host)
    if not summary.is_file():
        raise RunError(f"{scene.name} {scenario}: the host wrote no summary: {herr.strip()[-400:]}")
    rec = _host_recording(force_log)
    if rec is None or len(rec["t_s"]) < 3:
        raise RunError(f"{scene.name} {scenario} on {device}: no force samples: {herr.strip()[-300:]} {eerr[-300:]}")
    m = re.search(r"ticks=([0-9.e+]+).*?jitter_missed=([0-9.e+]+)", eout + eerr)
    missed = 100.0 * float(m.group(2)) / max(float(m.group(1)), 1.0) if m else float("nan")
    cuts = [int(k) for k, e in zip(rec["tick"], rec["event"]) if str(e) == "cut"]
    first_cut_row = int(np.nonzero(rec["event"] == "cut")[0][0]) if cuts else None
    f = np.column_stack([rec["board_fx"], rec["board_fy"], rec["board_fz"]]).astype(np.float64)
    return Recording(t=rec["t_s"].astype(np.float64), tick=rec["tick"].astype(np.int64),
                     points=np.column_stack([rec["tool_x"], rec["tool_y"], rec["tool_z"]]).astype(np.float64),
                     force=f, contact=np.ones(len(f), dtype=bool), face=rec["face"].astype(np.int64),
                     patch_id=rec["patch_id"].astype(np.int64), summary=json.loads(summary.read_text()),
                     missed_ticks_pct=missed,
                     host_reference=np.column_stack([rec["tick"], f, rec["ref_fx"], rec["ref_fy"],
                                                     rec["ref_fz"]]).astype(np.float64),
                     first_cut_row=first_cut_row)
