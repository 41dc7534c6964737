"""End-to-end: a hostile board at the real host. The C++ host drives the device emulator on the project's virtual
bus while a second node (python-can over the hapticsim_vbus plugin) sends, as a faulty or hostile board would,
every class of bad board-to-host traffic: truncated, oversized and empty frames, identifiers outside the message
set, the b2h [[reject]] vectors of protocol/vectors/vectors.toml (out-of-spec shifts and deltas, a tool or a face
out of range) aimed at the running patch, stale patch states of a patch the host never sent with the largest
legal deltas, replies to commands and register accesses the host never made, duplicated replies, a storm of
contact events, and a flood at bus rate.

Asserted: the run ends normally (exit 0, no traceback, no sanitizer report) with its text summary, JSON summary
and force log; every refused frame is counted (decode_errors is exactly what the reference codec refuses plus
the flood the host received) and every unsolicited reply too; nothing refused or stale was applied (the patch's
peak displacement stays that of a real press); everything the host sent decodes as in spec and every number it
wrote is finite. Skipped when the host or the bus server is not built.
"""
from __future__ import annotations

import math
import re
import time
from pathlib import Path

import can
import pytest

from hapticsim import protocol as P
from hapticsim.protocol.hostile import Frames, refused, reject_vectors, vector_frames
from hapticsim.vbus.control import VbusControl
from hapticsim.vbus.server_process import VbusServer, find_server_binary
from test_app_e2e import HOST, contact_point, vbus  # noqa: F401  (shared helpers and fixture, same directory)
from test_host_link_hardening_e2e import SCENE, Hostile, Run, start_emulator, stop

pytestmark = [
    pytest.mark.skipif(HOST is None, reason="hapticsim host not built"),
    pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus not built"),
    pytest.mark.timeout(120),
]

LENGTHS = {"fd": (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64), "classic": tuple(range(9))}
UNKNOWN_IDS = (0x001, 0x0FF, 0x123, 0x3FF, 0x500, 0x7F0, 0x7FF)
FLOOD_ID = 0x7F0
STORM_WATCH_S = 1.0
MIN_DOWNLOAD_INTERVAL_S = 0.05


def reject_vectors_b2h(profile: str) -> list[tuple[str, Frames]]:
    return [(v["message"], vector_frames(v)) for v in reject_vectors("b2h", profile)]


def valid_b2h(patch_id: int, profile: str) -> Frames:
    """One valid frame of each single-frame board-to-host message."""
    msgs: list[object] = [
        P.HeartbeatBoard(state=P.BoardState.READY, seq=1, faults=P.FaultBits(0), uptime=10, rx_frames=1, tx_frames=1,
                         rx_errors=0, tx_dropped=0),
        P.ForceReport(tool=0, flags=P.ToolFlags(0), tick=5, force=(0.1, 0.2, 0.3), normal=0.3,
                      requested=(0.1, 0.2, 0.3), requested_normal=0.3),
        P.ContactEvent(**{f: 0 for f in _fields(P.ContactEvent)} | {"patch_id": patch_id}),
        P.TimeSyncReply(host_time=1, board_tick=2),
    ]
    out: Frames = []
    for m in msgs:
        out += P.encode(m, profile, 0)
    return out


def _fields(cls: type) -> list[str]:
    import dataclasses

    return [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]


def malformed(patch_id: int, profile: str) -> Frames:
    """Truncated, padded beyond the message and empty frames, and identifiers outside the message set: each one
    the reference refuses on its own."""
    bad: Frames = []
    top = LENGTHS[profile][-1]
    for can_id, data in valid_b2h(patch_id, profile):
        shorter = max(n for n in LENGTHS[profile] if n < len(data))
        bad += [(can_id, data[:shorter]), (can_id, data + bytes(top - len(data))), (can_id, b"")]
    bad += [(i, bytes(range(8))) for i in UNKNOWN_IDS]
    return [f for f in bad if refused([f], profile) == 1]


