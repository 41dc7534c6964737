"""The QEMU UART bridge's lifecycle: it stops when the serial peer (QEMU) closes, can wait for the next one
(--reconnect), and ends with BusLost, not a traceback, when the bus server goes away."""

from __future__ import annotations

import socket
import threading
import time

import can
import pytest

from hapticsim.vbus.python_can_plugin import VirtualBusFd
from hapticsim.vbus.server_process import VbusServer
from hapticsim.vbus.testing import require_server_binary, vbus_server  # noqa: F401
from hapticsim.vbus.uart_bridge import BusLost, UartBridge
from hapticsim.vbus.uart_framing import PacketDecoder, encode_packet
from hapticsim.vbus.wire import WireFrame


class Peer:
    """Plays QEMU's ``-serial tcp:...,server=on``: one listener, any number of successive connections."""

    def __init__(self) -> None:
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = int(self.listener.getsockname()[1])
        self.conn: socket.socket | None = None

    def accept(self) -> socket.socket:
        self.listener.settimeout(10)
        self.conn, _ = self.listener.accept()
        return self.conn

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.listener.close()


def _frames_on_bus(host: can.BusABC, n: int, timeout: float = 5.0) -> list[can.Message]:
    got: list[can.Message] = []
    deadline = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        m = host.recv(0.05)
        if m is not None:
            got.append(m)
    return got


def test_run_returns_when_the_serial_peer_closes_and_reconnects(vbus_server: VbusServer) -> None:
    peer = Peer()
    bridge = UartBridge(serial_port=peer.port, bus_port=vbus_server.port, channel="can0", connect_timeout=10)
    conn = peer.accept()
    host = VirtualBusFd("can0", port=vbus_server.port)
    try:
        worker = threading.Thread(target=bridge.run, daemon=True)
        worker.start()
        conn.sendall(encode_packet(WireFrame(arbitration_id=0x20, data=b"\x01")))
        assert [m.arbitration_id for m in _frames_on_bus(host, 1)] == [0x20]
        conn.close()  # QEMU exits
        worker.join(5)
        assert not worker.is_alive() and not bridge.serial_open

        # The next QEMU on the same port: the bridge carries frames again, in both directions.
        t = threading.Thread(target=peer.accept, daemon=True)
        t.start()
        bridge.reconnect_serial("127.0.0.1", peer.port, timeout=10)
        t.join(5)
        assert peer.conn is not None and bridge.serial_open
        stop = threading.Event()
        worker = threading.Thread(target=bridge.run, args=(stop,), daemon=True)
        worker.start()
        peer.conn.sendall(b"\x00" + encode_packet(WireFrame(arbitration_id=0x21, data=b"\x02\x03")))
        got = _frames_on_bus(host, 1)
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(0x21, b"\x02\x03")]
        host.send(can.Message(arbitration_id=0x300, data=b"\x02\x00", is_extended_id=False))
        peer.conn.settimeout(5)
        dec = PacketDecoder()
        frames: list[WireFrame] = []
        deadline = time.monotonic() + 5
        while not frames and time.monotonic() < deadline:
            frames = dec.feed(peer.conn.recv(4096))
        assert frames and frames[0].arbitration_id == 0x300
        stop.set()
        worker.join(5)
    finally:
        bridge.close()
        host.shutdown()
        peer.close()


def test_losing_the_bus_server_is_bus_lost() -> None:
    require_server_binary()
    server = VbusServer(channels=("can0",)).start()
    peer = Peer()
    bridge = None
    try:
        bridge = UartBridge(serial_port=peer.port, bus_port=server.port, channel="can0", connect_timeout=10)
        conn = peer.accept()
        server.stop()
        conn.sendall(encode_packet(WireFrame(arbitration_id=0x20, data=b"\x01")))
        with pytest.raises(BusLost, match="virtual bus"):
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                bridge.step(0.05)
    finally:
        if bridge is not None:
            try:
                bridge.close()
            except (can.CanError, OSError):
                pass
        peer.close()
        server.stop()
