"""The `--device can` configuration path, exercised without hardware.

These tests run for every --device: they parse the real-bus configuration and open it on python-can's
`virtual` interface (an in-process loop between two Bus objects). That is NOT a real board: it proves the
options, the environment string, their errors and the bus the bench would open, not the board.
"""
from __future__ import annotations

import itertools

import can
import pytest

from hapticsim import protocol as P

from .can_config import CanConfig, CanConfigError, resolve
from .host_driver import HostDriver

_CHANNELS = itertools.count()


def _opts(**kw: object) -> dict[str, object]:
    base: dict[str, object] = {"interface": None, "channel": None, "bitrate": None, "data_bitrate": None, "fd": False}
    base.update(kw)
    return base


def test_not_configured_means_skip_not_error() -> None:
    assert resolve(_opts()) is None
    assert resolve(_opts(), "") is None


def test_options_override_the_environment_string() -> None:
    cfg = resolve(_opts(channel="can1", bitrate="500000"),
                  "interface=socketcan,channel=can0,fd=1,bitrate=1000000,data_bitrate=2000000")
    assert cfg == CanConfig("socketcan", "can1", 500_000, 2_000_000, True)
    assert cfg.profile == "fd"
    assert cfg.bus_kwargs() == {"interface": "socketcan", "channel": "can1", "bitrate": 500_000, "fd": True,
                                "data_bitrate": 2_000_000}
    classic = resolve(_opts(interface="pcan", channel="PCAN_USBBUS1"))
    assert classic is not None and classic.profile == "classic" and "data_bitrate" not in classic.bus_kwargs()


@pytest.mark.parametrize("opts,env,words", [
    (_opts(interface="socketcan"), None, ["channel is missing"]),
    (_opts(channel="can0"), None, ["interface is missing"]),
    (_opts(interface="nosuchbus", channel="x"), None, ["'nosuchbus'", "not a python-can interface", "socketcan"]),
    (_opts(interface="udp_multicast", channel="x"), None, ["never uses multicast"]),
    (_opts(interface="virtual", channel="x", bitrate="1e6"), None, ["--can-bitrate", "'1e6'", "integer"]),
    (_opts(interface="virtual", channel="x", bitrate="2000000"), None, ["--can-bitrate", "2000000", "10000..1000000"]),
    (_opts(interface="virtual", channel="x", fd=True, data_bitrate="500000"), None,
     ["--can-data-bitrate", "500000", "below bitrate 1000000"]),
    (_opts(interface="virtual", channel="x", data_bitrate="5000000"), None, ["classic bus", "--can-fd"]),
    (_opts(), "interface=virtual,channel", ["HAPTICSIM_HIL_CAN", "item 1", "key=value"]),
    (_opts(), "interface=virtual,chanel=x", ["HAPTICSIM_HIL_CAN", "item 1", "'chanel'"]),
    (_opts(), "interface=virtual,channel=x,fd=maybe", ["HAPTICSIM_HIL_CAN", "fd", "'maybe'"]),
], ids=["no-channel", "no-interface", "unknown-interface", "multicast", "bitrate-not-int", "bitrate-range",
        "data-below-arbitration", "data-bitrate-classic", "env-no-equals", "env-unknown-key", "env-bad-bool"])
def test_bad_configuration_is_a_clear_error(opts: dict[str, object], env: str | None, words: list[str]) -> None:
    with pytest.raises(CanConfigError) as e:
        resolve(opts, env)
    for w in words:
        assert w in str(e.value)


@pytest.mark.parametrize("fd", [False, True], ids=["classic", "fd"])
def test_configured_bus_carries_protocol_frames_on_pythoncan_virtual_not_a_real_board(fd: bool) -> None:
    """The bus the bench opens from the configuration carries the host's protocol frames (classic: 8-byte
    frames; FD: with the bit-rate switch) to a second node on the same python-can `virtual` channel."""
    chan = f"hil-cfg-{next(_CHANNELS)}"
    cfg = resolve(_opts(interface="virtual", channel=chan, fd=fd, bitrate="1000000",
                        data_bitrate="5000000" if fd else None))
    assert cfg is not None
    bus = cfg.open_bus()
    peer = can.Bus(interface="virtual", channel=chan)
    host = HostDriver(bus, cfg.profile)
    try:
        host.send(P.IdentityRequest(version_major=P.PROTOCOL_VERSION[0], version_minor=P.PROTOCOL_VERSION[1]))
        got = peer.recv(timeout=5.0)
        assert got is not None, "no frame on the virtual channel"
        assert got.arbitration_id == P.IdentityRequest.ID
        assert bool(got.is_fd) == fd and bool(got.bitrate_switch) == fd
        assert len(got.data) <= (64 if fd else 8)
        # And the other way: a frame from the peer reaches the host's receive path (a real board would answer).
        peer.send(can.Message(arbitration_id=0x7FF, data=b"\x00", is_extended_id=False))
        host.wait_until(lambda: host.frames_rx >= 1, 5.0, "a frame from the virtual peer")
    finally:
        host.close()
        bus.shutdown()
        peer.shutdown()


def test_unopenable_interface_names_the_configuration() -> None:
    # socketcan on a machine without AF_CAN (CI has none) or on a missing channel: the error says what was tried.
    cfg = CanConfig("socketcan", "hilnosuchcan9", 1_000_000, 5_000_000, True)
    try:
        bus = cfg.open_bus()
    except CanConfigError as e:
        assert "socketcan" in str(e) and "hilnosuchcan9" in str(e) and "1000000 / 5000000" in str(e)
    else:   # a machine with SocketCAN and such a device: nothing to check
        bus.shutdown()
