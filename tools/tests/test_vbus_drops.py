"""The virtual bus reports every frame it drops: to the sender (``< error send ... frame dropped >``), in its
statistics, and through the python-can plugin (``tx_dropped``, a warning on ``can.hapticsim_vbus``)."""

from __future__ import annotations

import logging
import time

import can
import pytest

from hapticsim.vbus.control import VbusControl
from hapticsim.vbus.server_process import VbusServer
from hapticsim.vbus.testing import require_server_binary, vbus_control, vbus_server  # noqa: F401

pytestmark = pytest.mark.timeout(60)

QUEUE = 1024  # the bus's default transmit queue per node (hapticsim-vbus --queue)
BURST = 2000


def fd_bus(port: int) -> can.BusABC:
    return can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=port, channel="can0")


def drain(bus: can.BusABC, quiet: float = 0.5, limit: float = 20.0) -> int:
    """Frames received until none came for `quiet` seconds."""
    n = 0
    last = time.monotonic()
    end = last + limit
    while time.monotonic() - last < quiet and time.monotonic() < end:
        if bus.recv(0.05) is not None:
            n += 1
            last = time.monotonic()
    return n


def test_a_burst_beyond_the_queue_is_reported_to_the_sender_frame_by_frame(
        vbus_server: VbusServer, vbus_control: VbusControl, caplog: pytest.LogCaptureFixture) -> None:
    a, b = fd_bus(vbus_server.port), fd_bus(vbus_server.port)
    try:
        vbus_control.pause("can0")  # nothing leaves a's queue: the burst overflows it exactly
        for i in range(BURST):
            a.send(can.Message(arbitration_id=0x100 + i % 0x100, data=i.to_bytes(8, "little"), is_extended_id=False))
        with caplog.at_level(logging.WARNING, logger="can.hapticsim_vbus"):
            a.sync()
        assert a.tx_dropped == BURST - QUEUE
        assert "transmit queue full" in caplog.text and "frame dropped" in caplog.text
        assert vbus_control.stats("can0")["queue_drops"] == BURST - QUEUE
        assert vbus_control.node("can0", a.local_port)["queue_drops"] == BURST - QUEUE
        vbus_control.resume("can0")
        assert drain(b) == QUEUE  # what was not reported dropped arrived
        assert b.tx_dropped == 0 and b.rx_dropped == 0
    finally:
        a.shutdown()
        b.shutdown()


def test_an_unpaused_burst_loses_nothing_unreported(vbus_server: VbusServer, vbus_control: VbusControl) -> None:
    a, b = fd_bus(vbus_server.port), fd_bus(vbus_server.port)
    try:
        for i in range(BURST):
            a.send(can.Message(arbitration_id=0x200, data=i.to_bytes(8, "little"), is_extended_id=False))
        a.sync()
        got = drain(b)
        assert got + a.tx_dropped == BURST
        assert vbus_control.stats("can0")["queue_drops"] == a.tx_dropped
    finally:
        a.shutdown()
        b.shutdown()


def test_a_cut_node_is_told_its_frames_are_dropped(vbus_server: VbusServer, vbus_control: VbusControl) -> None:
    a = fd_bus(vbus_server.port)
    try:
        vbus_control.cut("can0", port=a.local_port)
        a.send(can.Message(arbitration_id=0x7FF, data=b"\x01", is_extended_id=False))
        a.sync()
        assert a.tx_dropped == 1
    finally:
        a.shutdown()