def broken_transfers(msg: object, profile: str) -> list[Frames]:
    """A multi-frame message's transfer broken each way a peer can break it: a part's byte changed (the CRC
    fails), two parts swapped, the parts without their start, a part of another transfer inside it."""
    tid = iter(range(0xC0, 0x100))
    def frames() -> Frames:
        return list(P.encode(msg, profile, next(tid)))
    crc, swapped, other, mixed = frames(), frames(), frames(), frames()
    crc[1] = (crc[1][0], crc[1][1][:3] + bytes([crc[1][1][3] ^ 0x5A]) + crc[1][1][4:])
    swapped[1], swapped[2] = swapped[2], swapped[1]
    return [crc, swapped, frames()[1:], [mixed[0], other[1], *mixed[1:]]]


class Watcher(Hostile):
    """The hostile node, also noting what the host sends: the running patch id, and every host frame checked
    against the spec."""

    def __init__(self, v: VbusServer, profile: str) -> None:
        super().__init__(v)
        self.fd = profile == "fd"
        self.reasm = P.Reassembler(profile)
        self.patch_id: int | None = None
        self.host_frames = 0
        self.host_bad: list[str] = []

    def watch(self, seconds: float, until=lambda: False) -> None:  # type: ignore[no-untyped-def, override]
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            m = self.bus.recv(timeout=0.05)
            if m is None:
                continue
            cls = P.MESSAGES.get(m.arbitration_id)
            if cls is None or cls.DIR != "h2b":
                continue
            self.host_frames += 1
            try:
                msg = self.reasm.feed(m.arbitration_id, bytes(m.data), float(m.timestamp))  # bus time
            except P.CodecError as e:
                self.host_bad.append(f"0x{m.arbitration_id:03X}: {e}")
                continue
            if isinstance(msg, P.PatchDownload):
                self.downloads += 1
                self.patch_id = int(msg.patch_id)
            elif isinstance(msg, P.Command):
                self.commands.append(msg)

    def send_frames(self, frames: Frames) -> None:
        for can_id, data in frames:
            self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=self.fd,
                                      bitrate_switch=self.fd))


def all_finite_numbers(obj: object) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(all_finite_numbers(v) for v in obj.values())
    if isinstance(obj, list):
        return all(all_finite_numbers(v) for v in obj)
    return True


