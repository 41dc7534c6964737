#!/usr/bin/env python3
"""Software-in-the-loop test: the QEMU firmware image exchanges real CAN frames with a host-side driver through the
virtual bus (hapticsim.vbus), and gets its tool pose from the bench over the sensor link (UART1).

    hapticsim-vbus (C++ server, 127.0.0.1, free port)
      ^ socketcand + FD plugin             ^ hapticsim.vbus.uart_bridge (UART0 <-> can0)
    this driver (python-can)             QEMU mps2-an386, scenario `run` (10 kHz SysTick)
                                           ^ UART1: firmware/tools/qemu_sensor_link.py (tool pose)

Checks, in order: handshake (identity with capabilities and build id), stream rates set by register_write, a
heartbeat_host stream, `command arm`, patch download (multi-frame), tool pose pressing into the patch -> contact_event
contact_made and force_report with the force along the outward normal (+z), a bad patch -> fault patch_invalid with
the offending spring index; then clear_fault, re-download; host silence -> fault watchdog_expired, the force ramps to
zero within the ramp bound and stays zero (latched) while heartbeats resume, until `command arm` brings it back.
Exit status 0 on success; QEMU, the bridge and the bus server are always stopped.

With --lockstep the image runs its `lockstep` scenario (time advances only by `command step`): step replies carry
exact ticks, contact and force arrive, and a long step without host frames expires the watchdog exactly its timeout
after the last host frame.

Usage: qemu_sil.py IMAGE.elf [--timeout 90] [--lockstep]
"""
from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

import can

from hapticsim import protocol as p
from hapticsim.vbus.python_can_plugin import VirtualBusFd
from hapticsim.vbus.server_process import VbusServer, find_server_binary
from hapticsim.vbus.uart_bridge import UartBridge

sys.path.insert(0, str(Path(__file__).resolve().parent))
from qemu_sensor_link import SensorLink  # noqa: E402

SPACING = 0.005
ORIGIN = (0.1, 0.0, 0.0)
TICK_HZ = 10000
RAMP_TICKS = 200          # watchdog_ramp_ms 20 at 10 kHz (firmware default; the protocol has no register for it)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def grid_patch(patch_id: int, bad_spring: int | None = None) -> Any:
    """5 x 5 sheet in z = 0 around ORIGIN: the inner 3 x 3 nodes simulated, the 16 around them the held ring
    (the same patch as firmware/app/tests/test_patch_session.cpp)."""
    index: dict[tuple[int, int], int] = {}
    n = 0
    for j in range(1, 4):
        for i in range(1, 4):
            index[i, j] = n
            n += 1
    r = 0
    for j in range(5):
        for i in range(5):
            if (i, j) not in index:
                index[i, j] = 9 + r
                r += 1
    pos = {k: (SPACING * (i - 2), SPACING * (j - 2), 0.0) for (i, j), k in index.items()}
    nodes = [p.PatchNode(pos=pos[k], home=pos[k], mass=0.002, home_k_s=20.0, home_k_d=0.01, id=k)
             for k in range(9)]
    ring = [p.RingNode(node=k, pos=pos[k]) for k in range(9, 25)]
    springs = []
    for j in range(5):
        for i in range(5):
            for di, dj in ((1, 0), (0, 1), (1, 1)):
                if i + di > 4 or j + dj > 4:
                    continue
                a, b = index[i, j], index[i + di, j + dj]
                if a >= 9 and b >= 9:
                    continue
                if a >= 9:
                    a, b = b, a
                rest = SPACING * (2 ** 0.5 if di and dj else 1.0)
                springs.append(p.PatchSpring(a=a, b=b, k_s=200.0, k_d=0.0, rest=rest))
    if bad_spring is not None:
        springs[bad_spring] = p.PatchSpring(a=springs[bad_spring].a, b=60, k_s=200.0, k_d=0.0, rest=SPACING)
    faces = []
    contact = 0
    for j in range(4):
        for i in range(4):
            if (i, j) == (2, 2):
                contact = len(faces)
            faces.append(p.PatchFace(n=(index[i, j], index[i + 1, j], index[i + 1, j + 1]), id=len(faces)))
            faces.append(p.PatchFace(n=(index[i, j], index[i + 1, j + 1], index[i, j + 1]), id=len(faces)))
    return p.PatchDownload(patch_id=patch_id, features=p.FeatureBits.STICKY_NODE, origin=ORIGIN, contact_face=contact,
                           nodes=nodes, springs=springs, faces=faces, ring=ring)


