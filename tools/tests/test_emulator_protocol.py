"""Conformance of the emulated board's side of the CAN protocol, message by message, over python-can's
in-process virtual bus (lock-step: the test decides every tick), plus the watchdog and bad host input."""
from __future__ import annotations

import struct
import uuid
from collections.abc import Iterator

import can
import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.protocol import node_stream
from hapticsim.protocol.wire import fd_round_up
from hapticsim.emulator.device import Device, DeviceConfig
from hapticsim.emulator.host_stub import HostStub, patch_to_message
from hapticsim.emulator.link import BusLink
from hapticsim.emulator.patch import grid_patch
from hapticsim.emulator.registers import bits_f32
from hapticsim.emulator.state_machine import State

ORIGIN = np.array([0.10, -0.05, 0.02])
UP = np.array([0.0, 0.0, 1.0])


class Rig:
    def __init__(self, profile: str = "fd", config: DeviceConfig | None = None) -> None:
        ch = f"emu-{uuid.uuid4().hex}"
        self.host_bus = can.Bus(interface="virtual", channel=ch)
        self.dev_bus = can.Bus(interface="virtual", channel=ch)
        self.device = Device(config)
        # The virtual bus stamps frames with wall time: on a loaded CI machine a 550-frame classic patch can
        # stall longer than the real-time 50 ms reassembly timeout, so the lock-step rig allows 10 s.
        self.link = BusLink(self.dev_bus, self.device, profile, reassembly_timeout=10.0)
        self.host = HostStub(self.host_bus, profile)
        self.host.reassembler = P.Reassembler(profile, timeout=10.0)
        self.patch = grid_patch(cut_threshold=0.4)
        self.centre = ORIGIN + self.patch.homes[self.patch.faces[self.patch.contact_face]].mean(axis=0)
        self.tool = self.centre + 0.005 * UP

    def step(self, n: int = 1, heartbeat_every: int = 0) -> None:
        for k in range(n):
            if heartbeat_every and k % heartbeat_every == 0:
                self.host.heartbeat()
            self.link.poll()
            self.device.tick(self.tool)
            self.link.flush()
        self.host.poll()

    def armed_with_patch(self, features: int = int(P.FeatureBits.STICKY_NODE)) -> "Rig":
        self.host.identity_request()
        self.host.heartbeat()
        self.host.download(self.patch, ORIGIN, features)
        self.step(2)
        assert self.device.state == State.READY
        return self

    def close(self) -> None:
        self.host_bus.shutdown()
        self.dev_bus.shutdown()


@pytest.fixture(params=["fd", "classic"])
def rig(request: pytest.FixtureRequest) -> Iterator[Rig]:
    r = Rig(request.param)
    yield r
    r.close()


@pytest.fixture
def fd_rig() -> Iterator[Rig]:
    r = Rig("fd")
    yield r
    r.close()


def test_identity_reply_reports_capabilities(rig: Rig) -> None:
    rig.host.identity_request()
    rig.step()
    ident = rig.host.last(P.Identity)
    assert ident is not None
    assert (ident.version_major, ident.version_minor) == P.PROTOCOL_VERSION
    assert ident.features & P.FeatureBits.STICKY_NODE and ident.features & P.FeatureBits.PUSH_FACE
    assert ident.max_nodes == P.CAPACITIES["patch_nodes"] and ident.max_springs == P.CAPACITIES["patch_springs"]
    assert ident.loop_rate == 1000 and ident.serial >> 16 == 0xE1A7  # the emulator says what it is


def test_board_heartbeat_rate_sequence_and_counters(rig: Rig) -> None:
    rig.step(1000)
    hbs = rig.host.take(P.HeartbeatBoard)
    assert len(hbs) == 10  # default heartbeat_rate 10 Hz at a 1 kHz loop
    assert [h.seq for h in hbs] == list(range(10))
    assert hbs[-1].uptime == 1000 and hbs[-1].tx_frames > 0 and hbs[0].state == P.BoardState.IDLE


def test_host_heartbeat_arms_and_pause_disarms(rig: Rig) -> None:
    rig.host.heartbeat(P.HostState.STARTING)
    rig.step()
    assert rig.device.state == State.IDLE
    rig.host.heartbeat(P.HostState.RUNNING)
    rig.step()
    assert rig.device.state == State.READY
    rig.host.heartbeat(P.HostState.PAUSED)
    rig.step()
    assert rig.device.state == State.IDLE


