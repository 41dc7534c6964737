"""Every decoder validates every field against the spec's `valid` rules and index spans: out-of-spec values are
rejected with out_of_range on decode and on encode, by the fast path and by the checked path alike."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from hapticsim import protocol as P
from hapticsim.protocol import _spec, codec, node_stream
from hapticsim.protocol.testing import message_of

# ring_update bytes: patch_id, seq, first_node, scale, count, then 3 int8 per node. patch_state has a u16 tick
# after seq: first_node at 4, scale at 5, nodes from 7.
RING_CASES = [("shift 13", 3, 13), ("shift 14", 3, 14), ("shift 15", 3, 15), ("saturated shift 13", 3, 0x8D),
              ("reserved bit 4", 3, 0x10), ("reserved bit 6", 3, 0x40), ("-128 delta x", 5, 0x80),
              ("-128 delta z of node 1", 10, 0x80),
              ("beyond the ring capacity", 2, _spec.CAPACITIES["patch_ring"] - 1)]

ALL_NODES = _spec.CAPACITIES["patch_nodes"] + _spec.CAPACITIES["patch_ring"]  # the first index beyond every node


def _ring() -> bytes:
    scale, nodes = node_stream.pack([(0.0, 0.0, -0.001), (0.0005, 0.0, 0.0)])
    return P.encode_payload(P.RingUpdate(patch_id=1, first_node=0, scale=scale, nodes=nodes))[0]


@pytest.mark.parametrize("name,at,value", RING_CASES, ids=[c[0] for c in RING_CASES])
def test_out_of_spec_ring_update_is_rejected(name: str, at: int, value: int) -> None:
    bad = bytearray(_ring())
    bad[at] = value
    for decode in (P.decode_payload, codec.decode_payload_checked):
        with pytest.raises(P.CodecError) as e:
            decode(P.RingUpdate.ID, bytes(bad))
        assert e.value.kind == "out_of_range", name


@pytest.mark.parametrize("at,value", [(5, 13), (5, 0x20), (8, 0x80), (4, _spec.CAPACITIES["patch_nodes"] - 1)])
def test_out_of_spec_patch_state_is_rejected(at: int, value: int) -> None:
    scale, nodes = node_stream.pack([(0.001, 0.0, 0.0), (0.0, 0.002, 0.0)])
    good = P.encode_payload(P.PatchState(patch_id=2, seq=1, tick=5, first_node=0, scale=scale, nodes=nodes))[0]
    assert P.decode_payload(P.PatchState.ID, good).scale == scale
    bad = bytearray(good)
    bad[at] = value
    with pytest.raises(P.CodecError) as e:
        P.decode_payload(P.PatchState.ID, bytes(bad))
    assert e.value.kind == "out_of_range"


def test_the_edges_of_the_rules_decode() -> None:
    for scale in (0, 12, 0x80, 0x8C):
        bad = bytearray(_ring())
        bad[3] = scale
        assert P.decode_payload(P.RingUpdate.ID, bytes(bad)).scale == scale
    last = bytearray(_ring())
    last[2] = _spec.CAPACITIES["patch_ring"] - 2  # two entries ending on the last ring index
    assert P.decode_payload(P.RingUpdate.ID, bytes(last)).first_node == _spec.CAPACITIES["patch_ring"] - 2
    assert P.decode_payload(P.ContactEvent.ID, P.encode_payload(P.ContactEvent(face=255))[0]).face == 255


@pytest.mark.parametrize("msg", [
    P.RingUpdate(scale=13),
    P.RingUpdate(scale=0x10),
    P.RingUpdate(nodes=[_spec.NodeDelta(d=(0, -128, 0))]),
    P.PatchState(first_node=_spec.CAPACITIES["patch_nodes"], nodes=[_spec.NodeDelta()]),
    P.ToolState(tool=2),
    P.ForceReport(tool=7),
    P.ContactEvent(face=_spec.CAPACITIES["patch_faces"]),
    P.PatchDownload(contact_face=_spec.CAPACITIES["patch_faces"]),
    P.PatchDownload(faces=[_spec.PatchFace(n=(0, 1, ALL_NODES))]),
    P.PatchDownload(springs=[_spec.PatchSpring(a=0, b=ALL_NODES)]),
], ids=lambda m: type(m).__name__)
def test_the_encoder_refuses_out_of_spec_values(msg: object) -> None:
    for encode in (P.encode_payload, codec.encode_payload_checked):
        with pytest.raises(P.CodecError) as e:
            encode(msg)
        assert e.value.kind == "out_of_range"


def test_the_node_stream_encoder_never_produces_an_out_of_spec_slice() -> None:
    huge = [(1.0e3, -1.0e3, float("nan")), (-0.3, 0.3, 0.0)]
    scale, nodes = node_stream.pack(huge)
    assert scale & 0x0F <= node_stream.MAX_SHIFT and scale & 0x70 == 0
    assert all(c != -128 for n in nodes for c in n.d)
    P.decode_payload(P.RingUpdate.ID, P.encode_payload(P.RingUpdate(scale=scale, nodes=nodes))[0])


@settings(max_examples=200, deadline=None)
@given(message_of(P.RingUpdate))
def test_every_valid_ring_update_round_trips(msg: P.RingUpdate) -> None:
    assert P.decode_payload(P.RingUpdate.ID, P.encode_payload(msg)[0]) == msg
