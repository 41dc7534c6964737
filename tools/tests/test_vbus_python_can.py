"""python-can (unchanged socketcand interface and the hapticsim_vbus FD plugin) and C++ nodes on the virtual bus."""

from __future__ import annotations

import random
import socket
import subprocess
import time
from collections.abc import Iterator

import can
import pytest

from hapticsim.vbus.control import VbusControl
from hapticsim.vbus.server_process import VbusServer, find_server_binary
from hapticsim.vbus.testing import require_server_binary, vbus_control, vbus_server  # noqa: F401

pytestmark = pytest.mark.timeout(60)


def recv_n(bus: can.BusABC, n: int, timeout: float = 5.0) -> list[can.Message]:
    out: list[can.Message] = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        m = bus.recv(0.05)
        if m is not None:
            out.append(m)
    return out


def socketcand(port: int, channel: str = "can0") -> can.BusABC:
    return can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel=channel)


def fd_bus(port: int, channel: str = "can0", **kw: object) -> can.BusABC:
    return can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=port, channel=channel, **kw)


def same(a: can.Message, b: can.Message) -> bool:
    return (a.arbitration_id == b.arbitration_id and a.is_extended_id == b.is_extended_id
            and bytes(a.data) == bytes(b.data) and a.is_fd == b.is_fd and a.bitrate_switch == b.bitrate_switch)


CLASSIC = [
    can.Message(arbitration_id=0x123, data=[1, 2, 0x0A, 0xFF], is_extended_id=False),
    can.Message(arbitration_id=0x7FF, data=[], is_extended_id=False),
    can.Message(arbitration_id=0x1ABCDEF0, data=bytes(range(8)), is_extended_id=True),
]
FD = [
    can.Message(arbitration_id=0x321, data=bytes(range(64)), is_fd=True, bitrate_switch=True, is_extended_id=False),
    can.Message(arbitration_id=0x10000, data=bytes(12), is_fd=True, is_extended_id=True),
    can.Message(arbitration_id=0x001, data=b"\x55" * 5, is_fd=True, bitrate_switch=True, is_extended_id=False),
]


def test_unchanged_socketcand_interface_both_ways(vbus_server: VbusServer) -> None:
    a, b = socketcand(vbus_server.port), socketcand(vbus_server.port)
    try:
        for m in CLASSIC:
            a.send(m)
        got = recv_n(b, 3)
        assert len(got) == 3 and all(same(x, y) for x, y in zip(CLASSIC, got))
        assert got[0].timestamp > 1e9  # wall-clock seconds, as socketcand sends
        b.send(CLASSIC[2])
        back = recv_n(a, 1)
        assert len(back) == 1 and same(back[0], CLASSIC[2])
    finally:
        a.shutdown()
        b.shutdown()


def test_fd_plugin_both_ways_and_with_classic_clients(vbus_server: VbusServer) -> None:
    a, b = fd_bus(vbus_server.port), fd_bus(vbus_server.port)
    classic = socketcand(vbus_server.port)
    try:
        assert a.protocol == can.CanProtocol.CAN_FD
        for m in FD + CLASSIC:
            a.send(m)
        got = recv_n(b, 6)
        assert len(got) == 6 and all(same(x, y) for x, y in zip(FD + CLASSIC, got))
        b.send(FD[0])
        assert same(recv_n(a, 1)[0], FD[0])
        # The classic-only client sees the classic frames (and ignores fdframe elements it cannot parse).
        seen = recv_n(classic, 3)
        assert [m.arbitration_id for m in seen] == [m.arbitration_id for m in CLASSIC]
        classic.send(CLASSIC[0])
        assert same(recv_n(a, 1)[0], CLASSIC[0])
    finally:
        for bus in (a, b, classic):
            bus.shutdown()


def test_several_channels_are_separate_buses(vbus_server: VbusServer) -> None:
    a0, b0 = fd_bus(vbus_server.port, "can0"), fd_bus(vbus_server.port, "can0")
    a1, b1 = fd_bus(vbus_server.port, "can1"), socketcand(vbus_server.port, "can1")
    try:
        a0.send(can.Message(arbitration_id=0x10, data=b"\x00", is_extended_id=False))
        a1.send(can.Message(arbitration_id=0x11, data=b"\x01", is_extended_id=False))
        assert [m.arbitration_id for m in recv_n(b0, 1)] == [0x10]
        assert [m.arbitration_id for m in recv_n(b1, 1)] == [0x11]
        # Nothing crossed over: the next frame on can0 is the next one sent on can0.
        a0.send(can.Message(arbitration_id=0x12, data=b"", is_extended_id=False))
        assert [m.arbitration_id for m in recv_n(b0, 1)] == [0x12]
    finally:
        for bus in (a0, b0, a1, b1):
            bus.shutdown()


