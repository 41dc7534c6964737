"""One bench: the device under test, the bus (and its fault control), the host driver, and the scene.

The scene is a flat 5 x 5 grid of tissue (10 mm spacing, z = 0, outward normal +z) whose border is the
level-two ring; the board gets its 3 x 3 interior. Positions travel relative to the patch origin (0, 0, 0).
The host's reference force is its own model of the patch (the emulator's numpy patch loop, method 600 with
the same technique and weighting the board reports) run on the tool point the board itself reports, to the
static equilibrium of a hold: a board that computes a different force fails, whatever its implementation.
"""
from __future__ import annotations

import copy
import time
from typing import Any

import can
import numpy as np
import numpy.typing as npt
import pytest

from hapticsim import protocol as P
from hapticsim.emulator.host_stub import patch_to_message
from hapticsim.emulator.patch import Patch, grid_patch
from hapticsim.emulator.patch_loop import Combine, LoopConfig, PatchLoop, Technique

from .devices import DeviceUnavailable, DeviceUnderTest
from .host_driver import HostDriver, HostTimeout

UP = np.array([0.0, 0.0, 1.0])
TECHNIQUE_FEATURE = {P.Technique.STICKY_NODE: P.FeatureBits.STICKY_NODE,
                     P.Technique.SHRINK_FACE: P.FeatureBits.SHRINK_FACE,
                     P.Technique.PUSH_FACE: P.FeatureBits.PUSH_FACE}
# Outside the watchdog tests the host relaxes the watchdog: a loaded 2-core CI machine can leave the host
# process unscheduled for longer than the 200 ms default, and that is not what those tests examine.
RELAXED_WATCHDOG_MS = 2000
# Wall seconds the host keeps retrying the handshake to resynchronise with a board after a bus fault: the
# no-hang bound (a board that needs longer fails the test that left it so).
RESYNC_S = 30.0
# Stream rates of the bench (Hz). The protocol defaults (tool_state and patch_state at 1 kHz, ~3000 frames/s)
# swamp a Python host and the QEMU image's UART bridge: replies then queue behind stream frames for seconds.
# The figures the tests take do not depend on the rates.
BENCH_RATES = {P.Register.FORCE_REPORT_RATE: 500, P.Register.TOOL_STATE_RATE: 100, P.Register.PATCH_STATE_RATE: 50}


def make_patch(patch_id: int = 1, cut_threshold: float = 0.0, ks: float = 200.0) -> Patch:
    return grid_patch(patch_id=patch_id, cut_threshold=cut_threshold, ks=ks)


def contact_centre(patch: Patch, face: int | None = None) -> npt.NDArray[np.float64]:
    f = patch.contact_face if face is None else face
    return np.asarray(patch.homes[patch.faces[f]].mean(axis=0), dtype=np.float64)


def reference_normal(patch: Patch, technique: P.Technique, point: npt.ArrayLike, ticks: int = 1500) -> float:
    """The host's static reference: approach `point` straight down from 5 mm above it, then hold."""
    tech = Technique(int(technique))
    combine = Combine.WEIGHTED if tech == Technique.PUSH_FACE else Combine.MEAN
    loop = PatchLoop(copy.deepcopy(patch),
                     LoopConfig(dt=1e-3, technique=tech, combine=combine, max_node_step=0.002))
    p = np.asarray(point, dtype=np.float64)
    start = p + 0.005 * UP
    out = None
    approach = 300
    for k in range(ticks):
        s = min(1.0, (k + 1) / approach)
        out = loop.tick(start + (p - start) * s, UP)
    assert out is not None
    return float(out.normal_force)


