"""A third-party decode of recorded traffic: an emulator session (handshake, registers, patch download, contact,
ring updates, time sync) is recorded off the bus, every frame is decoded with cantools on the generated DBC and
with the project's codec, and the two agree field by field: each CAN FD frame with cantools alone (patch_download:
its frames' transfer header and frame 0's head), and every message of both profiles through
hapticsim.protocol.dbc.DbcDecoder, which joins the multi-frame transfers for cantools (protocol/README.md,
"Third-party tools")."""

from __future__ import annotations

import tomllib
import uuid
from pathlib import Path
from typing import Any

import can
import cantools
import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.emulator.device import Device
from hapticsim.emulator.host_stub import HostStub
from hapticsim.emulator.link import BusLink
from hapticsim.emulator.patch import grid_patch
from hapticsim.emulator.registers import bits_f32
from hapticsim.protocol.dbc import DbcDecoder, dbc_name
from hapticsim.protocol.flat import flatten

DBC = Path(__file__).resolve().parents[2] / "protocol" / "generated" / "hapticsim.dbc"
ORIGIN = np.array([0.10, -0.05, 0.02])


def record_session(profile: str) -> list[tuple[int, bytes]]:
    ch = f"dbc-{uuid.uuid4().hex}"
    host_bus = can.Bus(interface="virtual", channel=ch)
    dev_bus = can.Bus(interface="virtual", channel=ch)
    tap = can.Bus(interface="virtual", channel=ch, receive_own_messages=False)
    try:
        device = Device()
        link = BusLink(dev_bus, device, profile, reassembly_timeout=10.0)
        host = HostStub(host_bus, profile)
        host.reassembler = P.Reassembler(profile, timeout=10.0)
        patch = grid_patch(cut_threshold=0.4)
        centre = ORIGIN + patch.homes[patch.faces[patch.contact_face]].mean(axis=0)

        def step(n: int, tool: np.ndarray) -> None:
            for k in range(n):
                if k % 50 == 0:
                    host.heartbeat()
                link.poll()
                device.tick(tool)
                link.flush()
            host.poll()

        host.identity_request()
        host.write_register(P.Register.FORCE_LIMIT, 6.5)
        host.write_register(P.Register.FORCE_REPORT_RATE, 1000)
        host.read_register(P.Register.STIFFNESS_GAIN)
        host.read_register(0x7E)  # an id outside the table: answered unknown_register, no value signal
        host.heartbeat()
        host.download(patch, ORIGIN, int(P.FeatureBits.STICKY_NODE | P.FeatureBits.CUTTING))
        host.send(P.TimeSyncRequest(host_time=2**64 - 1))
        step(5, centre + np.array([0.0, 0.0, 0.004]))
        ring = int(patch.ring.sum())
        host.ring_update(1, np.tile([0.0005, -0.0002, -0.001], (ring, 1)))
        step(200, centre - np.array([0.0, 0.0, 0.002]))  # pressed in: contact, force, patch state
        frames: list[tuple[int, bytes]] = []
        while (m := tap.recv(timeout=0.0)) is not None:
            frames.append((m.arbitration_id, bytes(m.data)))
        return frames
    finally:
        for b in (host_bus, dev_bus, tap):
            b.shutdown()


def agree(ours: Any, theirs: dict[str, Any]) -> set[str]:
    """Asserts that cantools' signals hold every field of the project's decode; returns the message name."""
    for key, value in flatten(ours).items():
        if key == "value" and hasattr(ours, "reg"):
            if int(ours.reg) not in P.REGISTER_SPECS:
                assert not any(k.startswith("value") for k in theirs), theirs
                continue
            spec = P.REGISTER_SPECS[int(ours.reg)]
            got = theirs[f"value_{spec.name}"]
            assert got == (bits_f32(int(value)) if spec.type == "f32" else value), (ours, key)
            continue
        got = theirs[dbc_name(key)]
        assert got == pytest.approx(value, rel=1e-12, abs=1e-12), (type(ours).NAME, key, got, value)
    return {type(ours).NAME}


def compare(db: Any, can_id: int, payload: bytes) -> set[str]:
    """Decodes one single-frame payload with cantools alone and with the codec; returns the message name."""
    theirs = db.get_message_by_frame_id(can_id).decode(payload, decode_choices=False, allow_truncated=True)
    return agree(P.decode_payload(can_id, payload), theirs)


