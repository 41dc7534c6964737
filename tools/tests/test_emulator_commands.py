"""The emulated board's side of protocol 2.0: command arm / disarm / clear_fault / step with command_reply,
the watchdog latch that only an explicit arm clears, and the per-node home springs of patch_download."""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.emulator.device import DeviceConfig
from hapticsim.emulator.host_stub import patch_to_message
from hapticsim.emulator.patch import grid_patch
from hapticsim.emulator.state_machine import State

from test_emulator_protocol import ORIGIN, UP, Rig  # noqa: E402  (shared rig, same directory)

C = P.CommandOp
S = P.CommandStatus


@pytest.fixture(params=["fd", "classic"])
def rig(request: pytest.FixtureRequest) -> Iterator[Rig]:
    r = Rig(request.param)
    yield r
    r.close()


def reply(r: Rig) -> P.CommandReply:
    reps = r.host.take(P.CommandReply)
    assert len(reps) == 1, reps
    return reps[0]


def test_arm_and_disarm_without_heartbeat_state(rig: Rig) -> None:
    r = rig
    seq = r.host.command(C.ARM)
    r.step(1)
    rep = reply(r)
    assert (rep.op, rep.seq, rep.status, rep.state) == (C.ARM, seq, S.OK, P.BoardState.READY)
    assert r.device.state == State.READY
    seq = r.host.command(C.ARM)  # already armed: ok, nothing changes
    r.step(1)
    assert reply(r).status == S.OK and r.device.state == State.READY
    seq = r.host.command(C.DISARM)
    r.step(1)
    rep = reply(r)
    assert (rep.seq, rep.status, rep.state) == (seq, S.OK, P.BoardState.IDLE)
    assert r.device.state == State.IDLE


def test_disarm_in_contact_cuts_the_force(rig: Rig) -> None:
    r = rig.armed_with_patch()
    r.tool = r.centre - 0.004 * UP
    r.step(100, heartbeat_every=20)
    assert r.device.state == State.IN_CONTACT and np.linalg.norm(r.device.last_force) > 0.1
    f_armed = float(np.linalg.norm(r.device.last_force))
    r.host.command(C.DISARM)
    r.step(1)
    assert reply(r).state == P.BoardState.IDLE
    assert 0.0 < float(np.linalg.norm(r.device.last_force)) < f_armed  # ramping down, as on a watchdog expiry
    r.step(r.device.watchdog.ramp_ticks)
    assert not r.device.last_force.any()  # zero within the ramp bound
    # Heartbeats `running` re-arm a clean idle board (protocol 1.0 behaviour kept): arming is a host decision.
    r.step(20, heartbeat_every=5)
    assert r.device.state == State.IN_CONTACT


def test_fault_needs_clear_fault_then_arm(rig: Rig) -> None:
    r = rig
    r.host.heartbeat()
    bad = patch_to_message(grid_patch(), ORIGIN)
    bad.nodes[2].mass = 0.0
    r.host.send(bad)
    r.step(2)
    assert r.device.state == State.FAULT and r.device.faults & P.FaultBits.PATCH_INVALID
    r.host.command(C.ARM)
    r.step(1)
    rep = reply(r)
    assert (rep.status, rep.state) == (S.FAULTS_LATCHED, P.BoardState.FAULT)
    assert rep.faults & P.FaultBits.PATCH_INVALID and "faults_latched" in r.device.last_reason
    r.host.command(C.CLEAR_FAULT)
    r.step(1)
    rep = reply(r)
    assert (rep.status, rep.state, rep.faults) == (S.OK, P.BoardState.IDLE, 0)
    r.host.command(C.CLEAR_FAULT)  # nothing to clear any more
    r.step(1)
    assert reply(r).status == S.WRONG_STATE
    r.host.command(C.ARM)
    r.step(1)
    assert reply(r).status == S.OK and r.device.state == State.READY


def test_watchdog_latch_survives_disarm_heartbeats_and_handshake(rig: Rig) -> None:
    r = rig.armed_with_patch()
    r.step(r.device.watchdog.timeout_ticks + r.device.watchdog.ramp_ticks + 5)  # host silent
    assert r.device.state == State.TIMEOUT and r.device.faults == P.FaultBits.WATCHDOG_EXPIRED
    # Disarm goes to idle but keeps the latch: a `running` heartbeat must not arm it again.
    r.host.command(C.DISARM)
    r.step(1)
    assert reply(r).faults == P.FaultBits.WATCHDOG_EXPIRED
    r.host.identity_request()
    r.step(40, heartbeat_every=5)
    assert r.device.state == State.IDLE and r.device.faults == P.FaultBits.WATCHDOG_EXPIRED
    assert not r.device.last_force.any()
    hb = r.host.last(P.HeartbeatBoard)
    assert hb.faults == P.FaultBits.WATCHDOG_EXPIRED
    r.host.command(C.ARM)
    r.step(1)
    rep = reply(r)
    assert (rep.status, rep.state, rep.faults) == (S.OK, P.BoardState.READY, 0)


