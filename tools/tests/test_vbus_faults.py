"""Every fault the virtual bus injects, switched at run time through the control client."""

from __future__ import annotations

import time
from collections.abc import Iterator

import can
import pytest

from hapticsim.vbus.control import VbusControl, VbusError
from hapticsim.vbus.python_can_plugin import VirtualBusFd
from hapticsim.vbus.server_process import VbusServer
from hapticsim.vbus.testing import vbus_control, vbus_server  # noqa: F401

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def pair(vbus_server: VbusServer) -> Iterator[tuple[VirtualBusFd, VirtualBusFd]]:
    a = VirtualBusFd("can0", port=vbus_server.port)
    b = VirtualBusFd("can0", port=vbus_server.port)
    yield a, b
    a.shutdown()
    b.shutdown()


def msg(ident: int, data: bytes = b"\x00", fd: bool = False) -> can.Message:
    return can.Message(arbitration_id=ident, data=data, is_extended_id=False, is_fd=fd)


def recv_n(bus: can.BusABC, n: int, timeout: float = 5.0) -> list[can.Message]:
    out: list[can.Message] = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        m = bus.recv(0.05)
        if m is not None:
            out.append(m)
    return out


def ids(msgs: list[can.Message]) -> list[int]:
    return [m.arbitration_id for m in msgs]


