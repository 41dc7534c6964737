#!/usr/bin/env python3
"""Writes protocol/vectors/vectors.toml: messages, their fields and their frames as hex, for both codecs' tests.

The fields stored are the decoded (quantised) values, so encoding them gives the frames exactly and decoding the
frames gives them back: the C++ test decodes the frames and compares the fields, and re-encodes and compares
the bytes; the Python test does both directions. Any change of the bytes on the wire shows up as a diff here.

The `[[reject]]` tables are well-framed messages (length, padding and CRC right) with one field outside its spec
`valid` rule: both codecs must reassemble their frames and refuse the payload with the table's `error`.

    python protocol/vectors/make_vectors.py            # rewrite
    python protocol/vectors/make_vectors.py --check    # exit 1 if the committed file differs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hapticsim import protocol as p
from hapticsim.protocol import node_stream
from hapticsim.protocol.flat import flatten
from hapticsim.protocol.wire import fd_round_up

OUT = Path(__file__).resolve().parent / "vectors.toml"


def _f32_bits(x: float) -> int:
    import struct

    return int(struct.unpack("<I", struct.pack("<f", x))[0])


def _patch(cutting: bool) -> p.PatchDownload:
    nodes = [p.PatchNode(pos=(0.001 * i, -0.0005 * i, 0.0002), home=(0.001 * i, -0.0005 * i, 0.0), mass=0.002 + 0.0001 * i,
                         home_k_s=40.0 + 2.5 * i, home_k_d=0.01 * i, id=70000 + 3 * i)
             for i in range(4)]
    springs = [p.PatchSpring(a=a, b=b, k_s=150.0 + 10 * a, k_d=0.05, rest=0.00125) for a, b in ((0, 1), (1, 2), (2, 0), (2, 3), (3, 4))]
    faces = [p.PatchFace(n=(0, 1, 2), id=123456), p.PatchFace(n=(2, 1, 3), id=5)]
    ring = [p.RingNode(node=17, pos=(0.004, 0.0, 0.0)), p.RingNode(node=18, pos=(0.0, 0.004, -0.0001))]
    feats = p.FeatureBits.PUSH_FACE | (p.FeatureBits.CUTTING | p.FeatureBits.FRICTION if cutting else 0)
    return p.PatchDownload(patch_id=42, features=p.FeatureBits(feats), material=p.MaterialFlags.CUTTABLE if cutting else p.MaterialFlags(0),
                           origin=(0.05, -0.02, 0.11), contact_face=1, cut_threshold=2.75, cut_hysteresis=20, cut_give=50, friction=0.35,
                           nodes=nodes, springs=springs, faces=faces, ring=ring)


def cases() -> list[tuple[str, str, int, Any]]:
    disp19 = [(0.0001 * i, -0.00005 * i, 0.00002 * (i % 5)) for i in range(19)]
    disp13 = [(0.003, -0.002 * (i % 3), 0.0001 * i) for i in range(13)]
    disp8 = [(0.0, 0.0, -0.0004 * i) for i in range(8)]
    s19, n19 = node_stream.pack(disp19)
    s13, n13 = node_stream.pack(disp13)
    s8, n8 = node_stream.pack(disp8)
    return [
        ("fault_watchdog", "fd", 0, p.Fault(faults=p.FaultBits.WATCHDOG_EXPIRED | p.FaultBits.FORCE_LIMIT,
                                            raised=p.FaultBits.WATCHDOG_EXPIRED, state=p.BoardState.TIMEOUT, detail=255, tick=4321)),
        ("heartbeat_board_ready", "fd", 0, p.HeartbeatBoard(state=p.BoardState.READY, seq=17, uptime=123456, rx_frames=1000,
                                                            tx_frames=65535, rx_errors=3, tx_dropped=1)),
        ("heartbeat_board_classic", "classic", 4, p.HeartbeatBoard(state=p.BoardState.IN_CONTACT, seq=200, uptime=7)),
        ("heartbeat_host_running", "fd", 0, p.HeartbeatHost(state=p.HostState.RUNNING, seq=3, uptime=99)),
        ("force_report_contact", "fd", 0, p.ForceReport(tool=0, flags=p.ToolFlags.IN_CONTACT, tick=1234,
                                                        force=(1.25, -0.5, 3.0), normal=3.125,
                                                        requested=(1.25, -0.5, 3.0), requested_normal=3.125)),
        # Clamped at 2 N by the force limit: the commanded force beside the technique's request.
        ("force_report_clamped", "fd", 0, p.ForceReport(tool=0, flags=p.ToolFlags.IN_CONTACT, tick=4000,
                                                        force=(0.0, 0.0, 2.0), normal=2.0,
                                                        requested=(0.0, 0.0, 6.4), requested_normal=6.4)),
        ("force_report_saturated", "fd", 0, p.ForceReport(tool=1, flags=p.ToolFlags.IN_CONTACT, tick=9,
                                                          force=(40.0, 0.0, -0.001), normal=-50.0,
                                                          requested=(0.0, 60.0, 0.0), requested_normal=-40.0)),
        ("force_report_timeout_classic", "classic", 5, p.ForceReport(tool=0, flags=p.ToolFlags.IN_CONTACT, tick=77,
                                                                     requested=(0.1, 0.0, 6.4), requested_normal=6.4)),
        ("tool_state_free", "fd", 0, p.ToolState(tool=0, flags=p.ToolFlags.BUTTON_0, tick=987654,
                                                 point=(0.01234, -0.0567, 0.1), axis=(0.0, 0.6, -0.8), jaw=0.35)),
        ("tool_state_classic", "classic", 7, p.ToolState(tool=1, tick=2, point=(-0.2, 0.0, 0.3), axis=(1.0, 0.0, 0.0))),
        ("patch_state_19", "fd", 0, p.PatchState(patch_id=42, seq=9, tick=65000, first_node=0, scale=s19, nodes=n19)),
        ("patch_state_13_padded", "fd", 0, p.PatchState(patch_id=42, seq=9, tick=65000, first_node=19, scale=s13, nodes=n13)),
        ("patch_state_classic_8", "classic", 1, p.PatchState(patch_id=5, seq=250, tick=3, first_node=8, scale=s8, nodes=n8)),
        ("ring_update", "fd", 0, p.RingUpdate(patch_id=42, seq=1, first_node=0, scale=s8, nodes=n8)),
        ("contact_face_changed", "fd", 0, p.ContactEvent(kind=p.ContactKind.FACE_CHANGED, tool=0, patch_id=42, face=3, tick=100000)),
        ("contact_leaving_patch", "fd", 0, p.ContactEvent(kind=p.ContactKind.LEAVING_PATCH, patch_id=42, face=255, tick=100500)),
        ("cut_face_transition", "fd", 0, p.CutEvent(kind=p.CutKind.FACE_TRANSITION, tool=0, patch_id=42, face=5,
                                                    flags=p.ToolFlags.CUTTING, tick=77, point=(0.0021, -0.0013, 0.0), force=2.9)),
        ("time_sync_request", "fd", 0, p.TimeSyncRequest(host_time=1_700_000_000_123_456)),
        ("time_sync_reply_classic", "classic", 2, p.TimeSyncReply(host_time=1_700_000_000_123_456, board_tick=5_000_000)),
        ("patch_plain", "fd", 11, _patch(False)),
        ("patch_cutting", "fd", 12, _patch(True)),
        ("patch_cutting_classic", "classic", 13, _patch(True)),
        ("register_write_force_limit", "fd", 0, p.RegisterWrite(reg=p.Register.FORCE_LIMIT, seq=4, value=_f32_bits(6.5))),
        ("register_read_technique", "fd", 0, p.RegisterRead(reg=p.Register.TECHNIQUE, seq=5)),
        ("register_reply_out_of_range", "fd", 0, p.RegisterReply(reg=p.Register.WATCHDOG_TIMEOUT, seq=6,
                                                                 status=p.RegisterStatus.OUT_OF_RANGE, value=200)),
        # Register ids are plain u8: an id outside the table decodes, and the reply echoes it.
        ("register_read_unknown_id", "fd", 0, p.RegisterRead(reg=0x7E, seq=8)),
        ("register_reply_unknown_register", "fd", 0, p.RegisterReply(reg=0x7E, seq=8,
                                                                     status=p.RegisterStatus.UNKNOWN_REGISTER, value=0)),
        ("command_arm", "fd", 0, p.Command(op=p.CommandOp.ARM, seq=1)),
        ("command_step_classic", "classic", 0, p.Command(op=p.CommandOp.STEP, seq=2, arg=250)),
        ("command_unknown_op", "fd", 0, p.Command(op=0x55, seq=3)),
        ("command_reply_step", "fd", 0, p.CommandReply(op=p.CommandOp.STEP, seq=2, status=p.CommandStatus.OK,
                                                       state=p.BoardState.IN_CONTACT, tick=1_000_250)),
        ("command_reply_arm_latched_classic", "classic", 9, p.CommandReply(
            op=p.CommandOp.ARM, seq=4, status=p.CommandStatus.FAULTS_LATCHED, state=p.BoardState.FAULT,
            faults=p.FaultBits.FORCE_LIMIT | p.FaultBits.WATCHDOG_EXPIRED, tick=77)),
        ("identity_request", "fd", 0, p.IdentityRequest(version_major=2, version_minor=0)),
        ("identity", "fd", 0, p.Identity(version_major=2, version_minor=0,
                                         features=p.FeatureBits.STICKY_NODE | p.FeatureBits.PUSH_FACE | p.FeatureBits.CUTTING,
                                         max_nodes=32, max_springs=128, max_faces=64, max_ring=32, loop_rate=10000,
                                         firmware_version=0x0102, serial=0xC0FFEE)),
    ]


def _frames_of(cls: type, payload: bytes, profile: str, tid: int) -> list[tuple[int, bytes]]:
    """The frames a payload travels in, framed exactly as the encoder frames a message of `cls`."""
    if p.is_multi_frame(cls, profile):
        return p.segment(cls.ID, payload, tid, profile)
    size = fd_round_up(len(payload)) if profile == "fd" else len(payload)
    return [(cls.ID, payload + bytes(size - len(payload)))]


def reject_cases() -> list[tuple[str, str, int, Any, dict[int, int]]]:
    """(name, profile, transfer id, a valid message, {payload offset: byte written over it})."""
    s8, n8 = node_stream.pack([(0.0, 0.0, -0.0004 * i) for i in range(8)])
    ring = p.RingUpdate(patch_id=42, seq=1, first_node=0, scale=s8, nodes=n8)
    state = p.PatchState(patch_id=42, seq=9, tick=65000, first_node=0, scale=s8, nodes=n8)
    # ring_update: patch_id, seq, first_node, scale, count, nodes; patch_state: patch_id, seq, tick u16, first_node,
    # scale, count, nodes. Node k's delta c sits at 5 + 3k + c (ring_update) and 7 + 3k + c (patch_state).
    return [
        ("ring_update_shift_13", "fd", 0, ring, {3: 13}),
        ("ring_update_shift_15_saturated", "fd", 0, ring, {3: 0x8F}),
        ("ring_update_reserved_scale_bit", "fd", 0, ring, {3: 0x12}),
        ("ring_update_delta_minus_128", "fd", 0, ring, {5 + 3 * 2 + 1: 0x80}),
        ("ring_update_beyond_ring", "fd", 0, ring, {2: 25}),
        ("ring_update_shift_14_classic", "classic", 3, ring, {3: 14}),
        ("patch_state_shift_13", "fd", 0, state, {5: 13}),
        ("patch_state_delta_minus_128", "fd", 0, state, {7 + 3 * 7 + 2: 0x80}),
        ("patch_state_beyond_patch", "classic", 1, state, {4: 30}),
        ("force_report_tool_2", "fd", 0, p.ForceReport(tool=0, tick=1, force=(0.0, 0.0, 1.0), normal=1.0), {0: 2}),
        ("contact_event_face_64", "fd", 0, p.ContactEvent(kind=p.ContactKind.FACE_CHANGED, patch_id=42, face=3, tick=1),
         {3: 64}),
        # patch_id, features u16, material, origin 3 x f32, contact_face: its CRC matches, its content does not.
        ("patch_download_contact_face_64", "fd", 14, _patch(False), {16: 64}),
    ]


def _toml_value(v: Any) -> str:
    if isinstance(v, float):
        r = repr(v)
        return r if ("." in r or "e" in r) else r + ".0"
    return str(int(v))


def render() -> str:
    out = ["# GENERATED by protocol/vectors/make_vectors.py with the Python codec; checked by protocol/tests/test_vectors.cpp",
           "# and tools/tests/test_protocol_vectors.py. frames: \"ID#HEX\" (11-bit id in hex, data bytes in hex).", ""]
    for name, profile, tid, msg in cases():
        frames = p.encode(msg, profile, tid)
        decoded = None
        r = p.Reassembler(profile)
        for can_id, data in frames:
            decoded = r.feed(can_id, data, 0.0)
        assert decoded is not None, name
        fields = flatten(decoded)
        out.append("[[vector]]")
        out.append(f'name = "{name}"')
        out.append(f'message = "{type(msg).NAME}"')
        out.append(f'profile = "{profile}"')
        out.append(f"transfer_id = {tid}")
        out.append("frames = [")
        for can_id, data in frames:
            out.append(f'  "{can_id:03X}#{data.hex().upper()}",')
        out.append("]")
        out.append("[vector.fields]")
        for k, v in fields.items():
            out.append(f'"{k}" = {_toml_value(v)}')
        out.append("")
    for name, profile, tid, msg, edits in reject_cases():
        payload = bytearray(p.encode_payload(msg)[0])
        for offset, byte in edits.items():
            payload[offset] = byte
        frames = _frames_of(type(msg), bytes(payload), profile, tid)
        r = p.Reassembler(profile)
        try:
            for can_id, data in frames:
                r.feed(can_id, data, 0.0)
        except p.CodecError as e:
            error, where = e.kind, e.where
        else:
            raise AssertionError(f"reject vector {name}: the codec accepted it")
        out.append("[[reject]]")
        out.append(f'name = "{name}"')
        out.append(f'message = "{type(msg).NAME}"')
        out.append(f'profile = "{profile}"')
        out.append(f"transfer_id = {tid}")
        out.append(f'error = "{error}"')
        out.append(f'field = "{where}"')
        out.append("frames = [")
        for can_id, data in frames:
            out.append(f'  "{can_id:03X}#{data.hex().upper()}",')
        out.append("]")
        out.append("")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare with the committed file instead of writing it")
    args = ap.parse_args()
    text = render()
    if args.check:
        if not OUT.exists() or OUT.read_text(encoding="utf-8") != text:
            print(f"{OUT.name} is stale: run protocol/vectors/make_vectors.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
