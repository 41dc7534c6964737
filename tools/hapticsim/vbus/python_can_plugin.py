"""python-can interface for CAN FD over the project's virtual bus.

Registered as the ``can.interface`` entry point ``hapticsim_vbus`` (tools/pyproject.toml)::

    bus = can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=port, channel="can0")

python-can's own ``socketcand`` interface works with the bus unchanged but carries classic frames only; this one
speaks the same protocol plus ``fdsend``/``fdframe``, reads the handshake as a stream (it does not rely on each
reply arriving in its own recv), and can ask for its own frames back (``receive_own_messages=True``).

Dropped frames: the bus answers every frame it cannot queue (the node's transmit queue full, bus-off, cut) with
``< error send ID: WHY, frame dropped >``, and tells a reader that fell too far behind how many frames to it were
dropped. The answer comes after ``send()`` has returned (the bus is on the other end of a socket), so ``send()``
cannot raise for it as SocketCAN's ENOBUFS does. Instead each report is counted (``tx_dropped``, ``rx_dropped``)
and logged as a warning on the ``can.hapticsim_vbus`` logger when it is read (by ``recv()`` or ``sync()``);
``sync()`` waits until every frame sent before it has been accepted or refused, so after a burst
``bus.sync(); bus.tx_dropped`` is exact.
"""

from __future__ import annotations

import logging
import re
import select
import socket
import time
from collections import deque
from typing import Any

import can

from hapticsim.vbus.wire import ElementReader, WireFrame, format_send, parse_frame

log = logging.getLogger("can.hapticsim_vbus")
_RX_DROPS = re.compile(r"error receive: (\d+) frame")


