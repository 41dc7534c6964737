"""UART framing (COBS + CRC-16/CCITT-FALSE) and the QEMU serial bridge against a fake serial TCP peer."""

from __future__ import annotations

import socket
import threading
import time

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hapticsim.vbus.python_can_plugin import VirtualBusFd
from hapticsim.vbus.server_process import VbusServer
from hapticsim.vbus.testing import vbus_server  # noqa: F401
from hapticsim.vbus.uart_bridge import UartBridge, board_accepted_ids
from hapticsim.vbus.uart_framing import (MAX_ENCODED, PacketDecoder, cobs_decode, cobs_encode, crc16_ccitt_false,
                                         decode_packet, encode_packet)
from hapticsim.vbus.wire import FD_LENGTHS, WireFrame


def test_documented_example_vector() -> None:
    # UART_FRAMING.md's example; the firmware's encoder must produce exactly these bytes.
    wire = encode_packet(WireFrame(arbitration_id=0x123, data=b"\x01\x02"))
    assert wire == bytes.fromhex("01 03 23 01 01 06 02 01 02 BF F9 00")
    assert cobs_decode(wire[:-1]) == bytes.fromhex("00 23 01 00 00 02 01 02 BF F9")


def test_crc16_ccitt_false_check_value() -> None:
    assert crc16_ccitt_false(b"123456789") == 0x29B1  # the catalogued check value of CRC-16/CCITT-FALSE


@pytest.mark.parametrize("raw,encoded", [
    (b"", b"\x01"),
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255)) + b"\x01"),
])
def test_cobs_known_vectors(raw: bytes, encoded: bytes) -> None:
    assert cobs_encode(raw) == encoded
    assert cobs_decode(encoded) == raw


@given(st.binary(max_size=600))
def test_cobs_round_trip_has_no_zero_bytes(raw: bytes) -> None:
    enc = cobs_encode(raw)
    assert 0 not in enc
    assert cobs_decode(enc) == raw


def test_cobs_rejects_broken_input() -> None:
    with pytest.raises(ValueError, match="runs past the packet end"):
        cobs_decode(b"\x05\x01")
    with pytest.raises(ValueError, match="zero byte at offset 0"):
        cobs_decode(b"\x00\x01")


frames = st.builds(
    lambda ext, fd, brs, esi, ident, data: WireFrame(
        arbitration_id=ident & (0x1FFFFFFF if ext else 0x7FF), data=data, is_extended_id=ext, is_fd=fd,
        bitrate_switch=fd and brs, error_state_indicator=fd and esi),
    st.booleans(), st.booleans(), st.booleans(), st.booleans(), st.integers(0, 0x1FFFFFFF),
    st.sampled_from(FD_LENGTHS).flatmap(lambda n: st.binary(min_size=n, max_size=n)),
).filter(lambda f: f.is_fd or len(f.data) <= 8)


@settings(max_examples=300)
@given(frames)
def test_packet_round_trip(frame: WireFrame) -> None:
    wire = encode_packet(frame)
    assert wire.endswith(b"\x00") and 0 not in wire[:-1] and len(wire) <= MAX_ENCODED + 1
    assert decode_packet(wire[:-1]) == frame


def test_packet_errors_name_the_problem() -> None:
    good = encode_packet(WireFrame(arbitration_id=0x123, data=b"\x01\x02\x03"))[:-1]
    raw = bytearray(cobs_decode(good))
    raw[7] ^= 0x01  # one bit flipped in the data
    with pytest.raises(ValueError, match=r"CRC 0x[0-9a-f]{4}: expected 0x[0-9a-f]{4}"):
        decode_packet(cobs_encode(bytes(raw)))
    body = bytearray(cobs_decode(good))[:-2]
    body[5] = 2  # length field says 2, packet carries 3
    with pytest.raises(ValueError, match="length field 2: packet carries 3 data bytes"):
        decode_packet(cobs_encode(bytes(body) + crc16_ccitt_false(bytes(body)).to_bytes(2, "big")))
    body = bytearray(cobs_decode(good))[:-2]
    body[0] = 0x30
    with pytest.raises(ValueError, match="packet type 3"):
        decode_packet(cobs_encode(bytes(body) + crc16_ccitt_false(bytes(body)).to_bytes(2, "big")))
    with pytest.raises(ValueError, match="expected at least 8"):
        decode_packet(cobs_encode(b"\x00\x01"))
    with pytest.raises(ValueError, match="classic length 9"):
        encode_packet(WireFrame(arbitration_id=1, data=bytes(9)))


def test_decoder_resynchronises_after_garbage_and_splits() -> None:
    a = WireFrame(arbitration_id=0x10, data=b"\x00\x00")
    b = WireFrame(arbitration_id=0x1ABCDEF, data=bytes(range(64)), is_extended_id=True, is_fd=True,
                  bitrate_switch=True)
    stream = b"\x00" + b"\x13\x37\x42\x00" + encode_packet(a) + b"\xff" * 500 + b"\x00" + encode_packet(b)
    dec = PacketDecoder()
    got: list[WireFrame] = []
    for i in range(0, len(stream), 7):  # arbitrary chunking, as TCP delivers it
        got += dec.feed(stream[i:i + 7])
    assert got == [a, b]
    assert dec.errors == 2  # the short garbage packet and the overlong run
    assert "expected at most" in dec.last_error