@pytest.mark.parametrize("op", [4, 0x55, 255])
def test_unknown_op_is_answered(rig: Rig, op: int) -> None:
    r = rig
    seq = r.host.command(op)
    r.step(1)
    rep = reply(r)
    assert (rep.op, rep.seq, rep.status) == (op, seq, S.UNKNOWN_COMMAND)
    assert r.device.rx_errors == 0 and not r.host.errors


def test_step_is_unsupported_on_a_real_time_board(rig: Rig) -> None:
    r = rig
    r.host.command(C.STEP, 10)
    r.step(1)
    assert reply(r).status == S.UNSUPPORTED and r.device.steps_remaining == 0


def test_step_runs_exactly_the_ticks_and_replies_after_the_last() -> None:
    r = Rig("fd", DeviceConfig(lockstep=True))
    try:
        r.host.command(C.ARM)
        r.step(1)
        reply(r)
        t0 = r.device.tick_count
        seq = r.host.command(C.STEP, 37)
        r.link.poll()
        # A lock-step runner ticks while steps are owed; the reply comes with the last one, not before.
        ticks = 0
        while r.device.steps_remaining > 0:
            assert not any(isinstance(m, P.CommandReply) for m in r.device.outbox)
            r.device.tick(r.tool)
            ticks += 1
        r.link.flush()
        r.host.poll()
        rep = reply(r)
        assert ticks == 37 and (rep.seq, rep.status, rep.tick) == (seq, S.OK, t0 + 37)
        for bad in (0, 0x10000):
            r.host.command(C.STEP, bad)
            r.step(1)
            assert reply(r).status == S.BAD_ARGUMENT
    finally:
        r.close()


def test_home_springs_come_from_the_node_fields(rig: Rig) -> None:
    r = rig
    p = grid_patch()
    board = np.flatnonzero(~p.ring)
    p.home_ks[board] = 10.0 + np.arange(board.size)   # a different home spring per node ([0044])
    p.home_kd[board] = 0.01 * np.arange(board.size)
    msg = patch_to_message(p, ORIGIN)
    assert not any(s.a == s.b for s in msg.springs)   # no a == b stand-in: home springs travel in the nodes
    assert [n.home_k_s for n in msg.nodes] == pytest.approx(p.home_ks[board])
    r.host.heartbeat()
    r.host.send(msg)
    r.step(2)
    lp = r.device.loop.patch
    n = len(board)
    assert lp.home_ks[:n] == pytest.approx(p.home_ks[board], rel=1e-6)
    assert lp.home_kd[:n] == pytest.approx(p.home_kd[board], rel=1e-6, abs=1e-9)
    assert not lp.home_ks[n:].any()  # ring nodes are held, their home spring is irrelevant


def test_home_spring_stiffness_changes_the_force(rig: Rig) -> None:
    forces = []
    for home_ks in (20.0, 200.0):
        r = Rig(rig.host.profile)
        try:
            r.patch = grid_patch(home_ks=home_ks)
            r.armed_with_patch()
            r.tool = r.centre - 0.003 * UP
            r.step(300, heartbeat_every=50)
            forces.append(r.device.last_normal)
        finally:
            r.close()
    assert forces[1] > forces[0] > 0.0


def test_protocol_1_self_spring_is_refused_with_its_index(rig: Rig) -> None:
    """Protocol 1.0 sent a home spring as a spring with a == b; a 2.0 host sends per-node home springs and
    the firmware refuses the 1.0 form, so the board answers patch_invalid naming the spring."""
    r = rig
    p = grid_patch(home_ks=0.0, home_kd=0.0)
    msg = patch_to_message(p, ORIGIN)
    msg.springs.append(P.PatchSpring(a=0, b=0, k_s=33.0, k_d=0.0, rest=0.0))
    r.host.heartbeat()
    r.host.send(msg)
    r.step(2)
    assert r.device.state == State.FAULT and r.device.faults & P.FaultBits.PATCH_INVALID
    fault = r.host.last(P.Fault)
    assert fault.raised & P.FaultBits.PATCH_INVALID and fault.detail == len(msg.springs) - 1
    assert "springs" in r.device.last_reason and "home_k_s" in r.device.last_reason
    assert r.device.loop is None


