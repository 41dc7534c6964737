"""The virtual bus's timing model seen from python-can: frame durations, arbitration, load, flooding."""

from __future__ import annotations

import time

import can
import pytest

from hapticsim.vbus.control import VbusControl
from hapticsim.vbus.server_process import VbusServer
from hapticsim.vbus.testing import vbus_control, vbus_server  # noqa: F401

pytestmark = pytest.mark.timeout(60)


def fd_bus(port: int, channel: str = "can0") -> can.BusABC:
    return can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=port, channel=channel)


def recv_n(bus: can.BusABC, n: int, timeout: float = 5.0, skip_id: int | None = None) -> list[can.Message]:
    out: list[can.Message] = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        m = bus.recv(0.05)
        if m is not None and m.arbitration_id != skip_id:
            out.append(m)
    return out


def worst_case_ns(m: can.Message, nominal: int, data_rate: int) -> int:
    """ISO 11898-1 frame length with worst-case stuffing, written out independently of the C++ model."""
    n = len(m.data)
    if not m.is_fd:
        stuffable = (54 if m.is_extended_id else 34) + 8 * n
        bits = stuffable + 13 + (stuffable - 1) // 4
        return bits * 1_000_000_000 // nominal
    arb = 36 if m.is_extended_id else 17
    dynamic = arb + 5 + 8 * n
    stuff_arb = (arb - 1) // 4
    stuff_data = (dynamic - 1) // 4 - stuff_arb
    field = 4 + (17 if n <= 16 else 21)
    # Stuff count and CRC with their fixed stuff bits, then the CRC delimiter, in the data phase.
    data_bits = 5 + 8 * n + stuff_data + field + 1 + field // 4 + 1
    nominal_bits = arb + stuff_arb + 12
    if not m.bitrate_switch:
        return (nominal_bits + data_bits) * 1_000_000_000 // nominal
    return nominal_bits * 1_000_000_000 // nominal + data_bits * 1_000_000_000 // data_rate


FRAMES = [
    can.Message(arbitration_id=0x100, data=bytes(8), is_extended_id=False),
    can.Message(arbitration_id=0x101, data=b"", is_extended_id=False),
    can.Message(arbitration_id=0x1000000, data=bytes(3), is_extended_id=True),
    can.Message(arbitration_id=0x102, data=bytes(64), is_fd=True, bitrate_switch=True, is_extended_id=False),
    can.Message(arbitration_id=0x103, data=bytes(20), is_fd=True, bitrate_switch=False, is_extended_id=False),
    can.Message(arbitration_id=0x1000001, data=bytes(12), is_fd=True, bitrate_switch=True, is_extended_id=True),
]


@pytest.mark.parametrize("channel,nominal,data_rate", [("can0", 1_000_000, 5_000_000), ("can1", 500_000, 2_000_000)])
def test_frame_durations_match_the_formulas(vbus_server: VbusServer, vbus_control: VbusControl, channel: str,
                                            nominal: int, data_rate: int) -> None:
    vbus_control.config(channel, stuffing="worst", window_ms=600_000)
    a, b = fd_bus(vbus_server.port, channel), fd_bus(vbus_server.port, channel)
    try:
        for m in FRAMES:
            a.send(m)
        got = recv_n(b, len(FRAMES))
        assert len(got) == len(FRAMES)
        stats = vbus_control.stats(channel)
        expected = [worst_case_ns(m, nominal, data_rate) for m in FRAMES]
        assert stats["busy_ns"] == sum(expected)
        assert stats["frames"] == len(FRAMES)
        # The load over the (long) window is exactly the bus time used.
        assert stats["load"] == pytest.approx(sum(expected) / 600e9, rel=1e-5)
        ids = vbus_control.ids(channel)
        for m, ns in zip(FRAMES, expected):
            key = f"{m.arbitration_id:08X}" if m.is_extended_id else f"{m.arbitration_id:03X}"
            assert ids[key]["busy_ns"] == ns
            assert ids[key]["frames"] == 1
    finally:
        a.shutdown()
        b.shutdown()


def test_pending_frames_arbitrate_by_identifier(vbus_server: VbusServer, vbus_control: VbusControl) -> None:
    senders = [fd_bus(vbus_server.port) for _ in range(4)]
    rx = fd_bus(vbus_server.port)
    ids = [0x300, 0x100, 0x1FFFFFFF, 0x200]
    try:
        vbus_control.config("can0", stuffing="worst")
        vbus_control.pause("can0")
        for bus, ident in zip(senders, ids):
            bus.send(can.Message(arbitration_id=ident, data=bytes(8), is_extended_id=ident > 0x7FF))
        vbus_control.wait_for(lambda: vbus_control.stats("can0")["pending"] == 4, what="4 frames pending")
        vbus_control.resume("can0")
        got = recv_n(rx, 4)
        assert [m.arbitration_id for m in got] == [0x100, 0x200, 0x300, 0x1FFFFFFF]
        # Back to back on the bus: each ends one frame duration after the previous one (model time, in us).
        for prev, cur in zip(got, got[1:]):
            gap_ns = round((cur.timestamp - prev.timestamp) * 1e9)
            assert abs(gap_ns - worst_case_ns(cur, 1_000_000, 5_000_000)) <= 2000
    finally:
        for bus in (*senders, rx):
            bus.shutdown()


def test_flooded_bus_delays_low_priority_frames(vbus_server: VbusServer, vbus_control: VbusControl) -> None:
    tx, rx = fd_bus(vbus_server.port), fd_bus(vbus_server.port)
    try:
        vbus_control.config("can0", window_ms=100)
        vbus_control.babble("can0", 0x100)
        vbus_control.wait_for(lambda: float(vbus_control.stats("can0")["load"]) > 0.9, what="babbling bus load > 0.9")
        tx.send(can.Message(arbitration_id=0x050, data=b"\x01", is_extended_id=False))
        tx.send(can.Message(arbitration_id=0x200, data=b"\x02", is_extended_id=False))
        high = recv_n(rx, 1, skip_id=0x100)
        assert [m.arbitration_id for m in high] == [0x050]  # a higher priority still wins arbitration
        vbus_control.wait_for(lambda: int(vbus_control.stats("can0")["babbled"]) > 2000, what="2000 babble frames")
        assert vbus_control.stats("can0")["pending"] == 1  # 0x200 is still waiting
        vbus_control.babble_off("can0")
        low = recv_n(rx, 1, skip_id=0x100)
        assert [m.arbitration_id for m in low] == [0x200]
        per_id = vbus_control.ids("can0")
        assert per_id["100"]["frames"] > 2000
    finally:
        tx.shutdown()
        rx.shutdown()
