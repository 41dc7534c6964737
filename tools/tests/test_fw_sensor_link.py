"""Bench side of the QEMU image's sensor link (firmware/tools/qemu_sensor_link.py, SENSOR_LINK.md): the bytes are
the ones the firmware's decoder expects (firmware/app/tests/test_pose_sample.cpp pins the same ones)."""

from __future__ import annotations

import math
import socket
import struct
import sys
import threading
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "firmware" / "tools"))
from qemu_sensor_link import ACK_ID, POSE_ID, SensorLink, SensorLinkError, pose_payload  # noqa: E402

from hapticsim.vbus.uart_framing import PacketDecoder, encode_packet  # noqa: E402
from hapticsim.vbus.wire import WireFrame  # noqa: E402


def test_payload_layout_matches_the_firmware() -> None:
    b = pose_payload(1, (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), buttons=5)
    assert len(b) == 32
    assert b[0] == 1 and b[4:8] == struct.pack("<f", 1.0) and b[6] == 0x80 and b[7] == 0x3F
    assert b[24:28] == struct.pack("<f", 1.0) and b[28] == 5 and b[29:] == b"\x00\x00\x00"


@pytest.mark.parametrize("point,axis,match", [
    ((math.nan, 0.0, 0.0), (0.0, 0.0, 1.0), "expected finite"),
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "expected a unit vector"),
    ((0.0, 0.0, 0.0), (0.0, 0.0, math.inf), "expected finite"),
    ((0.0, 0.0), (0.0, 0.0, 1.0), "3 components"),
])
def test_unusable_samples_are_refused_with_the_reason(point: tuple[float, ...], axis: tuple[float, ...],
                                                       match: str) -> None:
    with pytest.raises(ValueError, match=match):
        pose_payload(7, point, axis)


def test_link_sends_framed_samples_and_reads_acks() -> None:
    server = socket.create_server(("127.0.0.1", 0))
    port = int(server.getsockname()[1])
    got: list[WireFrame] = []

    def board() -> None:
        server.settimeout(10)
        conn, _ = server.accept()
        dec = PacketDecoder()
        conn.settimeout(5)
        while len(got) < 2:
            got.extend(dec.feed(conn.recv(4096)))
        seq = struct.unpack_from("<I", got[1].data)[0]
        conn.sendall(encode_packet(WireFrame(arbitration_id=ACK_ID, data=struct.pack("<II", seq, 1234))))
        conn.recv(1)  # until the client closes
        conn.close()

    t = threading.Thread(target=board, daemon=True)
    t.start()
    with SensorLink() as link:
        link.connect("127.0.0.1", port, timeout=10)
        s1 = link.send_pose((0.01, 0.02, -0.003), (0.0, 0.6, 0.8))
        s2 = link.send_pose((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), buttons=1)
        assert s2 == s1 + 1
        assert link.wait_ack(s1, timeout=10) == 1234  # a later sample's ack covers an earlier one
    t.join(5)
    server.close()
    assert [f.arbitration_id for f in got] == [POSE_ID, POSE_ID] and all(f.is_fd and len(f.data) == 32 for f in got)
    seq, px, py, pz, ax, ay, az, buttons = struct.unpack("<I3f3fB3x", got[0].data)
    assert seq == s1 and (ax, ay, az) == pytest.approx((0.0, 0.6, 0.8)) and pz == pytest.approx(-0.003)


def test_connect_is_loopback_only_and_reports_a_missing_peer() -> None:
    with pytest.raises(SensorLinkError, match="loopback"):
        SensorLink().connect("192.0.2.1", 1)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]
    with pytest.raises(SensorLinkError, match="nothing listening"):
        SensorLink().connect("127.0.0.1", free, timeout=0.2)
    with pytest.raises(SensorLinkError, match="before connect"):
        SensorLink().send_pose((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
