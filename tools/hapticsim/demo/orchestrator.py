"""Runs the whole system on one scene and prints a summary.

    python -m hapticsim.demo [--device emulator|native|qemu] [--scene host/scenes/default.toml] [--seconds 10]
                             [--out build/demo]

Starts, in this order, each as its own process group so that Ctrl-C reaches only this script, which then
stops them in reverse order: the virtual CAN bus (hapticsim-vbus, a free port on 127.0.0.1), the host
(hapticsim, waits for the board's identity), the DDS recorder (unless --no-record), the browser viewer
(hapticsim.viewer, unless --no-view: its URL is printed, and the drive URL with this run's token), and the device
with a scenario (press and slide; press and cutting strokes when the scene can be cut). With the viewer the
emulator also takes live hand targets from the page's virtual instrument (the script until the first one). Shows the host's progress
lines while it runs, then the host's summary (rates, latencies, bus load, force error) and the plots the
report wrote from the recording.

The device (--device): `emulator` (default) the Python device emulator, its scripted hand holding the handle
through the hand's impedance; `native` the firmware application built for the host (hapticsim-board-native,
real time, 10 kHz); `qemu` the firmware image in QEMU (UART0 bridged to the bus). The two firmware boards have
no encoders: the tool pose goes over their sensor link, the same scripted hand trajectory
(hapticsim.emulator.scenarios) streamed as the tool point in the board's own time (the emulator's
`--drive script`: the tool on the path, without a hand impedance). Nothing is built here: tools/run-demo builds
the host, the bus and the native board; the QEMU image comes from `cmake --preset fw-qemu` (or
HAPTICSIM_QEMU_ELF).
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO

from hapticsim import cliargs
from hapticsim.vbus.server_process import VbusServer, repo_root

HOST_BUILD_DIRS = ("build/host", "build/app", "build/host-debug")


def find_host_binary() -> Path | None:
    env = os.environ.get("HAPTICSIM_HOST_BIN")
    if env:
        return Path(env) if Path(env).is_file() else None
    for d in HOST_BUILD_DIRS:
        p = repo_root() / d / "host" / "app" / "hapticsim"
        if p.is_file() and os.access(p, os.X_OK):
            return p
    return None


def scene_cuts(scene: Path) -> bool:
    """Whether the scene declares cutting (the emulator then runs the cutting strokes)."""
    import tomllib
    with scene.open("rb") as f:
        data = tomllib.load(f)
    return "cutting" in data.get("scene", {}).get("features", [])


class Child:
    """A child process in its own session; its output lines go to a log file and optionally to us."""

    def __init__(self, name: str, args: list[str], log: Path, echo_prefix: str | None = None,
                 echo_filter: str | None = None, env: dict[str, str] | None = None) -> None:
        self.name = name
        self.args = args
        self.log_path = log
        self.lines: list[str] = []
        self._log: IO[str] = log.open("w")
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})})
        self._thread = threading.Thread(target=self._pump, args=(echo_prefix, echo_filter), daemon=True)
        self._thread.start()

    def _pump(self, prefix: str | None, flt: str | None) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._log.write(line)
            self._log.flush()
            self.lines.append(line.rstrip("\n"))
            if prefix is not None and (flt is None or flt in line):
                print(f"{prefix}{line.rstrip()}", flush=True)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 5.0) -> int:
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5.0)
        self._thread.join(timeout=2.0)
        self._log.close()
        return int(self.proc.returncode)

    def wait(self, timeout: float) -> int | None:
        try:
            return int(self.proc.wait(timeout=timeout))
        except subprocess.TimeoutExpired:
            return None


def build_parser() -> argparse.ArgumentParser:
    ap = cliargs.Parser(prog="hapticsim.demo", description=__doc__.split("\n\n")[0],
                        epilog=__doc__.split("\n\n")[3],
                        exit_codes="0 the run ended with the host's summary, 1 the host wrote no summary, 2 bad "
                                   "command line, a part not built, or the device failed (one line on stderr)")
    ap.add_argument("--device", choices=("emulator", "native", "qemu"), default="emulator",
                    help="the board: emulator (Python device emulator), native (the firmware built for the host), "
                         "qemu (the firmware image in QEMU); default emulator")
    ap.add_argument("--scene", type=Path, default=None, help="scene file (default host/scenes/default.toml)")
    ap.add_argument("--seconds", type=cliargs.number(0, 1e6, lo_open=True, unit="s"), default=10.0,
                    help="run time (s), default 10")
    ap.add_argument("--scenario", default=None,
                    help="hand script (default: cut when the scene cuts, else press-slide)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default build/demo)")
    ap.add_argument("--no-record", action="store_true", help="no DDS recording and no plots")
    ap.add_argument("--no-dds", action="store_true", help="the host publishes nothing on DDS (implies --no-record)")
    ap.add_argument("--dds-domain", type=cliargs.number(0, 230, integer=True), default=None,
                    help="DDS domain, 0..230 (default: a random one in 100..199)")
    ap.add_argument("--no-view", action="store_true", help="no browser viewer (it is off with --no-dds too)")
    ap.add_argument("--view-port", type=cliargs.number(0, 65535, integer=True), default=0,
                    help="the viewer's HTTP port on 127.0.0.1 (0: a free one)")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    return ap


def free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_viewer(out: Path, domain: int, port: int, hand_port: int | None, contact: str) -> tuple[Child, str | None]:
    """Starts hapticsim.viewer on this run's DDS domain; returns it and its URL lines (None: it did not come up)."""
    import secrets

    token = secrets.token_urlsafe(12)
    args = [sys.executable, "-m", "hapticsim.viewer", "--domain", str(domain), "--port", str(port),
            "--log-level", "WARNING"]
    if hand_port is not None:
        x, y, z = (float(v) for v in contact.split(","))
        # The box about where the script starts (10 mm above the contact point): the mechanism's origin.
        args += ["--hand-port", str(hand_port), f"--workspace={x:.6f},{y:.6f},{z + 0.01:.6f}"]
    viewer = Child("viewer", args, out / "viewer.log", env={"HAPTICSIM_VIEWER_TOKEN": token})
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and viewer.proc.poll() is None:
        urls = [ln for ln in viewer.lines if ln.startswith("viewer: ") and "http://" in ln]
        if len(urls) >= (2 if hand_port is not None else 1):
            return viewer, "\n".join("demo: " + ln for ln in urls)
        time.sleep(0.05)
    return viewer, None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    root = repo_root()
    scene = (args.scene or root / "host" / "scenes" / "default.toml").resolve()
    if not scene.is_file():
        print(f"demo: --scene {scene}: no such file", file=sys.stderr)
        return 2
    out = (args.out or root / "build" / "demo").resolve()
    out.mkdir(parents=True, exist_ok=True)
    host_bin = find_host_binary()
    if host_bin is None:
        print("demo: the hapticsim host is not built: cmake --preset host && cmake --build --preset host "
              "(or set HAPTICSIM_HOST_BIN)", file=sys.stderr)
        return 2
    scenario = args.scenario or ("cut" if scene_cuts(scene) else "press-slide")
    domain = args.dds_domain if args.dds_domain is not None else random.randint(100, 199)
    record = not (args.no_record or args.no_dds)
    contact = subprocess.run([str(host_bin), "--scene", str(scene), "--suggest-contact"], capture_output=True,
                             text=True, timeout=60)
    if contact.returncode != 0:
        print(f"demo: {contact.stderr.strip()}", file=sys.stderr)
        return 2
    point = contact.stdout.strip()

    interrupted = False

    def on_sigint(_sig: int, _frm: object) -> None:
        nonlocal interrupted
        interrupted = True

    old = signal.signal(signal.SIGINT, on_sigint)
    signal.signal(signal.SIGTERM, on_sigint)
    children: list[Child] = []
    board = None
    emu: Child | None = None
    device_failed = False
    summary_path = out / "summary.json"
    summary_path.unlink(missing_ok=True)
    (out / "force.csv").unlink(missing_ok=True)
    try:
        with VbusServer(channels=("can0",)) as vbus:
            url = f"socketcand://127.0.0.1:{vbus.port}/can0"
            print(f"demo: scene {scene.name}, scenario {scenario} at {point}, {args.seconds:g} s, "
                  f"virtual bus on 127.0.0.1:{vbus.port}, output in {out}", flush=True)
            host_args = [str(host_bin), "--scene", str(scene), "--bus", url, "--seconds", f"{args.seconds + 60.0:g}",
                         "--handshake-timeout", "20", "--summary-json", str(summary_path),
                         "--force-log", str(out / "force.csv"), "--force-report-rate", "1000"]
            if not args.quiet:
                host_args.append("--progress")
            if not args.no_dds:
                host_args += ["--dds", "--dds-domain", str(domain)]
            host = Child("host", host_args, out / "host.log", None if args.quiet else "  ", "progress:")
            children.append(host)
            view = not (args.no_view or args.no_dds)
            hand_port = free_udp_port() if view and args.device == "emulator" else None
            if view:
                viewer, urls = start_viewer(out, domain, args.view_port, hand_port, point)
                children.append(viewer)
                if urls is None:
                    print(f"demo: the viewer did not start (see {out / 'viewer.log'}); the run goes on without it",
                          flush=True)
                else:
                    print(urls, flush=True)
            if record:
                children.append(Child("recorder", [sys.executable, "-m", "hapticsim.dds.recorder", "--out",
                                                   str(out / "run.jsonl"), "--domain", str(domain), "--seconds",
                                                   f"{args.seconds + 60.0:g}"], out / "recorder.log"))
            if args.device == "emulator":
                emu = Child("emulator", [sys.executable, "-m", "hapticsim.emulator", "--bus", url, "--scenario",
                                         scenario, f"--contact-point={point}", "--duration", f"{args.seconds:g}",
                                         "--no-status", "--log", str(out / "emulator.csv")]
                            + (["--live-hand", str(hand_port)] if hand_port is not None else []),
                            out / "emulator.log")
                children.append(emu)
            else:
                from .firmware_board import BoardUnavailable, FirmwareBoard
                board = FirmwareBoard(args.device, point, scenario, args.seconds, out / "board-logs")
                try:
                    board.start(vbus.port)
                except BoardUnavailable as e:
                    print(f"demo: --device {args.device}: {e}", file=sys.stderr)
                    board = None
                    interrupted = True
                    device_failed = True

            def device_running() -> bool:
                if emu is not None:
                    return emu.proc.poll() is None
                return board is not None and board.running()

            # The device's run (--seconds in its own time) is the length of the demo; the host and the recorder
            # run until it has finished, with a generous cap for a loaded machine.
            deadline = time.monotonic() + 2.0 * args.seconds + 30.0
            while (not interrupted and host.proc.poll() is None and device_running()
                   and time.monotonic() < deadline):
                time.sleep(0.1)
            if interrupted and not device_failed:
                print("demo: interrupted: stopping every part", flush=True)
            if board is not None:
                why = board.error()
                if why is not None:
                    print(f"demo: {why}", file=sys.stderr)
                board.stop()
            # Reverse order: the emulator, the recorder, then the host (it prints its summary on SIGINT).
            for c in reversed(children):
                c.stop(signal.SIGINT, timeout=15.0)
    finally:
        if board is not None:
            board.stop()
        for c in children:
            if c.proc.poll() is None:
                c.stop(signal.SIGKILL)
        signal.signal(signal.SIGINT, old)
    print("\n== summary ==")
    text = [ln for ln in host.lines if not ln.startswith("progress:")]
    print("\n".join(ln for ln in text if ln.strip()))
    if emu is not None:
        emu_done = [ln for ln in emu.lines if ln.startswith("emulator done")]
        if emu_done:
            print(emu_done[-1])
    elif board is not None:
        print(board.summary())
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
    plots: list[str] = []
    if record and (out / "run.jsonl").is_file() and (out / "run.jsonl").stat().st_size > 0:
        for stale in (out / "report").glob("*.png"):
            stale.unlink()  # the plots line lists what this run's report wrote
        rep_args = [sys.executable, "-m", "hapticsim.dds.report", str(out / "run.jsonl"), "--out", str(out / "report"),
                    "--force-log", str(out / "force.csv")]
        if emu is not None:
            rep_args += ["--device-log", str(out / "emulator.csv")]
        threshold = float(summary.get("cut_threshold_n", 0.0)) if summary is not None else 0.0
        if threshold > 0:
            rep_args += ["--cut-threshold", f"{threshold:g}"]
        rep = subprocess.run(rep_args, capture_output=True, text=True, timeout=120)
        plots = sorted(str(p) for p in (out / "report").glob("*.png")) if rep.returncode == 0 else []
        if rep.returncode != 0:
            print(f"report failed: {rep.stderr.strip()[-500:]}")
    if summary is not None:
        from hapticsim.fidelity.summary import truth_summary

        print(truth_summary(scene, out / "force.csv", str(summary.get("technique", "")), out / "truth"))
    print("plots: " + (", ".join(plots) if plots else "none"))
    device_logs = "emulator.log, emulator.csv" if emu is not None else "board-logs/"
    print(f"logs: {out}/host.log, {device_logs}, force.csv" + (", run.jsonl" if record else ""))
    if device_failed:
        return 2
    if summary is None:
        print("demo: the host wrote no summary (see host.log)", file=sys.stderr)
        return 1
    return 0
