"""Protocol 2.0 additions: open register ids / command ops, the command messages, per-node home springs."""
from __future__ import annotations

import math

import pytest

from hapticsim import protocol as p


@pytest.mark.parametrize("profile", ["fd", "classic"])
@pytest.mark.parametrize("rid", [0x00, 0x10, 0x7E, 0xFF] + [int(r) for r in p.Register])
def test_every_register_id_decodes_and_the_reply_echoes_it(profile: str, rid: int) -> None:
    # The point of a plain u8: a board can answer "unknown" through the ordinary codec.
    (can_id, data), = p.encode(p.RegisterRead(reg=rid, seq=9), profile)
    back = p.decode_payload(can_id, data[:p.RegisterRead.MAX_SIZE])
    assert back.reg == rid and back.seq == 9
    status = p.RegisterStatus.OK if rid in p.REGISTERS else p.RegisterStatus.UNKNOWN_REGISTER
    (rid2, rdata), = p.encode(p.RegisterReply(reg=back.reg, seq=back.seq, status=status), profile)
    rep = p.decode_payload(rid2, rdata[:p.RegisterReply.MAX_SIZE])
    assert (rep.reg, rep.status) == (rid, status)


def test_known_register_ids_still_compare_with_the_enum() -> None:
    (can_id, data), = p.encode(p.RegisterWrite(reg=p.Register.FORCE_LIMIT, seq=1, value=3))
    back = p.decode_payload(can_id, data[:p.RegisterWrite.MAX_SIZE])
    assert back.reg == p.Register.FORCE_LIMIT and p.Register(back.reg).name == "FORCE_LIMIT"


@pytest.mark.parametrize("reg", [-1, 256, 1 << 20])
def test_register_id_outside_u8_is_a_clear_encode_error(reg: int) -> None:
    with pytest.raises(p.CodecError) as e:
        p.encode(p.RegisterRead(reg=reg, seq=0))
    assert e.value.kind == "bad_value" and "register_read" in str(e.value)


def test_command_op_zero_is_disarm() -> None:
    # A zeroed (default) command can only make the board safer.
    assert p.Command().op == 0 == p.CommandOp.DISARM


@pytest.mark.parametrize("profile", ["fd", "classic"])
@pytest.mark.parametrize("op", [int(o) for o in p.CommandOp] + [4, 0x55, 255])
def test_command_and_reply_round_trip_any_op(profile: str, op: int) -> None:
    r = p.Reassembler(profile)
    sent = [p.Command(op=op, seq=200, arg=0xFFFFFFFF),
            p.CommandReply(op=op, seq=200, status=p.CommandStatus.UNKNOWN_COMMAND, state=p.BoardState.TIMEOUT,
                           faults=p.FaultBits.WATCHDOG_EXPIRED, tick=0xFFFFFFFF)]
    for msg in sent:
        out = [r.feed(i, d, 0.0) for i, d in p.encode(msg, profile)]
        assert out[-1] == msg and all(o is None for o in out[:-1])


def test_command_reply_status_is_still_a_closed_enum() -> None:
    good, _ = p.encode_payload(p.CommandReply())
    with pytest.raises(p.CodecError) as e:
        p.decode_payload(p.CommandReply.ID, good[:2] + bytes([6]) + good[3:])
    assert e.value.kind == "bad_enum" and "command_reply.status" in str(e.value)


def test_full_patch_with_home_springs_fits_the_capacity() -> None:
    caps = p.CAPACITIES
    nodes = [p.PatchNode(pos=(0.001, 0.0, 0.0), home=(0.001, 0.0, 0.0), mass=0.5, home_k_s=1e5 + i,
                         home_k_d=0.5 * i) for i in range(caps["patch_nodes"])]
    springs = [p.PatchSpring(a=i % 32, b=(i + 1) % 64, k_s=100.0) for i in range(caps["patch_springs"])]
    faces = [p.PatchFace(n=(0, 1, 2))] * caps["patch_faces"]
    ring = [p.RingNode(node=i) for i in range(caps["patch_ring"])]
    msg = p.PatchDownload(features=p.FeatureBits.CUTTING | p.FeatureBits.FRICTION, cut_threshold=1.5, friction=0.25,
                          nodes=nodes, springs=springs, faces=faces, ring=ring)
    payload, _ = p.encode_payload(msg)
    # 28-byte nodes (pos, home, mass, home k_s, home k_d, host id), 7-byte faces (nodes, host id), 25 fixed bytes
    # (with the spring law's exponent and the return half-springs' scale, u16 each) + the optional fields (cut
    # threshold u16, cut hysteresis and give u8, friction u16).
    assert p.PatchNode.SIZE == 28 and p.PatchFace.SIZE == 7
    assert len(payload) == p.PatchDownload.MAX_SIZE == 28 * 32 + 12 * 128 + 7 * 64 + 7 * 32 + 25 + 6
    r = p.Reassembler("fd")
    frames = p.encode(msg, "fd")
    out = [r.feed(i, d, 0.0) for i, d in frames]
    assert out[-1] == msg and len(frames) == -(-(len(payload) + 4) // 61)  # 61 bytes a frame: length, crc16
    assert out[-1].nodes[31].home_k_s == 1e5 + 31


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_home_spring_is_refused(bad: float) -> None:
    msg = p.PatchDownload(nodes=[p.PatchNode(mass=0.002, home_k_d=bad)])
    with pytest.raises(p.CodecError) as e:
        p.encode(msg)
    assert e.value.kind == "non_finite" and "home_k_d" in str(e.value)