def decode_all(profile: str, frames: list[tuple[int, bytes]]) -> set[str]:
    """Every message of a recording through DbcDecoder and through the project's reassembler, compared."""
    dec = DbcDecoder(profile, DBC, timeout=10.0)
    rx = {"h2b": P.Reassembler(profile, timeout=10.0), "b2h": P.Reassembler(profile, timeout=10.0)}
    seen: set[str] = set()
    for can_id, data in frames:
        ours = rx[P.MESSAGES[can_id].DIR].feed(can_id, data, 0.0)
        theirs = dec.feed(can_id, data, 0.0)
        assert (ours is None) == (theirs is None), (hex(can_id), ours, theirs)
        if ours is not None:
            seen |= agree(ours, theirs)
            if isinstance(ours, P.PatchDownload):
                assert (theirs["node_count"], theirs["face_count"]) == (len(ours.nodes), len(ours.faces))
    return seen


def test_dbc_decoder_refuses_the_reject_vectors() -> None:
    """Out of spec stays out of spec through the third-party path: the shared [[reject]] vectors."""
    with (Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "vectors.toml").open("rb") as f:
        rejects = tomllib.load(f)["reject"]
    for v in rejects:
        frames = [(int(i, 16), bytes.fromhex(h)) for i, h in (s.split("#") for s in v["frames"])]
        dec = DbcDecoder(v["profile"], DBC)
        for can_id, data in frames[:-1]:
            assert dec.feed(can_id, data, 0.0) is None, v["name"]
        with pytest.raises(P.CodecError) as e:
            dec.feed(*frames[-1], 0.0)
        assert e.value.kind == v["error"], v["name"]


@pytest.fixture(scope="module")
def db() -> Any:
    return cantools.database.load_file(str(DBC))


def test_fd_traffic_decodes_the_same_with_cantools(db: Any) -> None:
    frames = record_session("fd")
    seen: set[str] = set()
    transfer: list[tuple[int, bytes]] = []
    for can_id, data in frames:
        if P.MESSAGES[can_id].MULTI_FRAME:
            transfer.append((can_id, data))
            continue
        if can_id == P.RegisterReply.ID and P.decode_payload(can_id, data).reg not in P.REGISTER_SPECS:
            continue  # cantools alone cannot decode a multiplexer value it has no signals for: DbcDecoder can
        seen |= compare(db, can_id, data)
    assert {"identity", "register_reply", "register_write", "heartbeat_board", "tool_state", "force_report",
            "patch_state", "ring_update", "contact_event", "time_sync_reply"} <= seen, seen
    check_patch_download_frames(db, transfer)
    assert {"patch_download", "register_reply", "force_report", "time_sync_request"} <= decode_all("fd", frames)


def check_patch_download_frames(db: Any, transfer: list[tuple[int, bytes]]) -> None:
    """patch_download's frames with cantools alone: every frame's transfer header, and frame 0's length and head
    fields against the codec's decode of the whole transfer."""
    assert len(transfer) > 1
    m = db.get_message_by_frame_id(P.PatchDownload.ID)
    head = m.decode(transfer[0][1], decode_choices=False)
    rx = P.Reassembler("fd", timeout=10.0)
    msg = [rx.feed(can_id, data, 0.0) for can_id, data in transfer][-1]
    payload = P.encode_payload(msg)[0]
    assert (head["transfer_id"], head["frame_index"], head["length"]) == (transfer[0][1][0], 0, len(payload))
    fields = {dbc_name(k): v for k, v in flatten(msg).items()}
    fields |= {"node_count": len(msg.nodes), "spring_count": len(msg.springs), "face_count": len(msg.faces),
               "ring_count": len(msg.ring)}
    extra = {"transfer_id", "frame_index", "length"}
    assert set(head) - extra == {"patch_id", "features", "material", "origin_0", "origin_1", "origin_2",
                                 "contact_face", "node_count", "spring_count", "face_count", "ring_count"}
    for k in set(head) - extra:
        assert head[k] == pytest.approx(fields[k], rel=1e-12, abs=1e-12), k
    for index, (_, data) in enumerate(transfer[1:], start=1):
        # A continuation frame: its header signals alone, under a multiplexer value without other signals.
        assert data[1] | (data[2] << 8) == index and data[0] == head["transfer_id"]


def test_classic_traffic_decodes_the_same_through_the_dbc_decoder() -> None:
    frames = record_session("classic")
    assert any(len(data) == 8 and P.is_multi_frame(P.MESSAGES[can_id], "classic") for can_id, data in frames)
    seen = decode_all("classic", frames)
    assert {"tool_state", "patch_state", "ring_update", "register_reply", "force_report", "patch_download",
            "identity", "time_sync_request"} <= seen, seen