class FakeSerial:
    """Plays QEMU's ``-serial tcp:...,server=on``: listens, accepts the bridge, exchanges raw bytes."""

    def __init__(self) -> None:
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.conn: socket.socket | None = None
        self.decoder = PacketDecoder()

    def accept(self) -> None:
        self.listener.settimeout(10)
        self.conn, _ = self.listener.accept()

    def read_frames(self, n: int, timeout: float = 5.0) -> list[WireFrame]:
        assert self.conn is not None
        out: list[WireFrame] = []
        self.conn.settimeout(0.05)
        deadline = time.monotonic() + timeout
        while len(out) < n and time.monotonic() < deadline:
            try:
                data = self.conn.recv(4096)
            except TimeoutError:
                continue
            out += self.decoder.feed(data)
        return out

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.listener.close()


def test_bridge_translates_both_ways(vbus_server: VbusServer) -> None:
    serial = FakeSerial()
    bridge = UartBridge(serial_port=serial.port, bus_port=vbus_server.port, channel="can0", connect_timeout=10)
    serial.accept()
    stop = threading.Event()
    worker = threading.Thread(target=bridge.run, args=(stop,), daemon=True)
    worker.start()
    host = VirtualBusFd("can0", port=vbus_server.port)
    try:
        assert serial.conn is not None
        fd = WireFrame(arbitration_id=0x101, data=bytes(range(48)), is_fd=True, bitrate_switch=True)
        classic = WireFrame(arbitration_id=0x1234, data=b"\xde\xad", is_extended_id=True)
        corrupt = bytearray(encode_packet(WireFrame(arbitration_id=0x7, data=b"\x01")))
        corrupt[3] ^= 0x40
        # Firmware -> bus, with a damaged packet in between (dropped and counted).
        serial.conn.sendall(encode_packet(fd) + bytes(corrupt) + encode_packet(classic))
        got: list[can.Message] = []
        deadline = time.monotonic() + 5
        while len(got) < 2 and time.monotonic() < deadline:
            m = host.recv(0.05)
            if m is not None:
                got.append(m)
        assert [(m.arbitration_id, bytes(m.data), m.is_fd, m.is_extended_id) for m in got] == [
            (0x101, bytes(range(48)), True, False), (0x1234, b"\xde\xad", False, True)]
        assert got[0].bitrate_switch
        # Bus -> firmware.
        host.send(can.Message(arbitration_id=0x202, data=bytes(64), is_fd=True, is_extended_id=False))
        host.send(can.Message(arbitration_id=0x203, data=b"\x00\x01", is_extended_id=False))
        back = serial.read_frames(2)
        assert back == [WireFrame(arbitration_id=0x202, data=bytes(64), is_fd=True),
                        WireFrame(arbitration_id=0x203, data=b"\x00\x01")]
        assert bridge.stats.uart_to_bus == 2 and bridge.stats.bus_to_uart == 2
        assert bridge.stats.uart_errors == 1
    finally:
        stop.set()
        worker.join(5)
        bridge.close()
        host.shutdown()
        serial.close()


def test_bridge_acceptance_filter_keeps_foreign_ids_from_the_board(vbus_server: VbusServer) -> None:
    """The board's acceptance filter: a babbling node's frames (id 0x001, not a host-to-board message) never reach
    the UART, the host's frames still do, in order."""
    accepted = board_accepted_ids()
    host_ids = sorted(accepted)
    assert 0x001 not in accepted and host_ids, "the protocol should have host-to-board ids and 0x001 not among them"
    serial = FakeSerial()
    bridge = UartBridge(serial_port=serial.port, bus_port=vbus_server.port, channel="can0", connect_timeout=10,
                        accept_ids=accepted)
    serial.accept()
    stop = threading.Event()
    worker = threading.Thread(target=bridge.run, args=(stop,), daemon=True)
    worker.start()
    host = VirtualBusFd("can0", port=vbus_server.port)
    try:
        for _ in range(50):
            host.send(can.Message(arbitration_id=0x001, data=bytes(8), is_extended_id=False))
        host.send(can.Message(arbitration_id=host_ids[0], data=b"\x01\x02", is_extended_id=False))
        back = serial.read_frames(1)
        assert back == [WireFrame(arbitration_id=host_ids[0], data=b"\x01\x02")]
        deadline = time.monotonic() + 5
        while bridge.stats.filtered < 50 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert bridge.stats.filtered == 50 and bridge.stats.bus_to_uart == 1
    finally:
        stop.set()
        worker.join(5)
        bridge.close()
        host.shutdown()
        serial.close()


def test_bridge_reports_missing_serial_peer(vbus_server: VbusServer) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]
    with pytest.raises(TimeoutError, match=f"serial socket 127.0.0.1:{free}: nothing listening"):
        UartBridge(serial_port=free, bus_port=vbus_server.port, connect_timeout=0.2)