@pytest.mark.parametrize("reg", list(P.Register))
def test_every_register_reads_back_its_default(rig: Rig, reg: P.Register) -> None:
    seq = rig.host.read_register(reg)
    rig.step()
    rep = rig.host.last(P.RegisterReply)
    name, rtype, _u, _lo, _hi, default, _w = P.REGISTERS[int(reg)]
    assert rep.reg == reg and rep.seq == seq and rep.status == P.RegisterStatus.OK
    value = bits_f32(rep.value) if rtype == "f32" else rep.value
    if name == "loop_rate":
        assert value == 1000
    elif name == "uptime":
        assert value == 0  # read on the first tick
    else:
        assert value == pytest.approx(default)


def test_register_write_ok_then_applied(fd_rig: Rig) -> None:
    r = fd_rig
    r.host.write_register(P.Register.FORCE_LIMIT, 2.5)
    r.host.write_register(P.Register.HEARTBEAT_RATE, 100)
    r.step()
    reps = r.host.take(P.RegisterReply)
    assert [x.status for x in reps] == [P.RegisterStatus.OK] * 2
    assert bits_f32(reps[0].value) == pytest.approx(2.5)
    assert r.device.output.limits.max_force_n == pytest.approx(2.5)
    r.step(100)
    assert len(r.host.take(P.HeartbeatBoard)) == 10  # 100 Hz now


@pytest.mark.parametrize("reg,value,status", [
    (P.Register.FORCE_LIMIT, 25.0, P.RegisterStatus.OUT_OF_RANGE),
    (P.Register.FORCE_LIMIT, float("nan"), P.RegisterStatus.OUT_OF_RANGE),
    (P.Register.TECHNIQUE, 3, P.RegisterStatus.OUT_OF_RANGE),
    (P.Register.WATCHDOG_TIMEOUT, 5, P.RegisterStatus.OUT_OF_RANGE),
    (P.Register.LOOP_RATE, 500, P.RegisterStatus.READ_ONLY),
    (P.Register.UPTIME, 0, P.RegisterStatus.READ_ONLY),
    (P.Register.FEATURES_ENABLED, int(P.FeatureBits.SECOND_TOOL), P.RegisterStatus.UNSUPPORTED_FEATURE),
])
def test_register_write_errors_reply_and_keep_the_old_value(fd_rig: Rig, reg: P.Register, value: float,
                                                            status: P.RegisterStatus) -> None:
    r = fd_rig
    before = r.device.regs.raw(int(reg))
    seq = r.host.write_register(reg, value)
    r.step()
    rep = r.host.last(P.RegisterReply)
    assert rep.status == status and rep.seq == seq and rep.value == before
    assert r.device.regs.raw(int(reg)) == before
    assert r.device.state == State.IDLE  # not a fault: the board keeps running
    # The reason names the register and what was expected.
    assert P.REGISTERS[int(reg)][0] in r.device.last_reason or "features" in r.device.last_reason


@pytest.mark.parametrize("rid", [0x00, 0x7E, 0xFF])
def test_unknown_register_gets_a_decodable_reply(rig: Rig, rid: int) -> None:
    # Register ids are plain u8 on the wire: the request decodes, the reply goes through the codec.
    r = rig
    r.host.send(P.RegisterRead(reg=rid, seq=9))
    r.host.send(P.RegisterWrite(reg=rid, seq=10, value=1))
    r.step()
    replies = [(x.reg, x.seq, x.status) for x in r.host.take(P.RegisterReply)]
    assert replies == [(rid, 9, P.RegisterStatus.UNKNOWN_REGISTER), (rid, 10, P.RegisterStatus.UNKNOWN_REGISTER)]
    assert not r.host.errors and r.device.rx_errors == 0
    assert f"0x{rid:02X}" in r.device.last_reason


