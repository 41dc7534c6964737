"""A hostile host: malformed, out-of-spec, out-of-order, duplicated, stale and flooding traffic and commands in
the wrong state, sent at the device under test (emulator, native firmware, QEMU firmware) by the bench's fake host.

Each test asserts the four promises of a board to a hostile peer: it does not crash or hang (it still answers a
handshake and a register read, the fixture checks the process is alive); every rejected frame is counted (the
board's own heartbeat_board.rx_errors grew by exactly the number of frames the project's reference codec, the
Python Reassembler on a fresh state, refuses in the same sequence); nothing refused is applied (the patch and the
force stay as they were); and every force_report is finite and within the force limit (the commanded force:
protocol 2.3). A board's counters are read after a time_sync round trip that follows the hostile frames, from
the first heartbeat sent after its reply: by then every earlier frame has been taken in and counted.
"""
from __future__ import annotations

import copy
import math
import time
from collections.abc import Iterable
from typing import Any

import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.protocol.hostile import Frames, refused, reject_vectors, vector_frames

from .bench import UP, Bench, contact_centre
from .host_driver import HostDriver, bits_f32

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
LIMIT_N = float(P.REGISTERS[int(P.Register.FORCE_LIMIT)][5])  # the bench resets every register to its default
UNKNOWN_IDS = (0x001, 0x0FF, 0x123, 0x3FF, 0x500, 0x7F0, 0x7FF)


# ---- the board's side -----------------------------------------------------------------------------------
def board_counters(h: HostDriver, tries: int = 5) -> P.HeartbeatBoard:
    """The board's heartbeat sent after it took in everything sent so far: a time_sync round trip first (a
    reply to any try counts, every try follows what was sent before it; a board draining a backlog answers
    an early try late)."""
    stamps: set[int] = set()
    t_first = time.monotonic()
    for _ in range(tries):
        stamp = (int(time.monotonic() * 1e6) + len(stamps)) & 0xFFFFFFFF
        stamps.add(stamp)
        h.send(P.TimeSyncRequest(host_time=stamp))
        try:
            h.wait_for(P.TimeSyncReply, lambda m: m.host_time in stamps, timeout=2.0, since=t_first)
        except AssertionError:
            continue
        replied = min(r.wall for r in h.timed(P.TimeSyncReply, t_first) if r.msg.host_time in stamps)
        return h.wait_for(P.HeartbeatBoard, timeout=3.0, since=replied + 1e-6, what="after the time sync")
    raise AssertionError(f"no time_sync reply in {tries} tries ({h.link_summary()})")


def counted(before: P.HeartbeatBoard, after: P.HeartbeatBoard) -> int:
    return (int(after.rx_errors) - int(before.rx_errors)) & 0xFFFF  # a u16 on the wire


def send_all(h: HostDriver, frames: Iterable[tuple[int, bytes]]) -> None:
    for can_id, data in frames:
        h.send_raw(can_id, data)


def assert_safe_forces(h: HostDriver, since: float) -> list[P.ForceReport]:
    reps = h.all(P.ForceReport, since)
    for r in reps:
        values = [*r.force, r.normal, *r.requested, r.requested_normal]
        assert all(math.isfinite(float(x)) for x in values), f"non-finite force_report {r}"
        mag = float(np.linalg.norm(r.force))
        assert mag <= LIMIT_N * 1.0001, f"commanded |F| {mag} N beyond the limit {LIMIT_N} N: {r}"
    return reps


def assert_still_talks(bench: Bench) -> None:
    """Alive, answering, and its log (where the device keeps one) without a traceback or a sanitizer report."""
    h = bench.host
    h.handshake(timeout=10.0)
    assert h.read_register(P.Register.FORCE_LIMIT).status == P.RegisterStatus.OK
    assert bench.device.alive()
    log = getattr(bench.device, "log_path", None)
    if log is not None and log.is_file():
        text = log.read_text(errors="replace")
        for bad in ("Traceback", "runtime error:", "Sanitizer", "terminate called"):
            assert bad not in text, f"{log}: {bad!r} in the device log"


def reaching(bench: Bench, frames: Frames) -> Frames:
    """The frames the board's CAN acceptance filter lets in (a board with a filter never sees the others:
    the filter is where they are refused, as on the real controller)."""
    ids = bench.device.accepted_ids
    return frames if ids is None else [f for f in frames if f[0] in ids]


