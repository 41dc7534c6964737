"""The emulator's command line: lock-step runs with the built-in host stub, the log file, bad arguments,
and (when the project's virtual bus server is built) a run over socketcand on a free loopback port."""
from __future__ import annotations

import csv
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import can
import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.emulator.cli import main, parse_bus
from hapticsim.emulator.emulator import LOG_COLUMNS


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hapticsim.emulator", *args], capture_output=True, text=True,
                          timeout=240)


def test_self_hosted_lock_step_run_writes_the_log(tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    r = run_cli("--bus", f"virtual://{uuid.uuid4().hex}", "--self-host", "--scenario", "press", "--clock",
                "virtual", "--log", str(log), "--duration", "0.8")
    assert r.returncode == 0, r.stderr
    assert "in_contact" in r.stderr  # the live status line
    rows = list(csv.DictReader(log.open()))
    assert list(rows[0].keys()) == LOG_COLUMNS.split(",")
    assert len(rows) == 800
    contact = [row for row in rows if row["in_contact"] == "1"]
    assert contact and float(contact[-1]["normal_force"]) > 0.05
    assert int(contact[-1]["state"]) == int(P.BoardState.IN_CONTACT)
    # The hand yields: the handle sits above the script's target while pressing.
    assert float(contact[-1]["pos_z"]) > float(contact[-1]["target_z"])


def test_bad_arguments_are_named() -> None:
    with pytest.raises(SystemExit, match="socketcand://HOST:PORT/CHANNEL"):
        parse_bus("socketcand://127.0.0.1/can0", "fd")
    with pytest.raises(SystemExit, match="loopback"):
        parse_bus("socketcand://10.1.2.3:29536/can0", "fd")
    assert main(["--bus", "virtual://x", "--contact-point", "1,2"]) == 2
    r = run_cli("--bus", "virtual://x", "--scenario", "nope")
    assert r.returncode == 2 and "press-slide" in r.stderr


@pytest.mark.parametrize("option,value", [
    ("--loop-rate", "0"), ("--loop-rate", "-5"), ("--loop-rate", "1.5"), ("--duration", "-1"), ("--duration", "0"),
    ("--hand-stiffness", "nan"), ("--hand-damping", "-1"), ("--connect-timeout", "0"),
])
def test_a_bad_value_is_one_line_and_exit_2(option: str, value: str) -> None:
    r = run_cli("--bus", f"virtual://{uuid.uuid4().hex}", "--self-host", "--clock", "virtual", option, value)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert option in r.stderr and repr(value) in r.stderr


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_an_unreachable_bus_is_one_line_and_exit_1(profile: str) -> None:
    port = _closed_port()
    r = run_cli("--bus", f"socketcand://127.0.0.1:{port}/can0", "--profile", profile, "--connect-timeout", "1",
                "--no-status")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    # Refused at once, not python-can's 10 s of retries.
    assert f"127.0.0.1:{port}" in r.stderr and "refused" in r.stderr.lower(), r.stderr


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_a_silent_server_is_given_up_after_the_connect_timeout(profile: str) -> None:
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(4)  # accepts the connection (backlog) and never says hi
        port = srv.getsockname()[1]
        r = run_cli("--bus", f"socketcand://127.0.0.1:{port}/can0", "--profile", profile, "--connect-timeout",
                    "0.5", "--no-status")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"127.0.0.1:{port}" in r.stderr and "--connect-timeout 0.5 s" in r.stderr, r.stderr


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_a_channel_the_bus_lacks_is_named(profile: str) -> None:
    from hapticsim.vbus.testing import require_server_binary
    from hapticsim.vbus.server_process import VbusServer

    require_server_binary()
    with VbusServer(channels=("can0",)) as srv:
        r = run_cli("--bus", f"socketcand://127.0.0.1:{srv.port}/nope", "--profile", profile, "--no-status")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "unknown channel 'nope'" in r.stderr, r.stderr


def test_help_lists_units_defaults_and_exit_statuses() -> None:
    r = run_cli("--help")
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    for needle in ("--loop-rate", "Hz", "(default: 1000)", "N/m", "--connect-timeout", "exit status: 0", "2 bad"):
        assert needle in text, needle


def test_over_the_virtual_bus_server(tmp_path: Path) -> None:
    from hapticsim.vbus.testing import require_server_binary
    from hapticsim.vbus.server_process import VbusServer

    require_server_binary()
    with VbusServer(channels=("can0",)) as srv:
        url = f"socketcand://127.0.0.1:{srv.port}/can0"
        host_bus = parse_bus(url, "fd")
        try:
            from hapticsim.emulator.host_stub import HostStub
            host = HostStub(host_bus)
            proc = subprocess.Popen([sys.executable, "-m", "hapticsim.emulator", "--bus", url, "--scenario", "hold",
                                     "--clock", "real", "--duration", "3", "--no-status"],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                ident = None
                deadline = time.monotonic() + 60.0  # the child imports numpy on a loaded machine
                while time.monotonic() < deadline and proc.poll() is None:
                    host.identity_request()
                    host.heartbeat()
                    host.poll(timeout=0.05)
                    ident = host.last(P.Identity)
                    if ident is not None:
                        break
                assert ident is not None and ident.serial >> 16 == 0xE1A7
                tool = host.last(P.ToolState)
                assert tool is not None and np.isfinite(tool.point).all()
            finally:
                out, err = proc.communicate(timeout=120)
            assert proc.returncode == 0, err
        finally:
            host_bus.shutdown()


class ScriptedBus(can.BusABC):
    """A bus that delivers prepared frames with chosen timestamps: a stand-in for a bus clock."""

    def __init__(self, frames: list[can.Message]) -> None:
        self.frames = list(frames)
        self.sent: list[can.Message] = []
        super().__init__(channel="scripted")

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return (self.frames.pop(0) if self.frames else None), False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append(msg)


def test_bus_clock_lock_step_follows_frame_timestamps() -> None:
    from hapticsim.emulator.emulator import Emulator
    from hapticsim.emulator.scenarios import make_scenario

    frames = []
    for t in (100.000, 100.010, 100.0105, 100.050):
        [(can_id, data)] = P.encode(P.HeartbeatHost(state=P.HostState.RUNNING), "fd")
        frames.append(can.Message(arbitration_id=can_id, data=data, is_fd=True, timestamp=t, is_extended_id=False))
    bus = ScriptedBus(frames)
    emu = Emulator(bus, make_scenario("hold", np.zeros(3)), tool="script")
    result = emu.run(0.2, clock="bus", bus_idle_s=0.2)
    # 50 ms of bus time at 1 kHz, whatever the wall clock did; then the bus went quiet and time stopped.
    assert emu.device.tick_count == 50 and result["ticks"] == 50.0
    assert emu.device.state.name == "READY"
    bus.shutdown()