def test_patch_download_contact_force_and_streams(rig: Rig) -> None:
    r = rig.armed_with_patch()
    r.tool = r.centre - 0.003 * UP
    r.step(300, heartbeat_every=50)
    ce = r.host.take(P.ContactEvent)
    assert [(c.kind, c.face, c.patch_id) for c in ce] == [(P.ContactKind.CONTACT_MADE, r.patch.contact_face, 1)]
    assert r.device.state == State.IN_CONTACT
    fr = r.host.last(P.ForceReport)
    assert fr.flags & P.ToolFlags.IN_CONTACT and fr.normal > 0.05 and fr.force[2] == pytest.approx(fr.normal, abs=2e-3)
    ts = r.host.last(P.ToolState)
    assert ts.point == pytest.approx(tuple(r.tool), abs=1e-5) and ts.axis == pytest.approx((0, 0, 1), abs=1e-4)
    # patch_state: the sticky node's displacement from home, node-stream encoded.
    states = [s for s in r.host.take(P.PatchState) if s.tick == r.device.tick_count & 0xFFFF]
    nodes = sum(len(s.nodes) for s in states)
    assert nodes == min(int(P.REGISTERS[0x0C][5]), 9)  # 9 board nodes in a 5x5 grid with its ring
    disp = np.array([d for s in states for d in P.node_stream.unpack(s.scale, s.nodes)])
    k = int(np.argmax(np.abs(disp[:, 2])))
    expect = r.device.loop.x[k] - r.device.loop.home[k]
    assert disp[k] == pytest.approx(expect, abs=P.node_stream.resolution(states[0].scale))


def test_ring_update_changes_the_force(fd_rig: Rig) -> None:
    r = fd_rig.armed_with_patch()
    r.tool = r.centre - 0.003 * UP
    r.step(200, heartbeat_every=50)
    f0 = r.device.last_normal
    ring = int(r.patch.ring.sum())
    r.host.ring_update(1, np.tile([0.0, 0.0, -0.003], (ring, 1)))
    r.step(200, heartbeat_every=50)
    assert r.device.last_normal < f0
    r.host.ring_update(9, np.zeros((ring, 3)))  # another patch id: stale, ignored
    r.step(1)
    assert r.device.state == State.IN_CONTACT and not r.device.faults


def test_contact_lost_and_face_change_events(fd_rig: Rig) -> None:
    r = fd_rig.armed_with_patch()
    r.tool = r.centre - 0.002 * UP
    r.step(10, heartbeat_every=5)
    r.tool = r.tool + np.array([0.006, 0.0, 0.0])
    r.step(10, heartbeat_every=5)
    r.tool = r.tool + 0.01 * UP
    r.step(5)
    kinds = [c.kind for c in r.host.take(P.ContactEvent)]
    assert kinds[0] == P.ContactKind.CONTACT_MADE and P.ContactKind.FACE_CHANGED in kinds
    assert kinds[-1] == P.ContactKind.CONTACT_LOST
    assert r.device.state == State.READY


def test_cut_events(fd_rig: Rig) -> None:
    r = fd_rig.armed_with_patch(int(P.FeatureBits.STICKY_NODE | P.FeatureBits.CUTTING))
    assert r.device.loop.patch.cut_threshold == pytest.approx(0.4, abs=1e-3)
    for k in range(150):
        r.tool = r.centre - min(k, 100) * 1e-4 * UP
        r.step(1, heartbeat_every=1 if k % 20 == 0 else 0)
    r.tool = r.centre + 0.01 * UP
    r.step(2)
    kinds = [c.kind for c in r.host.take(P.CutEvent)]
    assert kinds[:2] == [P.CutKind.THRESHOLD_CROSSED, P.CutKind.CUT_START] and kinds[-1] == P.CutKind.CUT_STOP


def test_time_sync(fd_rig: Rig) -> None:
    r = fd_rig
    r.step(7)
    r.host.send(P.TimeSyncRequest(host_time=123456789))
    r.step()
    rep = r.host.last(P.TimeSyncReply)
    assert rep.host_time == 123456789 and rep.board_tick == 7