def expect_counted(bench: Bench, frames: Frames, at_least: int = 1) -> int:
    """Sends the frames and asserts the board counted exactly the reference codec's refusals of those its
    acceptance filter lets in (the reference refusing >= at_least of all of them)."""
    assert refused(frames) >= at_least, f"not hostile: the reference refuses {refused(frames)} frames"
    want = refused(reaching(bench, frames))
    h = bench.host
    before = board_counters(h)
    send_all(h, frames)
    after = board_counters(h)
    assert counted(before, after) == want, (f"the board counted {counted(before, after)} rejected frames, the "
                                            f"reference codec refuses {want}")
    return want


def valid_single_frames() -> Frames:
    """One valid frame of every single-frame host-to-board message (FD)."""
    msgs: list[Any] = [P.HeartbeatHost(state=P.HostState.RUNNING, seq=7), P.TimeSyncRequest(host_time=12345),
                       P.RegisterRead(reg=P.Register.FORCE_LIMIT, seq=200),
                       P.IdentityRequest(version_major=P.PROTOCOL_VERSION[0], version_minor=P.PROTOCOL_VERSION[1]),
                       P.Command(op=int(P.CommandOp.CLEAR_FAULT), seq=201, arg=0)]
    out: Frames = []
    for m in msgs:
        out += P.encode(m, "fd", 0)
    return out


def patch_frames(bench: Bench, patch_id: int, tid: int) -> Frames:
    assert bench.patch_msg is not None
    msg = copy.copy(bench.patch_msg)
    msg.patch_id = patch_id
    frames = P.encode(msg, "fd", tid)
    assert len(frames) >= 3, "the bench patch is expected to take a multi-frame transfer"
    return frames


def running_patch(h: HostDriver, since: float) -> int:
    return int(h.wait_for(P.PatchState, timeout=3.0, since=since, what="(patch stream)").patch_id)


# ---- the tests -----------------------------------------------------------------------------------------
def test_truncated_oversized_and_unknown_frames_are_counted(armed: Bench) -> None:
    h = armed.host
    t0 = time.monotonic()
    bad: Frames = []
    for can_id, data in valid_single_frames():
        shorter = max(n for n in FD_LENGTHS if n < len(data))
        bad.append((can_id, data[:shorter]))                              # truncated
        bad.append((can_id, data + bytes(64 - len(data))))                # padded far beyond the message
        bad.append((can_id, bytes(0)))                                    # empty
    bad += [(i, bytes(range(8))) for i in UNKNOWN_IDS]                    # ids outside the message set
    # Keep only what the reference refuses (a short form the spec allows is not malformed), at least the ids.
    bad = [f for f in bad if refused([f]) == 1]
    expect_counted(armed, bad, at_least=len(UNKNOWN_IDS) + 5)
    assert running_patch(h, time.monotonic()) == armed.patch_msg.patch_id  # type: ignore[union-attr]
    assert h.board_state() in (P.BoardState.READY, P.BoardState.IN_CONTACT)
    assert_safe_forces(h, t0)
    assert_still_talks(armed)


def test_out_of_spec_values_from_the_reject_vectors_are_counted_and_not_applied(armed: Bench) -> None:
    h = armed.host
    t0 = time.monotonic()
    vs = reject_vectors("h2b")
    assert {v["message"] for v in vs} >= {"ring_update", "patch_download"}
    frames: Frames = []
    pid = armed.patch_msg.patch_id  # type: ignore[union-attr]
    for v in vs:
        fs = vector_frames(v)
        if v["message"] == "ring_update":
            # The running patch's id: the board would apply it if it took the out-of-spec field.
            fs = [(i, bytes([pid]) + d[1:]) for i, d in fs]
        frames += fs
    expect_counted(armed, frames, at_least=len(vs))
    assert running_patch(h, time.monotonic()) == pid   # the bad patch_download did not replace the patch
    assert not any(f.raised & ~P.FaultBits.PATCH_INVALID for f in h.all(P.Fault, t0)), h.all(P.Fault, t0)
    assert_safe_forces(h, t0)
    assert_still_talks(armed)


