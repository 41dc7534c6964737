"""Python framing and reassembly under bus faults (same contract as protocol/include/protocol/reassembler.hpp)."""

from __future__ import annotations

import random

import pytest

from hapticsim import protocol as p
from hapticsim.protocol import node_stream
from hapticsim.protocol.crc import crc16


def _patch(n_nodes: int = 20, n_springs: int = 40, seed: int = 1) -> p.PatchDownload:
    rng = random.Random(seed)
    nodes = [p.PatchNode(pos=(rng.randint(-3000, 3000) * 1e-5, 0.0, 0.0), home=(0.0, 0.0, rng.randint(0, 99) * 1e-5),
                         mass=0.001) for _ in range(n_nodes)]
    springs = [p.PatchSpring(a=i % n_nodes, b=(i + 1) % n_nodes, k_s=float(rng.randint(1, 1000)), k_d=0.5, rest=0.001)
               for i in range(n_springs)]
    return p.PatchDownload(patch_id=seed & 0xFF, nodes=nodes, springs=springs, faces=[p.PatchFace(n=(0, 1, 2))])


def test_crc_check_value() -> None:
    assert crc16(b"123456789") == 0x29B1


def test_multi_frame_layout_classic() -> None:
    frames = p.encode(p.ToolState(), "classic", 42)
    assert len(frames) == 5
    for i, (can_id, data) in enumerate(frames):
        assert can_id == p.ToolState.ID
        assert data[0] == 42 and data[1] | data[2] << 8 == i
        assert len(data) == (8 if i < 4 else 7)
    assert frames[0][1][3:5] == (20).to_bytes(2, "little")


def test_single_frame_padding_and_decode_frame() -> None:
    scale, nodes = node_stream.pack([(0.001, 0.0, 0.0)] * 13)
    (can_id, data), = p.encode(p.PatchState(scale=scale, nodes=nodes))
    assert len(data) == 48 and data[-2:] == b"\0\0"
    assert p.decode_frame(can_id, data).nodes == nodes
    with pytest.raises(p.CodecError) as e:
        p.decode_frame(can_id, data[:-1] + b"\x01")
    assert e.value.kind == "bad_length"
    with pytest.raises(p.CodecError):
        p.decode_frame(p.PatchDownload.ID, data)


def test_sender_increments_transfer_ids() -> None:
    s = p.Sender("fd")
    a = s.encode(_patch())
    b = s.encode(_patch())
    assert a[0][1][0] == 0 and b[0][1][0] == 1
    s.encode(p.ToolState())  # single-frame: no transfer id
    assert s.encode(_patch())[0][1][0] == 2


def test_duplicate_frame_ignored() -> None:
    frames = p.encode(_patch(), "fd", 3)
    r = p.Reassembler("fd")
    out = []
    for i, (can_id, data) in enumerate(frames):
        out.append(r.feed(can_id, data, 0.0))
        if i in (0, 2):
            assert r.feed(can_id, data, 0.0) is None
    assert r.duplicates == 2
    assert out[-1] is not None and out[-1].patch_id == 1


def test_replayed_transfer_is_duplicate_until_timeout() -> None:
    frames = p.encode(_patch(), "fd", 3)
    r = p.Reassembler("fd", timeout=0.05)
    assert [r.feed(i, d, 0.0) for i, d in frames][-1] is not None
    assert all(r.feed(i, d, 0.01) is None for i, d in frames)
    assert r.duplicates == len(frames)
    assert [r.feed(i, d, 1.0) for i, d in frames][-1] is not None


def test_lost_frame_is_out_of_order_then_stale() -> None:
    frames = p.encode(_patch(), "fd", 3)
    del frames[2]
    r = p.Reassembler("fd")
    r.feed(*frames[0], 0.0)
    r.feed(*frames[1], 0.0)
    with pytest.raises(p.CodecError) as e:
        r.feed(*frames[2], 0.0)
    assert e.value.kind == "out_of_order"
    with pytest.raises(p.CodecError) as e2:
        r.feed(*frames[3], 0.0)
    assert e2.value.kind == "no_start"


def test_timeout_drops_transfer() -> None:
    frames = p.encode(_patch(), "fd", 3)
    r = p.Reassembler("fd", timeout=0.05)
    r.feed(*frames[0], 0.0)
    with pytest.raises(p.CodecError) as e:
        r.feed(*frames[1], 0.2)
    assert e.value.kind == "timeout"


def test_corruption_fails_crc() -> None:
    frames = p.encode(_patch(), "fd", 3)
    can_id, data = frames[3]
    frames[3] = (can_id, data[:10] + bytes([data[10] ^ 0x40]) + data[11:])
    r = p.Reassembler("fd")
    with pytest.raises(p.CodecError) as e:
        for i, d in frames:
            r.feed(i, d, 0.0)
    assert e.value.kind == "crc"


def test_announced_length_too_long() -> None:
    can_id, data = p.encode(_patch(), "fd", 3)[0]
    bad = data[:3] + (0xFFFF).to_bytes(2, "little") + data[5:]
    with pytest.raises(p.CodecError) as e:
        p.Reassembler("fd").feed(can_id, bad, 0.0)
    assert e.value.kind == "too_long"


def test_random_fault_injection_never_delivers_wrong_messages() -> None:
    rng = random.Random(7)
    r = p.Reassembler("classic", timeout=0.05)
    sender = p.Sender("classic")
    t = 0.0
    delivered = 0
    for n in range(40):
        sent = _patch(4, 4, seed=n)
        for can_id, data in sender.encode(sent):
            roll = rng.random()
            if roll < 0.005:
                continue
            if roll < 0.01:
                pos = rng.randrange(len(data))
                data = data[:pos] + bytes([data[pos] ^ (1 << rng.randrange(8))]) + data[pos + 1:]
            for _ in range(2 if roll > 0.97 else 1):
                t += 0.0001
                try:
                    got = r.feed(can_id, data, t)
                except p.CodecError:
                    continue
                if got is not None:
                    assert p.encode_payload(got) == p.encode_payload(p.decode_payload(p.PatchDownload.ID, p.encode_payload(sent)[0]))
                    delivered += 1
    assert delivered > 10


def test_node_stream_error_bounds() -> None:
    rng = random.Random(3)
    for _ in range(200):
        span = 10 ** rng.uniform(-6, -1.5)
        d = [(rng.uniform(-span, span), rng.uniform(-span, span), rng.uniform(-span, span)) for _ in range(19)]
        scale, nodes = node_stream.pack(d)
        assert not scale & node_stream.SATURATED
        res = node_stream.resolution(scale)
        for a, b in zip(d, node_stream.unpack(scale, nodes)):
            assert all(abs(x - y) <= 0.5 * res * 1.0001 for x, y in zip(a, b))
    scale, nodes = node_stream.pack([(100.0, 0.0, float("nan"))])
    assert scale & node_stream.SATURATED and nodes[0].d == (127, 0, 0)


def test_patch_state_slices_of_32_nodes_take_two_fd_frames() -> None:
    slices = node_stream.patch_state_slices(1, 2, 3, [(0.001, 0.0, 0.0)] * 32)
    assert [s.first_node for s in slices] == [0, 19]
    frames = [f for s in slices for f in p.encode(s)]
    assert [len(d) for _, d in frames] == [64, 48]