def test_watchdog_host_silent_force_ramps_to_zero_and_latches(fd_rig: Rig) -> None:
    r = fd_rig.armed_with_patch()
    r.tool = r.centre - 0.004 * UP
    r.step(300, heartbeat_every=20)
    r.host.heartbeat()
    r.step(1)  # the last host frame: silence from here on
    f_before = float(np.linalg.norm(r.device.last_force))
    assert f_before > 0.1
    timeout = r.device.watchdog.timeout_ticks
    ramp = r.device.watchdog.ramp_ticks
    forces, states = [], []
    for _ in range(timeout + ramp + 50):  # the host goes silent
        r.step(1)
        forces.append(float(np.linalg.norm(r.device.last_force)))
        states.append(r.device.state)
    expiry = states.index(State.TIMEOUT)
    # timeout ticks after the feed, counting the tick that carried the last frame (feed, then tick)
    assert expiry + 2 == timeout
    assert forces[expiry] < forces[expiry - 1]  # ramping from the expiry tick on
    assert max(forces[expiry + ramp - 1:]) == 0.0  # zero within the ramp bound
    faults = r.host.take(P.Fault)
    assert faults and faults[0].raised & P.FaultBits.WATCHDOG_EXPIRED
    # The host comes back talking: the latch holds, force stays off.
    r.step(100, heartbeat_every=10)
    assert r.device.state == State.TIMEOUT and not r.device.last_force.any()
    # Nor does a new handshake, nor clear_fault: the latch needs the explicit arm.
    r.host.identity_request()
    seq = r.host.command(P.CommandOp.CLEAR_FAULT)
    r.step(50, heartbeat_every=10)
    assert r.device.state == State.TIMEOUT and r.device.faults == P.FaultBits.WATCHDOG_EXPIRED
    assert not r.device.last_force.any()
    rep = r.host.last(P.CommandReply)
    assert (rep.seq, rep.status, rep.faults) == (seq, P.CommandStatus.WRONG_STATE, P.FaultBits.WATCHDOG_EXPIRED)
    seq = r.host.command(P.CommandOp.ARM)
    r.step(100, heartbeat_every=10)
    rep = r.host.take(P.CommandReply)[-1]
    assert (rep.op, rep.seq, rep.status, rep.faults) == (P.CommandOp.ARM, seq, P.CommandStatus.OK, 0)
    assert r.device.state in (State.READY, State.IN_CONTACT) and np.linalg.norm(r.device.last_force) > 0.1


def test_force_report_under_the_force_limit_carries_the_clamped_force_and_the_request(rig: Rig) -> None:
    """force and normal are what the safety stage commands (here clamped by the force limit), requested and
    requested_normal the technique's force beside them; a clamp is not a fixed-point bound (no saturated flag)."""
    limit = 0.02
    rig.host.write_register(P.Register.FORCE_LIMIT, limit)
    rig.step(1)
    r = rig.armed_with_patch()
    r.tool = r.centre - 0.004 * UP
    r.step(300, heartbeat_every=20)
    assert r.device.state == State.IN_CONTACT and r.device.last_normal > 5 * limit
    fr = r.host.last(P.ForceReport)
    assert float(np.linalg.norm(fr.force)) == pytest.approx(limit, abs=1.5e-3)
    assert fr.normal == pytest.approx(fr.force[2], abs=2e-3)  # the normal rendering: the force along the normal
    assert fr.requested_normal == pytest.approx(r.device.last_normal, abs=1e-3)
    assert fr.requested[2] == pytest.approx(fr.requested_normal, abs=2e-3)
    assert fr.requested_normal > 5 * fr.normal
    assert not fr.flags & P.ToolFlags.SATURATED


def test_force_report_in_timeout_carries_zero_and_the_request(rig: Rig) -> None:
    """The host falls silent: the output ramps to zero and stays off, and the report says so (force and normal 0)
    while the technique, still pressed, keeps requesting its force beside it."""
    r = rig.armed_with_patch()
    r.tool = r.centre - 0.004 * UP
    r.step(300, heartbeat_every=20)
    pressed = r.device.last_normal
    assert pressed > 0.1
    r.step(r.device.watchdog.timeout_ticks + r.device.watchdog.ramp_ticks + 100)  # no host frame
    assert r.device.state == State.TIMEOUT
    fr = r.host.last(P.ForceReport)
    assert fr.force == (0.0, 0.0, 0.0) and fr.normal == 0.0
    assert fr.requested_normal == pytest.approx(pressed, rel=0.02)
    assert fr.requested[2] == pytest.approx(pressed, rel=0.02)