def test_bad_crc_and_out_of_order_transfers_are_counted_and_not_applied(armed: Bench) -> None:
    h = armed.host
    t0 = time.monotonic()
    pid = armed.patch_msg.patch_id  # type: ignore[union-attr]
    crc = patch_frames(armed, pid + 1, 0xA1)
    last_id, last = crc[-1]
    crc[-1] = (last_id, last[:3] + bytes([last[3] ^ 0x5A]) + last[4:])   # the last part's first byte: CRC fails
    middle = patch_frames(armed, pid + 2, 0xA2)
    k = len(middle) // 2
    middle[k] = (middle[k][0], middle[k][1][:5] + bytes([middle[k][1][5] ^ 0x01]) + middle[k][1][6:])  # payload bit
    swapped = patch_frames(armed, pid + 3, 0xA3)
    swapped[1], swapped[2] = swapped[2], swapped[1]                       # parts out of order
    no_start = patch_frames(armed, pid + 4, 0xA4)[1:]                     # parts without their start
    for seq in (crc, middle, swapped, no_start):
        expect_counted(armed, seq)
    assert running_patch(h, time.monotonic()) == pid
    # A part of another transfer inside a running one: that part is refused, the running transfer completes.
    mixed = patch_frames(armed, pid + 5, 0xA5)
    other = patch_frames(armed, pid + 6, 0xA6)
    assert expect_counted(armed, [mixed[0], other[1], *mixed[1:]]) == 1
    assert running_patch(h, time.monotonic()) == pid + 5
    assert_safe_forces(h, t0)
    assert_still_talks(armed)


def test_duplicated_parts_are_not_errors_and_the_transfer_applies(armed: Bench) -> None:
    h = armed.host
    pid = armed.patch_msg.patch_id  # type: ignore[union-attr]
    frames = patch_frames(armed, pid + 1, 0xB1)
    doubled = [f for f in frames for _ in (0, 1)]                         # every part twice (CAN retransmits)
    assert refused(doubled) == 0
    t0 = time.monotonic()
    before = board_counters(h)
    send_all(h, doubled)
    h.wait_for(P.PatchState, lambda s: s.patch_id == pid + 1, timeout=5.0, since=t0, what="(the doubled patch)")
    after = board_counters(h)
    assert counted(before, after) == 0
    assert_safe_forces(h, t0)


