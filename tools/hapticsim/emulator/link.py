"""The protocol glue: CAN frames on a python-can Bus <-> decoded messages for the Device.

Any python-can Bus works: the project's virtual bus (interface "socketcand" for classic frames,
"hapticsim_vbus" for CAN FD), SocketCAN on a bench, or python-can's in-process "virtual" interface in
tests. Receiving never blocks (recv(timeout=0)), so the fast loop never waits for the bus.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import can

from hapticsim import protocol as P
from hapticsim.vbus.python_can_plugin import VirtualBusFd
from hapticsim.vbus.wire import WireFrame, format_send

from .device import Device
from .fast_streams import RawFrame

log = logging.getLogger("hapticsim.emulator")


@dataclass
class LinkStats:
    rx_frames: int = 0
    tx_frames: int = 0
    rx_errors: int = 0
    tx_dropped: int = 0
    last_rx_timestamp: float = 0.0


class BusLink:
    def __init__(self, bus: can.BusABC, device: Device, profile: str = "fd", reassembly_timeout: float = 0.05,
                 batch_io: bool = True) -> None:
        self.bus = bus
        self.device = device
        self.profile = profile
        self.fd = profile == "fd"
        self.reassembler = P.Reassembler(profile, timeout=reassembly_timeout)
        self.sender = P.Sender(profile)
        self.stats = LinkStats()
        device.fast_streams = self.fd
        # The virtual bus's own python-can interface: its socket takes a tick's frames in one write.
        sock = getattr(bus, "_sock", None) if isinstance(bus, VirtualBusFd) else None
        self._batch_sock = sock if batch_io else None

    def poll(self, max_frames: int = 1000) -> int:
        """Drains the frames waiting on the bus into the device; returns how many were read."""
        n = 0
        while n < max_frames:
            m = self.bus.recv(timeout=0.0)
            if m is None:
                break
            n += 1
            if m.is_error_frame or m.is_remote_frame or m.is_extended_id:
                self._reject(f"frame 0x{m.arbitration_id:X}: error/remote/extended frames are not part of the protocol")
                continue
            self.stats.rx_frames += 1
            self.stats.last_rx_timestamp = float(m.timestamp or 0.0)
            self.feed(m.arbitration_id, bytes(m.data), float(m.timestamp or 0.0))
        return n

    def feed(self, can_id: int, data: bytes, timestamp: float) -> None:
        cls = P.MESSAGES.get(can_id)
        if cls is not None and cls.DIR != "h2b":
            # Another board's traffic (or our own echo): not for us, not an error.
            return
        try:
            msg = self.reassembler.feed(can_id, data, timestamp)
        except P.CodecError as e:
            self._reject(f"frame 0x{can_id:03X} {data.hex()}: {e}", e.kind)
            return
        if msg is not None:
            self.device.receive(msg)

    def _reject(self, reason: str, kind: str = "") -> None:
        self.stats.rx_errors += 1
        self.device.rx_error(reason, kind)

    def flush(self) -> int:
        """Sends everything the device queued; returns the number of frames sent.

        On the project's virtual bus (the hapticsim_vbus interface) a tick's frames go out in one socket
        write: the server reads its socketcand elements as a stream, and one system call a tick instead
        of one a frame is what lets the 1 kHz loop keep its budget. Other buses get one send per frame."""
        frames: list[tuple[int, bytes]] = []
        for msg in self.device.take_outbox():
            if isinstance(msg, RawFrame):
                frames.append((msg.can_id, msg.data))
                continue
            try:
                frames += self.sender.encode(msg)
            except P.CodecError as e:
                log.error("cannot encode %s: %s", type(msg).__name__, e)
                self.device.tx_dropped += 1
        if not frames:
            return 0
        if self._batch_sock is not None:
            return self._send_batch(frames)
        return sum(self._send_frame(can_id, data) for can_id, data in frames)

    def _send_batch(self, frames: list[tuple[int, bytes]]) -> int:
        text = "".join(format_send(WireFrame(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=self.fd,
                                             bitrate_switch=self.fd)) for can_id, data in frames)
        try:
            self._batch_sock.sendall(text.encode("ascii"))  # type: ignore[union-attr]
        except OSError as e:
            self.device.tx_dropped += len(frames)
            self.stats.tx_dropped += len(frames)
            log.warning("send of %d frames failed: %s", len(frames), e)
            return 0
        self.device.tx_frames += len(frames)
        self.stats.tx_frames += len(frames)
        return len(frames)

    def _send_frame(self, can_id: int, data: bytes) -> int:
        try:
            self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=self.fd,
                                      bitrate_switch=self.fd))
        except can.CanError as e:
            self.device.tx_dropped += 1
            self.stats.tx_dropped += 1
            log.warning("send 0x%03X failed: %s", can_id, e)
            return 0
        self.device.tx_frames += 1
        self.stats.tx_frames += 1
        return 1