def bad_patches() -> list[tuple[str, object, int]]:
    base = grid_patch()
    cases = []
    m = patch_to_message(base, ORIGIN)
    m.nodes[4].mass = 0.0
    cases.append(("zero mass", m, 4))
    m = patch_to_message(base, ORIGIN)
    m.springs[3].b = 60  # inside the wire's index range, beyond this patch's nodes and ring
    cases.append(("spring index", m, 3))
    m = patch_to_message(base, ORIGIN)
    m.faces[2].n = (1, 1, 2)
    cases.append(("repeated face node", m, 2))
    m = patch_to_message(base, ORIGIN)
    m.contact_face = 60
    cases.append(("contact face", m, 0))
    m = patch_to_message(base, ORIGIN)
    m.springs[0].k_s = -5.0
    cases.append(("negative stiffness", m, 0))
    m = patch_to_message(base, ORIGIN, int(P.FeatureBits.STICKY_NODE | P.FeatureBits.SECOND_TOOL))
    cases.append(("unsupported feature", m, 0))
    return cases


@pytest.mark.parametrize("name,msg,detail", bad_patches(), ids=[c[0] for c in bad_patches()])
def test_malformed_patch_faults_clearly_and_the_board_keeps_running(fd_rig: Rig, name: str, msg: object,
                                                                    detail: int) -> None:
    r = fd_rig
    r.host.heartbeat()
    r.host.send(msg)
    r.step(2)
    fault = r.host.last(P.Fault)
    assert fault is not None and fault.raised & P.FaultBits.PATCH_INVALID and fault.detail == detail
    assert r.device.state == State.FAULT and "expected" in r.device.last_reason
    assert not r.device.last_force.any()
    # Still alive: heartbeats continue, a new handshake clears the fault, a good patch runs.
    r.step(100)
    assert r.host.last(P.HeartbeatBoard).state == P.BoardState.FAULT
    r.host.identity_request()
    r.host.heartbeat()
    r.host.download(r.patch, ORIGIN)
    r.step(2)
    assert r.device.state == State.READY and r.device.loop is not None


@pytest.mark.parametrize("frame", [
    (0x7FF, b"\x00"),                       # unknown id
    (P.HeartbeatHost.ID, b"\x01"),          # too short
    (P.HeartbeatHost.ID, b"\x09" + bytes(15)),  # bad enum value
    (P.PatchDownload.ID, b"\x05\x03\x00" + bytes(61)),  # multi-frame continuation without a start
    (P.PatchState.ID, bytes(8)),            # a board-to-host message: ignored, not an error
])
def test_garbage_frames_are_counted_not_fatal(fd_rig: Rig, frame: tuple[int, bytes]) -> None:
    r = fd_rig
    can_id, data = frame
    r.host.send_raw(can_id, data)
    r.step(1)
    expected = 0 if can_id == P.PatchState.ID else 1
    assert r.device.rx_errors == expected
    r.host.identity_request()
    r.step(1)
    assert r.host.last(P.Identity) is not None


def test_corrupted_patch_transfer_is_rejected_by_crc(fd_rig: Rig) -> None:
    r = fd_rig
    frames = P.encode(patch_to_message(r.patch, ORIGIN), "fd", transfer_id=3)
    can_id, data = frames[1]
    frames[1] = (can_id, data[:10] + bytes([data[10] ^ 0x40]) + data[11:])
    for f in frames:
        r.host.send_raw(*f)
    r.step(1)
    assert r.device.loop is None and r.device.rx_errors == 1 and "CRC" in r.device.last_reason


def test_patch_swap_happens_at_a_tick_boundary_without_contact_restart(fd_rig: Rig) -> None:
    r = fd_rig.armed_with_patch()
    r.tool = r.centre - 0.002 * UP
    r.step(50, heartbeat_every=10)
    r.host.take(P.ContactEvent)
    p2 = grid_patch(patch_id=2)
    r.host.download(p2, ORIGIN)
    r.step(20, heartbeat_every=10)
    assert r.device.patch_id == 2 and r.device.state == State.IN_CONTACT
    assert not r.host.take(P.ContactEvent)  # hand-off, not a new contact
    assert {s.patch_id for s in r.host.take(P.PatchState)[-2:]} == {2}


def test_non_finite_tool_point_faults_without_nan_reaching_the_motor(fd_rig: Rig) -> None:
    r = fd_rig.armed_with_patch()
    r.tool = np.array([np.nan, 0.0, 0.0])
    r.step(1)
    assert r.device.state == State.FAULT and r.device.faults & P.FaultBits.NON_FINITE
    assert np.all(np.isfinite(r.device.last_force)) and not r.device.last_force.any()