def test_in_contact_stale_and_out_of_spec_rings_leave_the_force_unchanged(armed: Bench) -> None:
    armed.require_motion()
    h = armed.host
    c = contact_centre(armed.patch)
    hold = armed.press(c - 0.003 * UP, hold_s=0.3)
    f0 = float(np.mean([r.normal for r in hold[len(hold) // 2:]]))
    assert f0 > 0.05
    pid = armed.patch_msg.patch_id  # type: ignore[union-attr]
    t0 = time.monotonic()
    # A stale ring (a patch the board does not run) with the largest legal deltas: ignored, not an error.
    stale = P.encode(P.RingUpdate(patch_id=(pid + 40) & 0xFF, seq=1, first_node=0, scale=12,
                                  nodes=[P.NodeDelta(d=(127, 127, 127))] * 8), "fd", 0)
    assert refused(stale) == 0
    bad = [(i, bytes([pid]) + d[1:]) for v in reject_vectors("h2b") if v["message"] == "ring_update"
           for i, d in vector_frames(v)]
    before = board_counters(h)
    for _ in range(20):
        send_all(h, stale + bad)
    after = board_counters(h)
    assert counted(before, after) == 20 * refused(bad)
    during = armed.device_ticks(0.2)
    f1 = float(np.mean([r.normal for r in during[len(during) // 2:]]))
    assert f1 == pytest.approx(f0, rel=0.05, abs=0.02)
    assert_safe_forces(h, t0)
    armed.move(c + 0.01 * UP, 0.2)


@pytest.mark.timeout(120)
def test_a_flood_at_bus_rate_is_counted_and_survived(armed: Bench) -> None:
    armed.require_faults()
    h = armed.host
    port = armed.node_port()
    t0 = time.monotonic()
    before = board_counters(h)
    ctl = armed.ctl
    rx0 = int(ctl.node("can0", port)["rx_drops"])
    b0 = int(ctl.stats("can0")["babbled"])
    # Back to back: the babbler takes every idle bit time of the bus. Its frames are patch_download parts
    # without a start (an identifier every board's filter lets in, below the streams and the host's heartbeat
    # in priority): each one a refusal.
    junk = bytes([0xA5] * 8)
    assert refused([(P.PatchDownload.ID, junk)] * 3) == 3
    ctl.fault("can0", "babble", id=hex(P.PatchDownload.ID), len=8, data=junk.hex(), period_us=0)
    # A board behind a slower link (QEMU's UART bridge) gets a shorter flood: it takes the backlog in at its
    # link's rate, and the host's frames queue behind it.
    seconds = 1.0 if armed.device.time_scale <= 1.0 else 0.15
    try:
        time.sleep(seconds)
    finally:
        ctl.babble_off("can0")
    babbled = int(ctl.stats("can0")["babbled"]) - b0
    assert babbled > 1000 * seconds, f"the babbler sent {babbled} frames in {seconds:.2f} s: not a flood"
    # A board that falls behind catches up: the count is exact once it has taken in the backlog.
    after = board_counters(h, tries=10)
    lost = int(ctl.node("can0", port)["rx_drops"]) - rx0   # frames the bus could not buffer for that node
    assert counted(before, after) + lost == babbled, (counted(before, after), lost, babbled)
    # The host's heartbeat may have queued behind the backlog past the watchdog's timeout: a safe outcome when
    # the board then commands zero force and the host can re-arm it.
    if after.state == P.BoardState.TIMEOUT or after.faults & P.FaultBits.WATCHDOG_EXPIRED:
        h.wait_for(P.ForceReport, lambda r: r.force == (0.0, 0.0, 0.0), timeout=5.0, since=t0, what="(zero force)")
        h.handshake(timeout=10.0)
        armed.arm()
        h.wait_until(lambda: h.board_state() in (P.BoardState.READY, P.BoardState.IN_CONTACT), 10.0, "re-armed")
    else:
        assert after.state in (P.BoardState.READY, P.BoardState.IN_CONTACT), after
    assert running_patch(h, time.monotonic()) == armed.patch_msg.patch_id  # type: ignore[union-attr]
    assert_safe_forces(h, t0)
    assert_still_talks(armed)


def test_commands_in_the_wrong_state_are_refused_and_change_nothing(armed: Bench) -> None:
    h = armed.host
    t0 = time.monotonic()
    before = board_counters(h)
    # force_limit is written only without force (boot, idle, fault, timeout): armed, it is wrong_state.
    rep = h.write_register(P.Register.FORCE_LIMIT, 1.0)
    assert rep.status == P.RegisterStatus.WRONG_STATE, rep
    assert bits_f32(h.read_register(P.Register.FORCE_LIMIT).value) == pytest.approx(LIMIT_N)
    # Nothing latched: clear_fault is refused; a read-only register refuses a write.
    assert h.command(P.CommandOp.CLEAR_FAULT).status != P.CommandStatus.OK
    assert h.write_register(P.Register.UPTIME, 5).status != P.RegisterStatus.OK
    after = board_counters(h)
    assert counted(before, after) == 0   # refusals of valid frames are answers, not rx errors
    assert h.board_state() in (P.BoardState.READY, P.BoardState.IN_CONTACT)
    # Disarmed: a burst of ring updates for its patch neither arms it nor drives the motors.
    h.heartbeat_state = P.HostState.PAUSED
    assert h.command(P.CommandOp.DISARM).status == P.CommandStatus.OK
    send_all(h, P.encode(P.RingUpdate(patch_id=armed.patch_msg.patch_id, seq=2, first_node=0,  # type: ignore[union-attr]
                                      scale=2, nodes=[P.NodeDelta(d=(1, 1, 1))] * 4), "fd", 0) * 10)
    hb = board_counters(h)
    assert hb.state not in (P.BoardState.READY, P.BoardState.IN_CONTACT), hb
    quiet = armed.device_ticks(0.1)
    assert quiet and all(r.force == (0.0, 0.0, 0.0) for r in quiet[len(quiet) // 2:]), quiet[-1]
    assert_safe_forces(h, t0)
    assert_still_talks(armed)