class VirtualBusFd(can.BusABC):
    """A node on one channel of the virtual bus, classic and FD frames both ways."""

    def __init__(self, channel: str = "can0", host: str = "127.0.0.1", port: int = 29536,
                 receive_own_messages: bool = False, connect_timeout: float = 5.0,
                 can_filters: can.typechecking.CanFilters | None = None, **kwargs: Any) -> None:
        self._can_protocol = can.CanProtocol.CAN_FD
        try:
            self._sock = socket.create_connection((host, int(port)), timeout=connect_timeout)
        except OSError as exc:
            raise can.CanInitializationError(f"virtual bus {host}:{port}: {exc}") from exc
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._reader = ElementReader()
        self._rx_buf = bytearray(65536)
        self._rx_view = memoryview(self._rx_buf)
        self._elements: deque[str] = deque()
        self._messages: deque[can.Message] = deque()
        self._closed = False
        self.tx_dropped = 0  # frames this node sent that the bus refused (see the module comment)
        self.rx_dropped = 0  # frames to this node the bus dropped because it read too slowly
        self._echoes = 0  # < echo > replies read and not yet claimed by sync()
        deadline = time.monotonic() + connect_timeout
        try:
            self._expect("hi", deadline)
            self._sock.sendall(f"< open {channel} >".encode("ascii"))
            self._expect("ok", deadline)
            self._sock.sendall(b"< rawmode >")
            self._expect("ok", deadline)
            if receive_own_messages:
                self._sock.sendall(b"< vbus_echo on >")
                self._expect("ok", deadline)
        except BaseException:
            self._sock.close()
            raise
        self._sock.settimeout(None)
        self.channel = channel
        self.channel_info = f"hapticsim virtual bus {channel}@{host}:{port}"
        self.local_port: int = self._sock.getsockname()[1]
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)

    def _fill(self, timeout: float | None) -> bool:
        """Read once from the socket (waiting at most timeout); False if nothing came."""
        ready, _, _ = select.select([self._sock], [], [], timeout)
        if not ready:
            return False
        # Into one buffer for the node's life: a fresh 64 KiB object per read, shrunk to what came, leaves holes
        # the C heap fills with small objects, so a long run's heap creeps up read after read.
        n = self._sock.recv_into(self._rx_buf)
        if n == 0:
            raise can.CanOperationError(f"{self.channel_info}: the server closed the connection")
        self._reader.feed(self._rx_view[:n])
        self._elements.extend(self._reader.elements())
        return True

    def _expect(self, what: str, deadline: float) -> None:
        while not self._elements:
            if not self._fill(max(deadline - time.monotonic(), 0.0)):
                raise can.CanInitializationError(f"virtual bus: no '< {what} >' before the connect timeout")
        got = self._elements.popleft()
        if got != what:
            raise can.CanInitializationError(f"virtual bus: expected '< {what} >', got '< {got} >'")

    def _drain_elements(self) -> None:
        while self._elements:
            inner = self._elements.popleft()
            try:
                wf = parse_frame(inner)
            except ValueError:
                continue
            if wf is None:
                self._other_element(inner)  # < ok >, < echo >, the bus's drop reports
                continue
            self._messages.append(can.Message(
                timestamp=wf.timestamp, arbitration_id=wf.arbitration_id, is_extended_id=wf.is_extended_id,
                data=wf.data, dlc=len(wf.data), is_fd=wf.is_fd, bitrate_switch=wf.bitrate_switch,
                error_state_indicator=wf.error_state_indicator, is_rx=True, channel=self.channel))

    def _other_element(self, inner: str) -> None:
        if inner == "echo":
            self._echoes += 1
        elif inner.startswith("error send ") and inner.endswith("frame dropped"):
            self.tx_dropped += 1
            log.warning("%s: the bus dropped a frame this node sent (%s)", self.channel_info, inner[6:])
        elif (m := _RX_DROPS.match(inner)) is not None:
            self.rx_dropped += int(m.group(1))
            log.warning("%s: %s", self.channel_info, inner[6:])

    def sync(self, timeout: float = 5.0) -> None:
        """Wait until the bus has answered every frame sent before this call (accepted or refused), so that
        ``tx_dropped`` counts all of them. Frames received meanwhile are kept for ``recv()``."""
        self._drain_elements()
        wanted = self._echoes + 1
        try:
            self._sock.sendall(b"< echo >")
        except OSError as exc:
            raise can.CanOperationError(f"{self.channel_info}: {exc}") from exc
        deadline = time.monotonic() + timeout
        while self._echoes < wanted:
            left = deadline - time.monotonic()
            if left <= 0:
                raise can.CanOperationError(f"{self.channel_info}: no answer to < echo > within {timeout} s")
            try:
                self._fill(left)
            except OSError as exc:
                raise can.CanOperationError(f"{self.channel_info}: {exc}") from exc
            self._drain_elements()
        self._echoes -= wanted

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        self._drain_elements()
        if not self._messages:
            try:
                # One read per call: under a flood, "read until nothing is waiting" might never end.
                self._fill(timeout)
            except OSError as exc:
                raise can.CanOperationError(f"{self.channel_info}: {exc}") from exc
            self._drain_elements()
        if self._messages:
            return self._messages.popleft(), False
        return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if msg.is_remote_frame:
            raise can.CanOperationError("remote frames cannot be carried by the socketcand raw protocol")
        wf = WireFrame(arbitration_id=msg.arbitration_id, data=bytes(msg.data[: msg.dlc]) if not msg.is_fd
                       else bytes(msg.data), is_extended_id=msg.is_extended_id, is_fd=msg.is_fd,
                       bitrate_switch=msg.bitrate_switch, error_state_indicator=msg.error_state_indicator)
        try:
            text = format_send(wf)
        except ValueError as exc:
            raise can.CanOperationError(str(exc)) from exc
        try:
            self._sock.sendall(text.encode("ascii"))
        except OSError as exc:
            raise can.CanOperationError(f"{self.channel_info}: {exc}") from exc

    def fileno(self) -> int:
        return self._sock.fileno()

    def shutdown(self) -> None:
        if self._closed:
            return
        self._closed = True
        super().shutdown()
        self._sock.close()
