"""A third-party decode of recorded traffic: an emulator session (handshake, registers, patch download, contact,
ring updates, time sync) is recorded off the bus, every frame is decoded with cantools on the generated DBC and
with the project's codec, and the two agree field by field. On the classic profile the multi-frame parts are
joined with hapticsim.protocol.Reassembler first (protocol/README.md, "Third-party tools")."""

from __future__ import annotations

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


def dbc_name(flat_key: str) -> str:
    """nodes[3].d[1] -> nodes_3_d_1 (the DBC expands arrays and vectors into numbered signals)."""
    return flat_key.replace("].", "_").replace("[", "_").replace("]", "")


def compare(db: Any, can_id: int, payload: bytes) -> set[str]:
    """Decodes one payload both ways and asserts every field agrees; returns the message name."""
    ours = P.decode_payload(can_id, payload)
    theirs = db.get_message_by_frame_id(can_id).decode(payload, decode_choices=False, allow_truncated=True)
    for key, value in flatten(ours).items():
        if key == "value" and hasattr(ours, "reg"):
            spec = P.REGISTER_SPECS[int(ours.reg)]
            got = theirs[f"value_{spec.name}"]
            assert got == (bits_f32(int(value)) if spec.type == "f32" else value), (ours, key)
            continue
        got = theirs[dbc_name(key)]
        assert got == pytest.approx(value, rel=1e-12, abs=1e-12), (type(ours).NAME, key, got, value)
    return {type(ours).NAME}


@pytest.fixture(scope="module")
def db() -> Any:
    return cantools.database.load_file(str(DBC))


def test_fd_traffic_decodes_the_same_with_cantools(db: Any) -> None:
    frames = record_session("fd")
    seen: set[str] = set()
    for can_id, data in frames:
        if P.MESSAGES[can_id].MULTI_FRAME:
            continue  # patch_download: joined by the Reassembler, no DBC signals
        seen |= compare(db, can_id, data)
    assert {"identity", "register_reply", "register_write", "heartbeat_board", "tool_state", "force_report",
            "patch_state", "ring_update", "contact_event", "time_sync_reply"} <= seen, seen


def test_classic_traffic_decodes_the_same_after_reassembly(db: Any) -> None:
    frames = record_session("classic")
    rx = {"h2b": P.Reassembler("classic", timeout=10.0), "b2h": P.Reassembler("classic", timeout=10.0)}
    seen: set[str] = set()
    multi = 0
    for can_id, data in frames:
        cls = P.MESSAGES[can_id]
        msg = rx[cls.DIR].feed(can_id, data, 0.0)
        if msg is None:
            multi += 1
            continue
        if cls.MULTI_FRAME:
            continue
        payload = P.encode_payload(msg)[0]
        seen |= compare(db, can_id, payload)
    assert multi > 0 and {"tool_state", "patch_state", "ring_update", "register_reply"} <= seen, seen
