#!/usr/bin/env python3
"""Bench side of the QEMU image's sensor link: tool-pose samples into UART1 (firmware/board/qemu-mps2-an386/
SENSOR_LINK.md).

On a real board the tool point and axis come from the encoders; QEMU has none, so the bench (which plays the
mechanism and the hand) sends the pose. QEMU serves UART1 as a TCP server on 127.0.0.1 (the second ``-serial``
option); this class is its client::

    link = SensorLink()
    link.connect("127.0.0.1", port)
    seq = link.send_pose((0.0, 0.0, -0.001), (0.0, 0.0, 1.0))
    tick = link.wait_ack(seq)          # optional: the board tick after the first fast-loop tick on this pose
    link.close()

Packets use the virtual bus's UART framing (COBS + CRC-16, UART_FRAMING.md) with the reserved frame id 0x7E0
(32 bytes: seq u32, point 3 x f32 m, axis 3 x f32 unit tip->handle, buttons u8, 3 zero bytes; little-endian).
The board answers each applied sample with id 0x7E1 (seq u32, board tick u32).

Note: QEMU waits for this client before it starts the guest (``server=on`` without ``wait=off``), like UART0: connect
both serial sockets.
"""
from __future__ import annotations

import math
import socket
import struct
import time
from collections.abc import Sequence

from hapticsim.vbus.uart_framing import PacketDecoder, encode_packet
from hapticsim.vbus.wire import WireFrame

POSE_ID = 0x7E0
ACK_ID = 0x7E1
POSE_FORMAT = "<I3f3fB3x"  # 32 bytes
ACK_FORMAT = "<II"


class SensorLinkError(RuntimeError):
    pass


def pose_payload(seq: int, point: Sequence[float], axis: Sequence[float], buttons: int = 0) -> bytes:
    """The 32 data bytes of one pose sample; raises ValueError for a point or axis the board would refuse."""
    if len(point) != 3 or len(axis) != 3:
        raise ValueError(f"pose sample {seq}: point and axis need 3 components, got {len(point)} and {len(axis)}")
    values = [float(v) for v in (*point, *axis)]
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"pose sample {seq}: point {tuple(point)} / axis {tuple(axis)}: expected finite values")
    n = math.sqrt(sum(v * v for v in values[3:]))
    if not 0.5 <= n <= 2.0:
        raise ValueError(f"pose sample {seq}: axis {tuple(axis)} has length {n:.3g}, expected a unit vector")
    if not 0 <= buttons <= 0xFF:
        raise ValueError(f"pose sample {seq}: buttons {buttons}: expected 0..255")
    return struct.pack(POSE_FORMAT, seq & 0xFFFFFFFF, *values, buttons)


class SensorLink:
    """Client of QEMU's UART1 TCP server. Not thread-safe; one instance per QEMU."""

    def __init__(self) -> None:
        self._sock: socket.socket | None = None
        self._decoder = PacketDecoder()
        self._seq = 0
        self.acks: dict[int, int] = {}   # seq -> board tick, as they arrive

    def connect(self, host: str, port: int, timeout: float = 30.0) -> None:
        """Connects, retrying while QEMU is not listening yet; SensorLinkError after `timeout` seconds."""
        if host not in ("127.0.0.1", "::1", "localhost"):
            raise SensorLinkError(f"sensor link host {host!r}: expected a loopback address")
        deadline = time.monotonic() + timeout
        while True:
            try:
                s = socket.create_connection((host, port), timeout=1.0)
                break
            except OSError as exc:
                if time.monotonic() > deadline:
                    raise SensorLinkError(f"sensor link {host}:{port}: nothing listening after {timeout} s ({exc})") from exc
                time.sleep(0.05)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = s

    def send_pose(self, point: Sequence[float], axis: Sequence[float], buttons: int = 0) -> int:
        """Sends one sample (tool point in m, workspace frame; unit axis from the tip towards the handle) and
        returns its sequence number."""
        if self._sock is None:
            raise SensorLinkError("send_pose before connect()")
        self._seq = (self._seq + 1) & 0xFFFFFFFF
        frame = WireFrame(arbitration_id=POSE_ID, data=pose_payload(self._seq, point, axis, buttons), is_fd=True,
                          bitrate_switch=True)
        self._sock.sendall(encode_packet(frame))
        return self._seq

    def wait_ack(self, seq: int, timeout: float = 10.0) -> int:
        """Waits until the board acknowledges sample `seq` (or a later one); returns the board tick."""
        if self._sock is None:
            raise SensorLinkError("wait_ack before connect()")
        deadline = time.monotonic() + timeout
        while True:
            done = [t for s, t in self.acks.items() if ((s - seq) & 0xFFFFFFFF) < 0x80000000]
            if done:
                # Older acknowledgements are of no further use: keep the dict small on long runs.
                for s in [s for s in self.acks if ((seq - s) & 0xFFFFFFFF) < 0x80000000 and s != seq]:
                    del self.acks[s]
                return max(done)
            left = deadline - time.monotonic()
            if left <= 0:
                raise SensorLinkError(f"sensor link: no acknowledgement of sample {seq} within {timeout} s")
            self._sock.settimeout(min(left, 0.5))
            try:
                data = self._sock.recv(4096)
            except socket.timeout:
                continue
            if not data:
                raise SensorLinkError("sensor link: QEMU closed the socket")
            for f in self._decoder.feed(data):
                if f.arbitration_id == ACK_ID and len(f.data) >= 8:
                    s, t = struct.unpack_from(ACK_FORMAT, f.data)
                    self.acks[s] = t

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> SensorLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
