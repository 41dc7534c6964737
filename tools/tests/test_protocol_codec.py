"""Python codec: property round trips of every message (hypothesis), saturation, optional fields, and garbage in
-> only CodecError out."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hapticsim import protocol as p
from hapticsim.protocol.codec import decode_payload_checked, encode_payload_checked
from hapticsim.protocol.flat import flatten, unflatten
from hapticsim.protocol.testing import ALL_MESSAGES, message_of


def _approx_equal(a: Any, b: Any) -> bool:
    fa, fb = flatten(a), flatten(b)
    if fa.keys() != fb.keys():
        return False
    for k in fa:
        x, y = fa[k], fb[k]
        if isinstance(x, float) or isinstance(y, float):
            if not math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-12):
                return False
        elif x != y:
            return False
    return True


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.NAME)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_round_trip_every_message_both_profiles(cls: type, data: st.DataObject) -> None:
    msg = data.draw(message_of(cls))
    payload, sat = p.encode_payload(msg)
    assert not sat
    # The compiled fast path and the field-by-field reference path agree byte for byte and value for value.
    assert encode_payload_checked(msg) == (payload, False)
    assert _approx_equal(decode_payload_checked(cls.ID, payload), p.decode_payload(cls.ID, payload))
    assert cls.MIN_SIZE <= len(payload) <= cls.MAX_SIZE
    assert _approx_equal(p.decode_payload(cls.ID, payload), msg)
    for profile in ("fd", "classic"):
        tid = data.draw(st.integers(0, 255))
        frames = p.encode(msg, profile, tid)
        r = p.Reassembler(profile)
        out = [r.feed(i, d, 0.0) for i, d in frames]
        assert all(o is None for o in out[:-1])
        assert _approx_equal(out[-1], msg)
        # Canonical: re-encoding the decoded message gives the same frames.
        assert p.encode(out[-1], profile, tid) == frames


@settings(max_examples=400, deadline=None)
@given(can_id=st.sampled_from(sorted(p.MESSAGES) + [0x7FF, 0x123]), data=st.binary(max_size=80))
def test_garbage_payload_raises_only_codec_error(can_id: int, data: bytes) -> None:
    try:
        p.decode_payload(can_id, data)
    except p.CodecError as e:
        assert e.kind
        assert str(e)


@settings(max_examples=400, deadline=None)
@given(frames=st.lists(st.tuples(st.sampled_from(sorted(p.MESSAGES)), st.binary(max_size=64)), max_size=30),
       profile=st.sampled_from(["fd", "classic"]))
def test_garbage_frames_into_reassembler_raise_only_codec_error(frames: list[tuple[int, bytes]], profile: str) -> None:
    r = p.Reassembler(profile)
    for t, (can_id, data) in enumerate(frames):
        try:
            r.feed(can_id, data, t * 0.001)
        except p.CodecError:
            pass


def test_saturation_clamps_and_sets_flag() -> None:
    frames = p.encode(p.ToolState(point=(1.0, -0.01, 0.0), axis=(0.0, 0.0, 1.0)))
    back = p.decode_frame(*frames[0])
    assert back.flags & p.ToolFlags.SATURATED
    assert back.point[0] == pytest.approx(0.32767)
    assert back.axis[2] == pytest.approx(1.0, abs=1e-9)
    ok = p.decode_frame(*p.encode(p.ToolState(point=(0.1, 0.0, 0.0), axis=(0.0, 0.0, 1.0)))[0])
    assert not ok.flags & p.ToolFlags.SATURATED
    nan = p.decode_frame(*p.encode(p.ForceReport(force=(math.nan, 0.0, 100.0)))[0])
    assert nan.force[0] == 0.0 and nan.force[2] == pytest.approx(32.767)
    assert nan.flags & p.ToolFlags.SATURATED


def test_patch_without_cutting_carries_no_cut_fields() -> None:
    plain, _ = p.encode_payload(p.PatchDownload(cut_threshold=2.5, friction=0.3))
    cut, _ = p.encode_payload(p.PatchDownload(features=p.FeatureBits.CUTTING, cut_threshold=2.5))
    both, _ = p.encode_payload(p.PatchDownload(features=p.FeatureBits.CUTTING | p.FeatureBits.FRICTION))
    assert len(cut) == len(plain) + 4 and len(both) == len(plain) + 6  # threshold, hysteresis, give; friction
    back = p.decode_payload(p.PatchDownload.ID, cut)
    assert back.cut_threshold == pytest.approx(2.5)
    assert back.friction == 0.0
    assert "cut_threshold" not in flatten(p.decode_payload(p.PatchDownload.ID, plain))


@pytest.mark.parametrize("msg,kind", [
    (p.HeartbeatBoard(faults=p.FaultBits(1 << 15)), "bad_flags"),
    (p.PatchState(nodes=[p.NodeDelta()] * 20), "bad_count"),
    (p.PatchDownload(origin=(0.0, math.inf, 0.0)), "non_finite"),
    (p.ToolState(point=(0.0, 0.0)), "bad_value"),  # type: ignore[arg-type]
    (p.RegisterWrite(value=1 << 32), "bad_value"),
    (p.ContactEvent(kind=9), "bad_enum"),  # type: ignore[arg-type]
])
def test_bad_values_are_clear_errors(msg: Any, kind: str) -> None:
    with pytest.raises(p.CodecError) as e:
        p.encode(msg)
    assert e.value.kind == kind
    assert type(msg).NAME in str(e.value)


def test_decode_errors_name_the_field() -> None:
    good, _ = p.encode_payload(p.HeartbeatBoard(state=p.BoardState.READY))
    with pytest.raises(p.CodecError, match=r"heartbeat_board\.state") as e:
        p.decode_payload(p.HeartbeatBoard.ID, bytes([99]) + good[1:])
    assert e.value.kind == "bad_enum"
    with pytest.raises(p.CodecError, match=r"heartbeat_board\.uptime"):
        p.decode_payload(p.HeartbeatBoard.ID, good[:6])
    with pytest.raises(p.CodecError) as e2:
        p.decode_payload(p.HeartbeatBoard.ID, good + b"\x01")
    assert e2.value.kind == "bad_length"
    with pytest.raises(p.CodecError) as e3:
        p.decode_payload(0x7FF, good)
    assert e3.value.kind == "unknown_id"


def test_flat_round_trip_and_unknown_field() -> None:
    msg = p.CutEvent(kind=p.CutKind.CUT_START, face=4, point=(0.001, 0.002, 0.003), force=1.5)
    assert unflatten(p.CutEvent, flatten(msg)) == msg
    with pytest.raises(p.CodecError, match="unknown fields"):
        unflatten(p.CutEvent, {"bogus": 1})


def test_registers_and_enums_match_the_spec_rules() -> None:
    for rid, (name, typ, _unit, lo, hi, default, _rw) in p.REGISTERS.items():
        assert p.Register(rid).name == name.upper()
        assert typ in ("u32", "f32")
        assert lo <= default <= hi
    assert [s.name for s in p.BoardState] == ["BOOT", "IDLE", "READY", "IN_CONTACT", "FAULT", "TIMEOUT"]
    assert {t.name for t in p.Technique} == {"STICKY_NODE", "SHRINK_FACE", "PUSH_FACE"}