def test_receive_own_messages_is_the_loopback_option(vbus_server: VbusServer) -> None:
    a = fd_bus(vbus_server.port, receive_own_messages=True)
    b = fd_bus(vbus_server.port)
    try:
        a.send(FD[1])
        assert same(recv_n(a, 1)[0], FD[1])
        assert same(recv_n(b, 1)[0], FD[1])
    finally:
        a.shutdown()
        b.shutdown()


def test_unknown_channel_is_refused_with_the_reason(vbus_server: VbusServer) -> None:
    with pytest.raises(can.CanInitializationError, match="unknown channel 'nope'"):
        fd_bus(vbus_server.port, "nope")


def test_no_server_is_an_initialization_error() -> None:
    port = free_port_below_ephemeral_range()
    with pytest.raises(can.CanInitializationError, match=f"virtual bus 127.0.0.1:{port}"):
        fd_bus(port)


@pytest.fixture
def echo_node(vbus_server: VbusServer) -> Iterator[subprocess.Popen[bytes]]:
    binary = find_server_binary()
    assert binary is not None
    echo = binary.parent / "hapticsim-vbus-echo"
    if not echo.is_file():
        pytest.skip(f"{echo} is not built")
    proc = subprocess.Popen([str(echo), "--port", str(vbus_server.port)], stdout=subprocess.PIPE)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == b"ECHO_READY"
        yield proc
    finally:
        proc.terminate()
        proc.wait(5)
        if proc.stdout is not None:
            proc.stdout.close()


def test_python_can_and_cpp_transport_exchange_classic_and_fd(echo_node: subprocess.Popen[bytes],
                                                                vbus_server: VbusServer) -> None:
    """The C++ node answers every frame one identifier higher, so both directions are checked."""
    bus = fd_bus(vbus_server.port)
    try:
        for m in CLASSIC + FD:
            bus.send(m)
        got = recv_n(bus, 6)
        assert len(got) == 6
        for sent, back in zip(CLASSIC + FD, got):
            mask = 0x1FFFFFFF if sent.is_extended_id else 0x7FF
            assert back.arbitration_id == (sent.arbitration_id + 1) & mask
            assert bytes(back.data) == bytes(sent.data)
            assert back.is_fd == sent.is_fd and back.bitrate_switch == sent.bitrate_switch
            assert back.is_extended_id == sent.is_extended_id
    finally:
        bus.shutdown()


def free_port_below_ephemeral_range() -> int:
    """A free port under the kernel's ephemeral range (32768+), so nobody else's port-0 bind takes it while the
    server is down between the two runs."""
    for _ in range(200):
        port = random.randrange(20000, 32000)
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
                return port
            except OSError:
                continue
    raise RuntimeError("no free port in 20000..32000")


def test_server_restart_cpp_node_reconnects() -> None:
    require_server_binary()
    binary = find_server_binary()
    assert binary is not None
    echo = binary.parent / "hapticsim-vbus-echo"
    if not echo.is_file():
        pytest.skip(f"{echo} is not built")
    port = free_port_below_ephemeral_range()
    first = VbusServer(port=port).start()
    assert first.port == port
    proc = subprocess.Popen([str(echo), "--port", str(port)], stdout=subprocess.PIPE)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == b"ECHO_READY"
        first.stop()
        with VbusServer(port=port) as second:
            assert second.port == port
            assert proc.stdout.readline().strip() == b"ECHO_READY"  # reconnected by itself
            bus = fd_bus(port)
            try:
                with VbusControl("127.0.0.1", port) as ctl:
                    ctl.wait_for(lambda: len(ctl.nodes("can0")) == 2, what="both nodes on can0")
                bus.send(FD[0])
                got = recv_n(bus, 1)
                assert len(got) == 1 and got[0].arbitration_id == FD[0].arbitration_id + 1
            finally:
                bus.shutdown()
    finally:
        first.stop()
        proc.terminate()
        proc.wait(5)
        if proc.stdout is not None:
            proc.stdout.close()