def test_raw_unknown_register_reply_layout(fd_rig: Rig) -> None:
    r = fd_rig
    r.host.send_raw(P.RegisterWrite.ID, bytes([0x55, 4]) + struct.pack("<I", 1))  # 6 B: a valid FD length
    r.link.poll()
    r.link.flush()
    m = r.host_bus.recv(timeout=0.0)
    while m is not None and m.arbitration_id != P.RegisterReply.ID:
        m = r.host_bus.recv(timeout=0.0)
    assert m is not None
    reg, seq, status, value = struct.unpack_from("<BBBI", bytes(m.data))
    assert (reg, seq, status, value) == (0x55, 4, int(P.RegisterStatus.UNKNOWN_REGISTER), 0)


def test_ring_update_beyond_the_ring_faults_with_the_index(fd_rig: Rig) -> None:
    r = fd_rig.armed_with_patch()
    ring = int(r.patch.ring.sum())
    r.host.ring_update(1, np.zeros((3, 3)), first=ring - 1)  # entries ring-1 .. ring+1: two too many
    r.step(2)
    fault = r.host.last(P.Fault)
    assert fault.raised & P.FaultBits.PATCH_INVALID and fault.detail == ring + 1
    assert r.device.state == State.FAULT and f"{ring} ring nodes" in r.device.last_reason


# ring_update bytes: patch_id, seq, first_node, scale, count, then 3 int8 per node.
OUT_OF_SPEC_RING = [("shift 13", 3, 13), ("shift 15", 3, 15), ("saturated shift 15", 3, 0x8F),
                    ("reserved scale bit", 3, 0x12), ("-128 delta", 7, 0x80),
                    ("beyond the ring capacity", 2, P.CAPACITIES["patch_ring"] - 1)]


@pytest.mark.parametrize("name,at,value", OUT_OF_SPEC_RING, ids=[c[0] for c in OUT_OF_SPEC_RING])
def test_out_of_spec_ring_update_is_counted_and_never_applied(fd_rig: Rig, name: str, at: int, value: int) -> None:
    r = fd_rig.armed_with_patch()
    assert r.device.loop is not None
    ring = r.device.loop.x[r.device.ring_index].copy()
    scale, nodes = node_stream.pack([(0.0, 0.0, -0.001), (0.0005, 0.0, 0.0)])
    payload = P.encode_payload(P.RingUpdate(patch_id=1, first_node=0, scale=scale, nodes=nodes))[0]
    good = payload + bytes(fd_round_up(len(payload)) - len(payload))  # one CAN FD frame with its zero padding
    bad = bytearray(good)
    bad[at] = value
    errors = r.device.rx_errors
    r.host.send_raw(P.RingUpdate.ID, bytes(bad))
    r.step(1)
    assert r.device.rx_errors == errors + 1 and r.device.rx_out_of_spec == 1
    assert np.array_equal(r.device.loop.x[r.device.ring_index], ring)
    assert r.device.state == State.READY
    r.step(200)  # the heartbeat reports the rejection
    assert r.host.last(P.HeartbeatBoard).rx_errors == r.device.rx_errors
    r.host.send_raw(P.RingUpdate.ID, good)  # the next good update applies
    r.step(1)
    assert r.device.loop.x[r.device.ring_index[0], 2] == pytest.approx(ring[0, 2] - 0.001, abs=1e-5)


def test_friction_patch_renders_a_tangential_force(fd_rig: Rig) -> None:
    r = fd_rig
    r.patch.friction = np.full(len(r.patch.faces), 0.3)
    r.patch.cut_threshold = 0.0  # no cutting: its feedback scaling would hide the friction ratio
    r.armed_with_patch(int(P.FeatureBits.PUSH_FACE | P.FeatureBits.FRICTION))
    r.host.write_register(P.Register.TECHNIQUE, int(P.Technique.PUSH_FACE))
    r.tool = r.centre - 0.002 * UP
    r.step(100, heartbeat_every=20)
    for _ in range(30):  # slide at 10 mm/s in -y
        r.tool = r.tool - np.array([0.0, 1e-5, 0.0])
        r.step(1, heartbeat_every=1)
    f = r.device.last_force
    assert f[1] > 0.0 and f[1] == pytest.approx(0.3 * r.device.last_normal, rel=0.05)