def test_drop_with_filter(pair: tuple[VirtualBusFd, VirtualBusFd], vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.fault("can0", "drop", p=1.0)
    vbus_control.fault("can0", "filter", id=0x100, mask=0x7FF)
    a.send(msg(0x100))
    a.send(msg(0x101))
    assert ids(recv_n(b, 1)) == [0x101]  # the dropped frame never arrives, the next one does
    s = vbus_control.stats("can0")
    assert s["dropped"] == 1 and s["frames"] == 2


def test_corruption_is_a_lost_frame_and_error_counts(pair: tuple[VirtualBusFd, VirtualBusFd],
                                                     vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.fault("can0", "corrupt", p=1.0)
    for i in range(3):
        a.send(msg(0x200 + i))
    vbus_control.wait_for(lambda: vbus_control.stats("can0")["errors"] == 3, what="3 error frames")
    vbus_control.clear_faults("can0")
    a.send(msg(0x7))
    assert ids(recv_n(b, 1)) == [0x7]
    s = vbus_control.stats("can0")
    assert s["lost_corrupt"] == 3
    assert vbus_control.node("can0", a.local_port)["tec"] == 3 * 8 - 1  # +8 per error, -1 for the good frame
    assert vbus_control.node("can0", b.local_port)["rec"] == 3 - 1


def test_retransmitted_corruption_goes_error_passive_bus_off_and_recovers(
        pair: tuple[VirtualBusFd, VirtualBusFd], vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.fault("can0", "corrupt", p=1.0, retransmit=1)
    a.send(msg(0x123))
    vbus_control.wait_for(lambda: vbus_control.node("can0", a.local_port)["busoff_count"] == 1, what="bus off")
    assert vbus_control.stats("can0")["errors"] == 32  # TEC 8 x 32 = 256 > 255
    vbus_control.clear_faults("can0")
    # Auto recovery after 128 x 11 recessive bits; then the node works again.
    vbus_control.wait_for(lambda: vbus_control.node("can0", a.local_port)["state"] == "active", what="recovery")
    a.send(msg(0x124))
    assert ids(recv_n(b, 1)) == [0x124]


def test_duplicate(pair: tuple[VirtualBusFd, VirtualBusFd], vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.fault("can0", "duplicate", p=1.0)
    a.send(msg(0x55, b"\x01\x02"))
    vbus_control.wait_for(lambda: vbus_control.stats("can0")["duplicated"] == 1, what="the duplicate")
    vbus_control.clear_faults("can0")
    a.send(msg(0x56))
    got = recv_n(b, 3)
    assert ids(got) == [0x55, 0x55, 0x56]
    assert bytes(got[0].data) == bytes(got[1].data) == b"\x01\x02"


def test_delay_is_a_lower_bound_on_the_arrival_time(pair: tuple[VirtualBusFd, VirtualBusFd],
                                                    vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.fault("can0", "delay", us=80_000, jitter_us=10_000)
    sent_at = time.time()
    for i in range(5):
        a.send(msg(0x300 + i))
    got = recv_n(b, 5)
    assert ids(got) == [0x300 + i for i in range(5)]  # late, but in order
    assert got[0].timestamp - sent_at >= 0.080


def test_reorder_is_a_gateway_swap(pair: tuple[VirtualBusFd, VirtualBusFd], vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.fault("can0", "reorder", p=1.0, hold_us=1_000_000)
    for i in (1, 2, 3, 4):
        a.send(msg(i))
    assert ids(recv_n(b, 4)) == [2, 1, 4, 3]
    assert vbus_control.stats("can0")["reordered"] == 2


def test_cut_client_neither_sends_nor_receives(pair: tuple[VirtualBusFd, VirtualBusFd],
                                                vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.cut("can0", port=b.local_port)
    a.send(msg(0x10))  # b is unplugged: it misses this
    b.send(msg(0x11))  # and this never reaches the bus
    vbus_control.wait_for(lambda: vbus_control.stats("can0")["frames"] == 1, what="a's frame on the bus")
    vbus_control.wait_for(lambda: vbus_control.node("can0", b.local_port)["queue_drops"] == 1, what="b refused")
    vbus_control.cut("can0", port=b.local_port, cut=False)
    a.send(msg(0x12))
    b.send(msg(0x13))
    assert ids(recv_n(b, 1)) == [0x12]
    assert ids(recv_n(a, 1)) == [0x13]


def test_error_passive_node_sets_esi_and_bus_off_node_is_silent(
        pair: tuple[VirtualBusFd, VirtualBusFd], vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.config("can0", auto_recover=0)
    vbus_control.set_node("can0", port=a.local_port, tec=200)
    assert vbus_control.node("can0", a.local_port)["state"] == "passive"
    a.send(msg(0x20, bytes(12), fd=True))
    got = recv_n(b, 1)
    assert ids(got) == [0x20] and got[0].error_state_indicator
    vbus_control.set_node("can0", port=a.local_port, busoff=True)
    assert vbus_control.node("can0", a.local_port)["state"] == "busoff"
    a.send(msg(0x21))
    b.send(msg(0x22))
    vbus_control.wait_for(lambda: vbus_control.node("can0", a.local_port)["queue_drops"] == 1, what="0x21 refused")
    vbus_control.wait_for(lambda: vbus_control.stats("can0")["frames"] == 2, what="b's 0x22 on the bus")
    assert recv_n(a, 1, timeout=0.2) == []  # a bus-off node hears nothing (0x22 was on the bus already)
    vbus_control.set_node("can0", port=a.local_port, recover=True)
    a.send(msg(0x23))
    assert ids(recv_n(b, 1)) == [0x23]  # 0x21 was refused while bus off


def test_babbling_node_at_a_chosen_priority(pair: tuple[VirtualBusFd, VirtualBusFd], vbus_control: VbusControl) -> None:
    a, b = pair
    vbus_control.babble("can0", 0x080, length=8, period_us=200)  # one frame every 200 us
    vbus_control.wait_for(lambda: vbus_control.stats("can0")["babbled"] >= 20, what="babble frames")
    vbus_control.babble_off("can0")
    got = recv_n(b, 20)
    assert ids(got) == [0x080] * 20
    assert all(len(m.data) == 8 for m in got)


def test_bad_fault_commands_say_what_is_wrong(vbus_control: VbusControl) -> None:
    with pytest.raises(VbusError, match=r"key 'p' value '7': expected a probability 0..1"):
        vbus_control.fault("can0", "drop", p=7)
    with pytest.raises(VbusError, match=r"key 'channel' value 'can9': expected one of can0,can1"):
        vbus_control.fault("can9", "drop", p=0.1)
    with pytest.raises(VbusError, match=r"key 'port' value '1'"):
        vbus_control.cut("can0", port=1)