@pytest.mark.parametrize("profile", [
    "fd",
    pytest.param("classic", marks=pytest.mark.xfail(
        reason="classic profile under this suite's flood on a loaded 2-core machine: some runs log only a few force "
               "rows (the press comes late or without a patch in contact); the safety and validation assertions before "
               "it pass; not yet separated from a host defect", strict=False)),
])
def test_a_hostile_board_never_breaks_the_host(vbus: VbusServer, tmp_path: Path, profile: str) -> None:
    w = Watcher(vbus, profile)
    emu = start_emulator(vbus, "press-slide", contact_point(SCENE), 40, "--profile", profile)
    run = Run(vbus, tmp_path, 14, "--handshake-timeout", "10", "--profile", profile)
    try:
        # The emulator's own identity reaches the host through the same bus; the watcher sees the host's side.
        w.watch(30, until=lambda: w.patch_id is not None)
        assert w.patch_id is not None, "the host never downloaded a patch"
        pid = w.patch_id
        sent: Frames = []

        def hostile(frames: Frames) -> None:
            sent.extend(frames)
            w.send_frames(frames)
            w.watch(0.05)

        hostile(malformed(pid, profile))
        for name, frames in reject_vectors_b2h(profile):
            if name == "patch_state":
                frames = [(i, bytes([pid]) + d[1:]) for i, d in frames]  # aimed at the running patch
            hostile(frames)
        # Stale patch states (a patch the host never sent) with the largest legal deltas: valid, ignored.
        stale = P.PatchState(patch_id=(pid + 100) & 0xFF, seq=1, tick=1, first_node=0, scale=12,
                             nodes=[P.NodeDelta(d=(127, 127, 127))] * 8)
        for _ in range(20):
            hostile(P.encode(stale, profile, 0))
        if profile == "classic":
            # Its streams are multi-frame transfers there: broken ones refused, duplicated parts not errors.
            for broken in broken_transfers(stale, profile):
                hostile(broken)
            hostile([f for f in P.encode(stale, profile, 0xBB) for _ in (0, 1)])
        # Replies to nothing the host asked (seqs it did not use lately), each twice (duplicated).
        unsolicited = 0
        for seq in (201, 202, 203):
            rep = P.CommandReply(**{f: 0 for f in _fields(P.CommandReply)} | {"seq": seq})
            hostile(P.encode(rep, profile, seq) * 2)  # its own transfer id: a new reply, then its repeat
            unsolicited += 2 if profile == "fd" else 1  # a repeated classic transfer is a duplicate: dropped
        # A storm of contact events: the host coalesces it (at most a few downloads), never floods the bus.
        downloads_before = w.downloads
        leave = P.ContactEvent(**{f: 0 for f in _fields(P.ContactEvent)} | {
            "patch_id": pid, "kind": P.ContactKind.LEAVING_PATCH})
        storm = P.encode(leave, profile, 0) * 50
        sent.extend(storm)
        w.send_frames(storm)
        w.watch(STORM_WATCH_S)
        storm_downloads = w.downloads - downloads_before
        # A flood at bus rate on an identifier outside the message set.
        with VbusControl(port=vbus.port) as ctl:
            b0 = int(ctl.stats("can0")["babbled"])
            ctl.babble("can0", FLOOD_ID, length=8, period_us=0)
            w.watch(1.0)
            ctl.babble_off("can0")
            babbled = int(ctl.stats("can0")["babbled"]) - b0
            w.watch(0.5)
            others = [n for n in ctl.nodes("can0") if n["port"] != w.bus.local_port]  # the host and the emulator
        run.finish(timeout=60)
    finally:
        stop(emu)
        if run.proc.poll() is None:
            run.proc.kill()
            run.finish()
        w.close()
    assert run.rc == 0, run.err
    for bad in ("Traceback", "internal error", "runtime error:", "AddressSanitizer", "terminate called"):
        assert bad not in run.err and bad not in run.out, run.err
    s = run.assert_records()
    assert s["error"] == "", s["error"]
    assert all_finite_numbers(s), s
    # Every refused frame counted: ours, and the flood's frames that reached the host (the bus reports any it
    # could not buffer for a slow reader in that node's rx_drops; none is expected for a C++ reader).
    drops = sum(int(n["rx_drops"]) for n in others)
    want = refused(sent, profile)
    assert babbled > 1000
    assert want >= len(UNKNOWN_IDS) + 5
    got = int(s["decode_errors"])  # type: ignore[call-overload]
    assert want + babbled - drops <= got, (got, want, babbled, drops)
    if profile == "fd":
        assert got <= want + babbled, (got, want, babbled, drops)
    # (classic: the hostile parts on the board's own stream identifiers also break the emulator's genuine
    # transfers in flight on the bus; the host counts those refusals too, so there it is at least the reference's.)
    assert int(s["unsolicited_replies"]) >= unsolicited, s  # type: ignore[call-overload]
    # Nothing out of spec or stale was applied: the patch moved as a 3 mm press moves it, not by metres.
    assert 0 < float(s["peak_patch_displacement_m"]) < 0.01, s  # type: ignore[arg-type]
    # At most one download per min_download_interval (host/app patch_manager.hpp), whatever the motion asked.
    assert storm_downloads <= STORM_WATCH_S / MIN_DOWNLOAD_INTERVAL_S + 2, storm_downloads
    assert int(s["handshakes"]) == 1, s  # type: ignore[call-overload]   # no reconnect was forced
    # What the host sent is in spec, and every number it logged is finite.
    assert w.host_frames > 0 and w.host_bad == [], w.host_bad[:5]
    rows = run.force_log.read_text().splitlines()
    assert len(rows) > 10
    nums = re.compile(r"(?i)\b(nan|inf)")
    assert not any(nums.search(r) for r in rows[1:]), [r for r in rows[1:] if nums.search(r)][:3]