def test_runner_command_clock_ticks_only_on_step() -> None:
    import threading
    import uuid

    import can

    from hapticsim.emulator.emulator import Emulator
    from hapticsim.emulator.host_stub import HostStub
    from hapticsim.emulator.scenarios import make_scenario

    ch = f"emu-step-{uuid.uuid4().hex}"
    host_bus, dev_bus = can.Bus(interface="virtual", channel=ch), can.Bus(interface="virtual", channel=ch)
    emu = Emulator(dev_bus, make_scenario("press", np.array([0.0, 0.0, 0.0])), DeviceConfig(lockstep=True),
                   tool="script")
    result: dict[str, float] = {}
    th = threading.Thread(target=lambda: result.update(emu.run(None, "command", bus_idle_s=1.0)), daemon=True)
    th.start()
    host = HostStub(host_bus, "fd")
    try:
        def wait_reply(seq: int) -> P.CommandReply:
            for _ in range(400):  # a bound, not a timing assertion: the reply is what is checked
                host.poll(timeout=0.05)
                for rep in host.take(P.CommandReply):
                    if rep.seq == seq:
                        return rep
            raise AssertionError(f"no command_reply for seq {seq}")

        rep = wait_reply(host.command(C.ARM))
        assert rep.status == S.OK and rep.tick == 0  # no tick ran without a step
        rep = wait_reply(host.command(C.STEP, 25))
        assert (rep.status, rep.tick) == (S.OK, 25)
        rep = wait_reply(host.command(C.STEP, 5))
        assert rep.tick == 30 and emu.device.tick_count == 30
    finally:
        th.join(timeout=30.0)
        host_bus.shutdown()
        dev_bus.shutdown()
    assert result["ticks"] == 30.0


def test_identity_request_does_not_feed_the_watchdog(rig: Rig) -> None:
    """A host that only handshakes is not driving the board (firmware/app/bus_endpoint.hpp): identity requests
    every 20 ticks do not keep an armed board alive, while heartbeats at the same period do."""
    r = rig.armed_with_patch()
    timeout = r.device.watchdog.timeout_ticks
    assert timeout > 40
    for _ in range(timeout // 20 + 2):
        r.host.identity_request()
        r.step(20)
    assert r.device.state == State.TIMEOUT and r.device.faults & P.FaultBits.WATCHDOG_EXPIRED
    assert r.host.take(P.Identity)  # each request was still answered
    r.host.command(C.ARM)
    r.step(1)
    assert reply(r).status == S.OK
    r.step(3 * timeout, heartbeat_every=20)
    assert r.device.state == State.READY and not r.device.faults


def test_time_sync_request_feeds_the_watchdog_and_is_answered(rig: Rig) -> None:
    r = rig.armed_with_patch()
    timeout = r.device.watchdog.timeout_ticks
    for k in range(3 * timeout // 20):
        r.host.send(P.TimeSyncRequest(host_time=1000 + k))
        r.step(20)
    assert r.device.state == State.READY and not r.device.faults
    reps = r.host.take(P.TimeSyncReply)
    assert [m.host_time for m in reps] == [1000 + k for k in range(3 * timeout // 20)]
    assert all(b.board_tick > a.board_tick for a, b in zip(reps, reps[1:]))


def test_board_messages_on_the_bus_do_not_feed_the_watchdog(rig: Rig) -> None:
    """Another board's traffic (or an echo) is not the host: it must not keep the output alive."""
    r = rig.armed_with_patch()
    timeout = r.device.watchdog.timeout_ticks
    for k in range(timeout // 10 + 2):
        r.host.send(P.HeartbeatBoard(state=P.BoardState.READY, seq=k & 0xFF, faults=P.FaultBits(0), uptime=k,
                                     rx_frames=0, tx_frames=0, rx_errors=0, tx_dropped=0))
        r.step(10)
    assert r.device.state == State.TIMEOUT


def test_force_registers_refused_while_armed_stream_rates_allowed(rig: Rig) -> None:
    """As the firmware: while the board drives, only the stream rates change; force-shaping registers get
    wrong_state with the value kept, and are accepted again once disarmed."""
    r = rig
    r.host.command(C.ARM)
    r.step(1)
    assert reply(r).status == S.OK and r.device.state == State.READY
    limit_before = r.device.regs.raw(int(P.Register.FORCE_LIMIT))
    r.host.take(P.RegisterReply)
    r.host.write_register(P.Register.FORCE_LIMIT, 2.5)
    r.host.write_register(P.Register.WATCHDOG_TIMEOUT, 300)
    r.host.write_register(P.Register.FORCE_REPORT_RATE, 200)
    r.step(1)
    reps = r.host.take(P.RegisterReply)
    assert [x.status for x in reps] == [P.RegisterStatus.WRONG_STATE, P.RegisterStatus.WRONG_STATE,
                                        P.RegisterStatus.OK]
    assert reps[0].value == limit_before and r.device.regs.raw(int(P.Register.FORCE_LIMIT)) == limit_before
    assert "watchdog_timeout" in r.device.last_reason and "disarm" in r.device.last_reason  # the last refusal
    assert r.device.state == State.READY  # a refused write is not a fault
    r.host.command(C.DISARM)
    r.step(1)
    assert reply(r).status == S.OK
    r.host.write_register(P.Register.FORCE_LIMIT, 2.5)
    r.step(1)
    rep = r.host.last(P.RegisterReply)
    assert rep.status == P.RegisterStatus.OK and r.device.output.limits.max_force_n == pytest.approx(2.5)
