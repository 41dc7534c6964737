"""End-to-end: the C++ host never loses a run to a hostile peer, and leaves its records on every exit path.

The real host binary and the device emulator run on the project's virtual bus; a hostile node (python-can over
the hapticsim_vbus plugin) sends what a rebooting, swapped or foreign board would: an identity mid-run without the
scene's features, with another protocol version, or the board's own identity again (a reboot). Each run must end
with the text summary, the JSON summary and the force log (--force-log) written: at its end, on SIGTERM and SIGINT,
and when it cannot go on (a fatal error, exit 1). Skipped when the host or the bus server is not built.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import can
import pytest

from hapticsim import protocol as P
from hapticsim.vbus.server_process import VbusServer, find_server_binary
from test_app_e2e import HOST, SCENES, contact_point, url, vbus  # noqa: F401  (shared helpers and fixture, same directory)

pytestmark = [
    pytest.mark.skipif(HOST is None, reason="hapticsim host not built"),
    pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus not built"),
    pytest.mark.timeout(120),
]

SCENE = SCENES / "grid.toml"


class Run:
    """One host process with its summary and force-log paths."""

    def __init__(self, v: VbusServer, tmp: Path, seconds: float, *extra: str) -> None:
        assert HOST is not None
        self.summary = tmp / "summary.json"
        self.force_log = tmp / "force.csv"
        self.proc = subprocess.Popen(
            [str(HOST), "--scene", str(SCENE), "--bus", url(v), "--seconds", str(seconds), "--summary-json",
             str(self.summary), "--force-log", str(self.force_log), *extra],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.rc = -1
        self.out = self.err = ""

    def finish(self, timeout: float = 60.0) -> None:
        try:
            self.out, self.err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.out, self.err = self.proc.communicate()
        self.rc = int(self.proc.returncode)

    def assert_records(self) -> dict[str, object]:
        """The text summary, the JSON summary and the force log are all there."""
        assert "run: " in self.out and "link: " in self.out, (self.out, self.err)
        assert self.summary.exists(), self.err
        s: dict[str, object] = json.loads(self.summary.read_text())
        assert self.force_log.exists(), self.err
        assert self.force_log.read_text().startswith("t_s,tick,"), self.err
        return s


def start_emulator(v: VbusServer, scenario: str, point: str, seconds: float, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "hapticsim.emulator", "--bus", url(v), "--scenario", scenario,
                             f"--contact-point={point}", "--duration", str(seconds), "--no-status", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(p: subprocess.Popen[str]) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()


class Hostile:
    """A python-can node that watches the bus and sends what a misbehaving board would."""

    def __init__(self, v: VbusServer) -> None:
        self.bus = can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=v.port, channel="can0")
        self.identity: P.Identity | None = None
        self.commands: list[P.Command] = []
        self.downloads = 0

    def watch(self, seconds: float, until: Callable[[], bool] = lambda: False) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            m = self.bus.recv(timeout=0.05)
            if m is None:
                continue
            if m.arbitration_id == P.Identity.ID:
                self.identity = P.decode_frame(m.arbitration_id, bytes(m.data))
            elif m.arbitration_id == P.Command.ID:
                self.commands.append(P.decode_frame(m.arbitration_id, bytes(m.data)))
            elif m.arbitration_id == P.PatchDownload.ID:
                self.downloads += 1

    def send(self, msg: object) -> None:
        for can_id, data in P.encode(msg):
            self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=True,
                                      bitrate_switch=True))

    def close(self) -> None:
        self.bus.shutdown()


@pytest.fixture()
def hostile(vbus: VbusServer) -> Iterator[Hostile]:
    h = Hostile(vbus)
    try:
        yield h
    finally:
        h.close()


def running_board(vbus: VbusServer, hostile: Hostile, tmp_path: Path, seconds: float, *extra: str) -> tuple[Run, subprocess.Popen[str]]:
    """The host driving the emulator, past its handshake and with a patch on the board."""
    emu = start_emulator(vbus, "press-slide", contact_point(SCENE), seconds + 20)
    run = Run(vbus, tmp_path, seconds, "--handshake-timeout", "2", *extra)
    hostile.watch(30, until=lambda: hostile.identity is not None and hostile.downloads > 0)
    assert hostile.identity is not None and hostile.downloads > 0, "no handshake and download seen"
    # Past the handshake timeout: a mid-run handshake must not be timed from the run's first one.
    hostile.watch(2.5)
    return run, emu


def mid_run_identity(kind: str, real: P.Identity) -> P.Identity:
    if kind == "missing_features":
        return P.Identity(version_major=real.version_major, version_minor=real.version_minor, features=P.FeatureBits(0),
                          max_nodes=real.max_nodes, max_springs=real.max_springs, max_faces=real.max_faces,
                          max_ring=real.max_ring, loop_rate=real.loop_rate, firmware_version=real.firmware_version,
                          serial=real.serial)
    if kind == "other_version":
        return P.Identity(version_major=(real.version_major + 1) % 256, version_minor=0, features=real.features,
                          max_nodes=real.max_nodes, max_springs=real.max_springs, max_faces=real.max_faces,
                          max_ring=real.max_ring, loop_rate=real.loop_rate, firmware_version=real.firmware_version,
                          serial=real.serial)
    return real  # "reboot": the same board announcing itself again


@pytest.mark.parametrize("kind", ["missing_features", "other_version", "reboot"])
def test_a_mid_run_identity_never_ends_the_run(vbus: VbusServer, hostile: Hostile, tmp_path: Path, kind: str) -> None:
    run, emu = running_board(vbus, hostile, tmp_path, 8)
    try:
        assert hostile.identity is not None
        sent_before = len(hostile.commands)
        hostile.send(mid_run_identity(kind, hostile.identity))
        hostile.watch(1.0)
        run.finish()
    finally:
        stop(emu)
        if run.proc.poll() is None:
            run.proc.kill()
            run.finish()
    assert run.rc == 0, run.err
    s = run.assert_records()
    assert s["error"] == "", s["error"]
    assert int(s["reidentifications"]) >= 1, run.err  # type: ignore[call-overload]
    assert int(s["handshakes"]) >= 2, run.err  # type: ignore[call-overload]   # the emulator again: resumed
    assert int(s["downloads"]) >= 2, run.err  # type: ignore[call-overload]    # its patch sent again
    assert len(run.force_log.read_text().splitlines()) > 1, run.err
    after = hostile.commands[sent_before:]
    if kind != "reboot":
        # The board that cannot run the scene is told to stop driving (disarm ramps its force to zero).
        assert any(c.op == P.CommandOp.DISARM for c in after), run.err
        assert "re-identified without what the scene needs" in run.err
    assert any(c.op == P.CommandOp.ARM for c in after), run.err  # and armed again once the board fits


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_ends_the_run_with_its_records(vbus: VbusServer, hostile: Hostile, tmp_path: Path,
                                                sig: signal.Signals) -> None:
    run, emu = running_board(vbus, hostile, tmp_path, 60)
    try:
        run.proc.send_signal(sig)
        run.finish()
    finally:
        stop(emu)
    assert run.rc == 0, run.err
    s = run.assert_records()
    assert s["error"] == ""
    assert int(s["handshakes"]) >= 1  # type: ignore[call-overload]
    assert len(run.force_log.read_text().splitlines()) > 1, run.err


def test_a_fatal_error_ends_the_run_with_its_records(vbus: VbusServer, tmp_path: Path) -> None:
    # No board ever answers: the handshake times out, exit 1 with the reason and every record.
    run = Run(vbus, tmp_path, 30, "--handshake-timeout", "0.5")
    run.finish()
    assert run.rc == 1, run.err
    s = run.assert_records()
    assert "no identity reply" in str(s["error"]), s
    assert "ended early: no identity reply" in run.out


def test_the_first_board_refused_ends_the_run_with_its_records(vbus: VbusServer, hostile: Hostile,
                                                               tmp_path: Path) -> None:
    # The only board answers every identity request with an identity lacking the scene's features.
    run = Run(vbus, tmp_path, 30, "--handshake-timeout", "10")
    bad = P.Identity(version_major=P.PROTOCOL_VERSION[0], version_minor=P.PROTOCOL_VERSION[1], features=P.FeatureBits(0),
                     max_nodes=64, max_springs=255, max_faces=64, max_ring=64, loop_rate=1000, firmware_version=1,
                     serial=0x1234)
    end = time.monotonic() + 20
    while run.proc.poll() is None and time.monotonic() < end:
        m = hostile.bus.recv(timeout=0.05)
        if m is not None and m.arbitration_id == P.IdentityRequest.ID:
            hostile.send(bad)
    run.finish()
    assert run.rc == 1, run.err
    s = run.assert_records()
    assert "refusing to run" in str(s["error"]) and "lacks feature(s)" in str(s["error"]), s


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_a_duplicated_identity_is_not_a_reboot(vbus: VbusServer, hostile: Hostile, tmp_path: Path, profile: str) -> None:
    # The bus delivers every identity frame twice (its duplicate fault, filtered to the identity's id): one
    # handshake, no re-identification, nothing refused, the run drives the board to its end.
    from hapticsim.vbus.control import VbusControl

    with VbusControl(port=vbus.port) as ctl:
        ctl.fault("can0", "filter", id=P.Identity.ID, mask=0x7FF)
        ctl.fault("can0", "duplicate", p=1.0)
        emu = start_emulator(vbus, "press-slide", contact_point(SCENE), 30, "--profile", profile)
        run = Run(vbus, tmp_path, 6, "--handshake-timeout", "10", "--profile", profile)
        try:
            run.finish()
        finally:
            stop(emu)
        duplicated = int(ctl.stats("can0")["duplicated"])
    assert run.rc == 0, run.err
    s = run.assert_records()
    assert duplicated >= 1, s
    assert s["error"] == "", s["error"]
    assert int(s["handshakes"]) == 1 and int(s["reidentifications"]) == 0, run.err  # type: ignore[call-overload]
    if profile == "fd":  # (classic: the repeated parts are dropped by reassembly before any identity is decoded)
        assert int(s["identity_repeats"]) >= 1, run.err  # type: ignore[call-overload]
    assert int(s["command_refusals"]) == 0 and "board refused" not in run.err, run.err  # type: ignore[call-overload]
    assert int(s["downloads"]) >= 1, s  # type: ignore[call-overload]