class Host:
    """The host side on the virtual bus: sends messages, collects everything the board sends."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.sender = p.Sender("fd")
        self.rx = p.Reassembler("fd", timeout=0.5)
        self.inbox: list[Any] = []
        self.log: list[Any] = []        # every board message, in arrival order
        self.lock = threading.Lock()
        self.send_lock = threading.Lock()
        self.alive = threading.Event()  # heartbeats flowing
        self.stop = threading.Event()
        self.errors: list[str] = []
        self._rx_thread = threading.Thread(target=self._receive, daemon=True)
        self._hb_thread = threading.Thread(target=self._heartbeat, daemon=True)
        self._rx_thread.start()
        self._hb_thread.start()

    def send(self, msg: object) -> None:
        with self.send_lock:
            for can_id, data in self.sender.encode(msg):
                self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=True,
                                          bitrate_switch=True))

    def _receive(self) -> None:
        while not self.stop.is_set():
            m = self.bus.recv(0.1)
            if m is None:
                continue
            try:
                msg = self.rx.feed(m.arbitration_id, bytes(m.data), time.monotonic())
            except p.CodecError as e:
                self.errors.append(str(e))
                continue
            if msg is not None:
                with self.lock:
                    self.inbox.append(msg)
                    self.log.append(msg)

    def _heartbeat(self) -> None:
        seq = 0
        while not self.stop.is_set():
            if self.alive.is_set():
                self.send(p.HeartbeatHost(state=p.HostState.RUNNING, seq=seq & 0xFF))
                seq += 1
            time.sleep(0.02)

    def wait_for(self, cls: type, timeout: float, pred: Callable[[Any], bool] = lambda m: True) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                for i, m in enumerate(self.inbox):
                    if isinstance(m, cls) and pred(m):
                        del self.inbox[i]
                        return m
            time.sleep(0.005)
        raise AssertionError(f"no {cls.__name__} matching the condition within {timeout} s")

    def clear(self) -> None:
        with self.lock:
            self.inbox.clear()

    def request(self, msg: Any, reply: type, timeout: float = 10.0) -> Any:
        self.send(msg)
        return self.wait_for(reply, timeout, lambda m: getattr(m, "seq", None) == msg.seq)

    def close(self) -> None:
        self.stop.set()
        self._hb_thread.join(timeout=2)
        self._rx_thread.join(timeout=2)


def norm(v: Any) -> float:
    return float(sum(float(c) ** 2 for c in v) ** 0.5)


def scenario(host: Host, sensor: SensorLink) -> None:
    t0 = time.monotonic()
    step = 20.0

    host.send(p.IdentityRequest(version_major=p.PROTOCOL_VERSION[0], version_minor=p.PROTOCOL_VERSION[1]))
    ident = host.wait_for(p.Identity, step)
    print(f"handshake: features={int(ident.features):#06x} build_id={ident.serial:#010x} loop_rate={ident.loop_rate}")
    assert ident.loop_rate == TICK_HZ, ident

    # Stream rates a Python bridge can carry (the defaults are 1 kHz for tool_state and patch_state).
    for seq, (reg, value) in enumerate(((p.Register.TOOL_STATE_RATE, 50), (p.Register.PATCH_STATE_RATE, 50),
                                        (p.Register.FORCE_REPORT_RATE, 500)), start=1):
        rep = host.request(p.RegisterWrite(reg=reg, seq=seq, value=value), p.RegisterReply)
        assert rep.status == p.RegisterStatus.OK, rep
    host.alive.set()
    rep = host.request(p.Command(op=p.CommandOp.ARM, seq=10, arg=0), p.CommandReply)
    assert rep.status == p.CommandStatus.OK and rep.state in (p.BoardState.READY, p.BoardState.IN_CONTACT), rep
    print(f"armed: state={rep.state.name.lower()} tick={rep.tick}")

    host.send(grid_patch(3))
    # The tool above the sheet first, then 2 mm into it, just off the centre node.
    seq = sensor.send_pose((ORIGIN[0] + 0.0003, 0.0001, 0.002), (0.0, 0.0, 1.0))
    sensor.wait_ack(seq)
    time.sleep(0.05)
    host.clear()
    seq = sensor.send_pose((ORIGIN[0] + 0.0003, 0.0001, -0.002), (0.0, 0.0, 1.0))
    tick = sensor.wait_ack(seq)
    ev = host.wait_for(p.ContactEvent, step, lambda m: m.kind == p.ContactKind.CONTACT_MADE)
    assert ev.patch_id == 3, ev
    fr = host.wait_for(p.ForceReport, step, lambda m: m.force[2] > 0.05)
    assert p.ToolFlags.IN_CONTACT in p.ToolFlags(fr.flags), fr
    print(f"contact: pose applied at tick {tick}, contact_made face {ev.face}, force {tuple(round(f, 3) for f in fr.force)} N")
    ps = host.wait_for(p.PatchState, step, lambda m: m.patch_id == 3)
    print(f"patch_state: {ps.count if hasattr(ps, 'count') else len(ps.nodes)} nodes, scale {ps.scale}")

    # A bad patch: spring 5 names node 60 -> fault patch_invalid, detail 5, outputs cut at once.
    host.clear()
    host.send(grid_patch(4, bad_spring=5))
    fm = host.wait_for(p.Fault, step, lambda m: p.FaultBits.PATCH_INVALID in p.FaultBits(m.raised))
    assert fm.detail == 5 and fm.state == p.BoardState.FAULT, fm
    host.wait_for(p.ForceReport, step, lambda m: norm(m.force) == 0.0)
    print(f"bad patch: fault patch_invalid detail={fm.detail} state={fm.state.name.lower()}")
    rep = host.request(p.Command(op=p.CommandOp.ARM, seq=11, arg=0), p.CommandReply)
    assert rep.status == p.CommandStatus.FAULTS_LATCHED, rep
    rep = host.request(p.Command(op=p.CommandOp.CLEAR_FAULT, seq=12, arg=0), p.CommandReply)
    assert rep.status == p.CommandStatus.OK and rep.state == p.BoardState.IDLE, rep
    rep = host.request(p.Command(op=p.CommandOp.ARM, seq=13, arg=0), p.CommandReply)
    assert rep.status == p.CommandStatus.OK, rep
    host.send(grid_patch(5))
    host.clear()
    fr = host.wait_for(p.ForceReport, step, lambda m: m.force[2] > 0.05)
    print(f"recovered: clear_fault, arm, patch 5, force {fr.force[2]:.3f} N")

    # Host silence: the watchdog expires, the force ramps to zero within RAMP_TICKS and stays there.
    host.alive.clear()
    fm = host.wait_for(p.Fault, step, lambda m: p.FaultBits.WATCHDOG_EXPIRED in p.FaultBits(m.raised))
    assert fm.state == p.BoardState.TIMEOUT, fm
    t_exp = fm.tick
    time.sleep(0.3)
    with host.lock:
        reports = [m for m in host.log if isinstance(m, p.ForceReport)]
    after = [m for m in reports if 0 <= ((m.tick - t_exp) & 0xFFFF) < 0x8000]
    assert after, "no force_report after the expiry"
    late = [m for m in after if ((m.tick - t_exp) & 0xFFFF) > RAMP_TICKS]
    assert late and all(norm(m.force) == 0.0 for m in late), [(m.tick, m.force) for m in late[:5]]
    ramp = [norm(m.force) for m in after if ((m.tick - t_exp) & 0xFFFF) <= RAMP_TICKS]
    assert all(b <= a + 1e-3 for a, b in zip(ramp, ramp[1:])), ramp
    print(f"watchdog: expired at tick {t_exp}, {len(ramp)} reports in the ramp "
          f"({ramp[0] if ramp else 0:.3f} N -> 0), zero from tick +{RAMP_TICKS}")

    # Heartbeats resume: the latch holds (state timeout, zero force) until the explicit arm.
    host.alive.set()
    time.sleep(0.3)
    host.clear()
    hb = host.wait_for(p.HeartbeatBoard, step)
    assert hb.state == p.BoardState.TIMEOUT and p.FaultBits.WATCHDOG_EXPIRED in p.FaultBits(hb.faults), hb
    fr = host.wait_for(p.ForceReport, step)
    assert norm(fr.force) == 0.0, fr
    rep = host.request(p.Command(op=p.CommandOp.ARM, seq=14, arg=0), p.CommandReply)
    assert rep.status == p.CommandStatus.OK and rep.faults == 0, rep
    host.clear()
    fr = host.wait_for(p.ForceReport, step, lambda m: m.force[2] > 0.05)
    print(f"latched until arm: heartbeat state timeout while host alive, force back to {fr.force[2]:.3f} N after arm")
    assert not host.errors, host.errors[:5]
    print(f"qemu_sil: ok ({time.monotonic() - t0:.1f} s)")


def lockstep_scenario(host: Host, sensor: SensorLink) -> None:
    """The `lockstep` image: time advances only by `command step`, so tick numbers are exact."""
    t0 = time.monotonic()
    step = 20.0
    host.send(p.IdentityRequest(version_major=p.PROTOCOL_VERSION[0], version_minor=p.PROTOCOL_VERSION[1]))
    host.wait_for(p.Identity, step)
    for seq, (reg, value) in enumerate(((p.Register.TOOL_STATE_RATE, 0), (p.Register.PATCH_STATE_RATE, 0),
                                        (p.Register.FORCE_REPORT_RATE, 1000)), start=1):
        assert host.request(p.RegisterWrite(reg=reg, seq=seq, value=value), p.RegisterReply).status == p.RegisterStatus.OK
    rep = host.request(p.Command(op=p.CommandOp.ARM, seq=10, arg=0), p.CommandReply)
    assert rep.status == p.CommandStatus.OK, rep
    tick = rep.tick
    host.send(grid_patch(3))
    seq = 20

    def run(n: int) -> Any:
        nonlocal seq, tick
        seq += 1
        r = host.request(p.Command(op=p.CommandOp.STEP, seq=seq & 0xFF, arg=n), p.CommandReply, timeout=60.0)
        assert r.status == p.CommandStatus.OK and r.tick == tick + n, (r, tick, n)
        tick = r.tick
        return r

    sensor.send_pose((ORIGIN[0] + 0.0003, 0.0001, 0.002), (0.0, 0.0, 1.0))
    run(10)
    host.clear()
    s = sensor.send_pose((ORIGIN[0] + 0.0003, 0.0001, -0.002), (0.0, 0.0, 1.0))
    time.sleep(0.05)  # the pose crosses another socket: give it time to arrive before the step
    run(1)
    sensor.wait_ack(s)
    r = run(300)
    ev = host.wait_for(p.ContactEvent, step, lambda m: m.kind == p.ContactKind.CONTACT_MADE)
    fr = host.wait_for(p.ForceReport, step, lambda m: m.force[2] > 0.05)
    assert r.state == p.BoardState.IN_CONTACT, r
    print(f"lockstep: exact ticks, contact_made at tick {ev.tick}, force {fr.force[2]:.3f} N at tick {tick}")
    # No host frame during a long step: the watchdog expires exactly its timeout after the step command.
    t_cmd = tick
    r = run(2500)
    fm = host.wait_for(p.Fault, step, lambda m: p.FaultBits.WATCHDOG_EXPIRED in p.FaultBits(m.raised))
    after = (fm.tick - t_cmd) & 0xFFFF
    assert after in (2000, 2001) and r.state == p.BoardState.TIMEOUT, (after, r)
    print(f"lockstep: watchdog expired {after} ticks after the last host frame (timeout 200 ms)")
    rep = run(1)
    assert rep.state == p.BoardState.TIMEOUT
    assert not host.errors, host.errors[:5]
    print(f"qemu_sil lockstep: ok ({time.monotonic() - t0:.1f} s)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("elf", type=Path)
    ap.add_argument("--timeout", type=float, default=90.0)
    ap.add_argument("--lockstep", action="store_true", help="run the image's lockstep scenario instead")
    args = ap.parse_args(argv)
    if find_server_binary() is None:
        print("qemu_sil: SKIP (hapticsim-vbus is not built: cmake --preset host && cmake --build --preset host)")
        return 0
    uart0, uart1 = free_port(), free_port()
    vbus = VbusServer(channels=("can0",)).start()
    qemu: subprocess.Popen[bytes] | None = None
    bridge: UartBridge | None = None
    sensor = SensorLink()
    host: Host | None = None
    stop = threading.Event()
    try:
        cmd = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-nic", "none", "-monitor", "none",
               "-icount", "shift=0", "-serial", f"tcp:127.0.0.1:{uart0},server=on",
               "-serial", f"tcp:127.0.0.1:{uart1},server=on",
               "-semihosting-config", f"enable=on,target=native,arg={'lockstep' if args.lockstep else 'run'}",
               "-kernel", str(args.elf)]
        qemu = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        # QEMU waits for a client on each serial socket in turn: UART0 (the bridge) first, then UART1.
        bridge = UartBridge(uart0, vbus.port, "can0", connect_timeout=30.0)
        sensor.connect("127.0.0.1", uart1, timeout=30.0)
        threading.Thread(target=bridge.run, args=(stop,), daemon=True).start()
        host = Host(VirtualBusFd(channel="can0", host="127.0.0.1", port=vbus.port))
        timer = threading.Timer(args.timeout, lambda: qemu.kill() if qemu else None)
        timer.daemon = True
        timer.start()
        (lockstep_scenario if args.lockstep else scenario)(host, sensor)
        timer.cancel()
        return 0
    except AssertionError as e:
        print(f"qemu_sil: FAIL {e}")
        if host is not None:
            with host.lock:
                tail = host.log[-12:]
            for m in tail:
                print(f"  last: {m}")
        return 1
    finally:
        stop.set()
        if host is not None:
            host.close()
            host.bus.shutdown()
        sensor.close()
        if qemu is not None:
            qemu.kill()
            qemu.wait(timeout=10)
        if bridge is not None:
            bridge.close()
        vbus.stop()


if __name__ == "__main__":
    sys.exit(main())