class Bench:
    def __init__(self, device: DeviceUnderTest, bus: can.BusABC, profile: str, ctl: Any, channel: str | None) -> None:
        self.device = device
        self.bus = bus
        self.ctl = ctl
        self.channel = channel
        self.host = HostDriver(bus, profile)
        self.host.time_scale = device.time_scale
        self.identity: P.Identity | None = None
        self.patch = make_patch()
        self.patch_msg: P.PatchDownload | None = None
        self.has_commands: bool | None = None
        self.hold_magnitude = 0.0   # |F| of the last hold a test recorded (safety tests)

    def close(self) -> None:
        self.host.close()
        self.bus.shutdown()

    def reset(self) -> None:
        """Between tests on a shared device: faults off, tool back above the tissue, board back to idle
        (a handshake clears a latched timeout or fault), every writable register at its default."""
        h = self.host
        if self.ctl is not None:
            self.ctl.clear_faults(self.channel)
        h.heartbeat_state = P.HostState.PAUSED
        if self.has_commands is not False:
            try:
                h.command(P.CommandOp.DISARM, timeout=1.5)
            except HostTimeout:
                # Either a board without `command` (protocol 1.0: it arms on the running heartbeat), or one
                # still draining what a bus-fault test left queued in front of it (the QEMU image behind its
                # UART bridge after a babbling node): resynchronise first, then ask once more.
                h.handshake(timeout=RESYNC_S / 3)
                try:
                    h.command(P.CommandOp.DISARM, timeout=3.0)
                except HostTimeout:
                    if self.has_commands:
                        raise
                    self.has_commands = False
            if self.has_commands is not False:
                h.command(P.CommandOp.CLEAR_FAULT)   # wrong_state when there is nothing to clear: fine
                self.has_commands = True
        if self.device.can_move:
            self.device.move(tuple(float(v) for v in contact_centre(make_patch()) + 0.01 * UP), 0.05)
        self.identity = h.handshake(timeout=RESYNC_S / 3)
        for rid, (_name, rtype, _u, _lo, _hi, default, writable) in P.REGISTERS.items():
            if writable:
                value = BENCH_RATES.get(P.Register(rid), default if rtype == "f32" else int(default))
                self.expect_ok(h.write_register(P.Register(rid), value))
        h.stop_heartbeat()
        h.clear()
        self.patch = make_patch()
        self.patch_msg = None

    # ---- capabilities -------------------------------------------------------------------------------
    def require_protocol(self) -> None:
        """Skip (with the reason) when the device does not answer the handshake at all."""
        try:
            self.identity = self.host.handshake(timeout=8.0)
        except HostTimeout as e:
            pytest.skip(f"device {self.device.name} does not speak the CAN protocol over the bridge: {e}")
        got = (self.identity.version_major, self.identity.version_minor)
        if got[0] != P.PROTOCOL_VERSION[0]:
            where = getattr(self.device, "image", None)
            pytest.skip(f"device {self.device.name} speaks protocol {got[0]}.{got[1]}, the host codec "
                        f"{P.PROTOCOL_VERSION[0]}.{P.PROTOCOL_VERSION[1]}: rebuild the image ({where})")

    def require_motion(self) -> None:
        if not self.device.can_move:
            why = getattr(self.device, "no_motion", None) or (
                f"device {self.device.name}: the bench cannot move its instrument (no scripted tool input)")
            pytest.skip(f"{why}, so contact cannot be made")

    def require_faults(self) -> None:
        if self.ctl is None:
            pytest.skip(f"device {self.device.name}: a real bus, no fault injection")

    def require_feature(self, bits: P.FeatureBits) -> None:
        ident = self.identity or self.host.handshake()
        if not ident.features & bits:
            pytest.skip(f"device {self.device.name} does not report feature {bits!r} "
                        f"(features 0x{int(ident.features):X})")

    # ---- sequences ----------------------------------------------------------------------------------
    def bring_up(self, technique: P.Technique = P.Technique.STICKY_NODE, patch: Patch | None = None,
                 watchdog_ms: int = RELAXED_WATCHDOG_MS, rates: bool = True, load: bool = True,
                 force_rate: int = 500) -> None:
        h = self.host
        self.identity = h.handshake()
        self.expect_ok(h.write_register(P.Register.WATCHDOG_TIMEOUT, watchdog_ms))
        if rates:
            # 1 kHz streams would swamp a Python host on a loaded machine; the figures are rate independent.
            self.expect_ok(h.write_register(P.Register.FORCE_REPORT_RATE, force_rate))
            self.expect_ok(h.write_register(P.Register.TOOL_STATE_RATE, 100))
            self.expect_ok(h.write_register(P.Register.PATCH_STATE_RATE, 50))
            self.expect_ok(h.write_register(P.Register.HEARTBEAT_RATE, 50))
        self.expect_ok(h.write_register(P.Register.TECHNIQUE, int(technique)))
        h.start_heartbeat()
        if load:
            self.load(patch or self.patch, technique)
        self.arm()
        h.wait_until(lambda: h.board_state() in (P.BoardState.READY, P.BoardState.IN_CONTACT), 5.0,
                     f"board state ready (last heartbeat: {h.last(P.HeartbeatBoard)}, commands: {self.has_commands})")

    def load(self, patch: Patch, technique: P.Technique = P.Technique.STICKY_NODE) -> P.PatchDownload:
        self.patch = patch
        self.patch_msg = patch_to_message(patch, (0.0, 0.0, 0.0), int(TECHNIQUE_FEATURE[technique]))
        try:
            self.host.download(self.patch_msg)
        except HostTimeout as e:
            if self.device.patches_known:
                raise
            # Capability detection for images whose patch support is not known in advance (QEMU, a real
            # board): no patch_state and no fault means the board ignores patch_download.
            if any(f.raised & P.FaultBits.PATCH_INVALID for f in self.host.all(P.Fault)):
                raise
            pytest.skip(f"device {self.device.name} does not take patches: {e} and no fault was raised "
                        "(its bus endpoint ignores patch_download)")
        return self.patch_msg

    def arm(self) -> None:
        """The explicit arm (it also clears a latched watchdog expiry); ok when already armed."""
        if self.has_commands is False:
            return  # protocol 1.0 board: the running heartbeat arms a clean idle board
        rep = self.host.command(P.CommandOp.ARM)
        assert rep.status == P.CommandStatus.OK, f"arm: {rep.status!r} in state {rep.state!r}, faults {rep.faults!r}"

    def write_config(self, reg: P.Register, value: float | int) -> None:
        """A configuration write that works on boards that take it only without force (the firmware refuses
        every register but the stream rates while it drives the motors, with wrong_state): disarm, write,
        re-arm. The tool may press meanwhile; the force ramps back after the arm."""
        h = self.host
        rep = h.write_register(reg, value)
        if rep.status == P.RegisterStatus.WRONG_STATE:
            # A running host heartbeat re-arms a clean idle board: pause it while the board is disarmed.
            hb = h.heartbeat_state
            h.heartbeat_state = P.HostState.PAUSED
            assert h.command(P.CommandOp.DISARM).status == P.CommandStatus.OK
            rep = h.write_register(reg, value)
            h.heartbeat_state = hb
            self.expect_ok(rep)
            self.arm()
            h.wait_until(lambda: h.board_state() in (P.BoardState.READY, P.BoardState.IN_CONTACT), 5.0,
                         f"board re-armed after writing {reg.name}")
            return
        self.expect_ok(rep)

    @staticmethod
    def expect_ok(rep: P.RegisterReply) -> P.RegisterReply:
        assert rep.status == P.RegisterStatus.OK, f"register {rep.reg!r}: {rep.status!r}"
        return rep

    def move(self, point: npt.ArrayLike, seconds: float) -> None:
        try:
            self.device.move(tuple(float(v) for v in np.asarray(point)), seconds)  # type: ignore[arg-type]
        except DeviceUnavailable as e:
            pytest.skip(str(e))

    def device_ticks(self, seconds: float, timeout: float | None = None) -> list[P.ForceReport]:
        """Waits until `seconds` of DEVICE time have passed (by the force reports' ticks), returns them."""
        h = self.host
        first = h.wait_for(P.ForceReport, timeout=5.0, what="(force stream)")
        loop_rate = self.loop_rate()
        need = int(seconds * loop_rate)
        t_wait = timeout if timeout is not None else max(10.0, 20.0 * seconds)
        t_wait *= h.time_scale
        deadline = time.monotonic() + t_wait
        t0 = time.monotonic()
        while True:
            reps = h.all(P.ForceReport, t0)
            if reps and _tick_diff(reps[-1].tick, first.tick) >= need:
                return reps
            if time.monotonic() > deadline:
                raise HostTimeout(f"host: {seconds} s of device time did not pass within {t_wait:.0f} s wall")
            time.sleep(0.01)

    def loop_rate(self) -> int:
        ident = self.identity or self.host.handshake()
        return int(ident.loop_rate) or 1000

    def press(self, point: npt.ArrayLike, approach_s: float = 0.3, hold_s: float = 0.6) -> list[P.ForceReport]:
        """Moves to 2 mm above `point`, presses down to it, holds; returns the force reports of the hold."""
        p = np.asarray(point, dtype=np.float64)
        self.move(p + 0.002 * UP, approach_s)
        self.device_ticks(approach_s + 0.05)
        self.move(p, approach_s)
        self.device_ticks(approach_s + 0.1)
        return self.device_ticks(hold_s)

    def node_port(self) -> int:
        """The TCP port of the device's node on the virtual bus (the node that is not this host)."""
        mine = getattr(self.bus, "local_port", None)
        for n in self.ctl.nodes(self.channel):
            if n["port"] != mine:
                return int(n["port"])
        raise AssertionError("no device node on the virtual bus")


def xfail_on(request: pytest.FixtureRequest, bench: Bench, device: str, reason: str) -> None:
    """A known disagreement of one device with the bench (measured, reported to its owner): a non-strict xfail
    for that device only, so the log keeps the figures and the other devices keep asserting."""
    if bench.device.name == device:
        request.applymarker(pytest.mark.xfail(reason=f"{device}: {reason}", strict=False))


def _tick_diff(a: int, b: int) -> int:
    return (int(a) - int(b)) & 0xFFFF


def tick_diff(a: int, b: int) -> int:
    return _tick_diff(a, b)
