"""The python-can configuration of a real bus (`--device can`): interface, channel, bitrates, CAN FD.

    --can-interface socketcan --can-channel can0 --can-fd --can-bitrate 1000000 --can-data-bitrate 5000000

or the same as one string in HAPTICSIM_HIL_CAN ("interface=socketcan,channel=can0,fd=1,bitrate=1000000,
data_bitrate=5000000"); command-line options win. Without an interface and a channel the real-bus tests
skip with that reason. A bad value is an error naming the option, the value and what was expected: a bench
operator typing 1e6 or "5M" must learn it before the board is touched.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import can

ENV = "HAPTICSIM_HIL_CAN"
# The two profiles of DESIGN.md: classic CAN 1 Mbit/s, and CAN FD 1 Mbit/s arbitration + 5 Mbit/s data.
DEFAULT_BITRATE = 1_000_000
DEFAULT_DATA_BITRATE = 5_000_000
MAX_BITRATE = 1_000_000          # ISO 11898-1 arbitration phase
MAX_DATA_BITRATE = 12_000_000    # fastest FD data phase of common controllers (the STM32G4 FDCAN: 8-12 Mbit/s)


class CanConfigError(ValueError):
    """A configuration value that cannot be used; the message names where it came from."""


@dataclass(frozen=True)
class CanConfig:
    interface: str
    channel: str
    bitrate: int = DEFAULT_BITRATE
    data_bitrate: int = DEFAULT_DATA_BITRATE
    fd: bool = False

    @property
    def profile(self) -> str:
        return "fd" if self.fd else "classic"

    def bus_kwargs(self) -> dict[str, Any]:
        kw: dict[str, Any] = {"interface": self.interface, "channel": self.channel, "bitrate": self.bitrate}
        if self.fd:
            kw.update(fd=True, data_bitrate=self.data_bitrate)
        return kw

    def open_bus(self) -> can.BusABC:
        try:
            return can.Bus(**self.bus_kwargs())
        except (can.CanError, OSError, ValueError, ImportError) as e:
            raise CanConfigError(f"--device can: python-can could not open interface {self.interface!r} channel "
                                 f"{self.channel!r} ({self.describe()}): {e}") from e

    def describe(self) -> str:
        rates = f"{self.bitrate} / {self.data_bitrate} bit/s FD" if self.fd else f"{self.bitrate} bit/s classic"
        return f"{self.interface}:{self.channel}, {rates}"


def _int(source: str, key: str, raw: object, lo: int, hi: int) -> int:
    try:
        v = int(str(raw), 10)
    except ValueError:
        raise CanConfigError(f"{source}: {key} = {raw!r}: expected an integer in bit/s "
                             f"({lo}..{hi}), e.g. 1000000") from None
    if not lo <= v <= hi:
        raise CanConfigError(f"{source}: {key} = {v}: expected {lo}..{hi} bit/s")
    return v


def _bool(source: str, key: str, raw: object) -> bool:
    s = str(raw).strip().lower()
    if s in ("1", "true", "yes", "on"):
        return True
    if s in ("0", "false", "no", "off", ""):
        return False
    raise CanConfigError(f"{source}: {key} = {raw!r}: expected 1/0, true/false, yes/no or on/off")


def parse_env(text: str, source: str = ENV) -> dict[str, str]:
    """`key=value,key=value` -> dict; keys interface, channel, bitrate, data_bitrate, fd."""
    out: dict[str, str] = {}
    allowed = ("interface", "channel", "bitrate", "data_bitrate", "fd")
    for i, item in enumerate(p for p in text.split(",") if p.strip()):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep:
            raise CanConfigError(f"{source}: item {i} {item!r}: expected key=value")
        if key not in allowed:
            raise CanConfigError(f"{source}: item {i}: unknown key {key!r}: expected one of {', '.join(allowed)}")
        out[key] = value.strip()
    return out


def resolve(options: dict[str, object], env: str | None = None) -> CanConfig | None:
    """The configuration from command-line `options` (None = not given) over the environment string; None when
    no interface and channel are configured (the real-bus tests then skip)."""
    raw: dict[str, object] = dict(parse_env(env)) if env else {}
    src = {k: ENV for k in raw}
    for k, v in options.items():
        if v is not None and v is not False:
            raw[k] = v
            src[k] = "--can-" + k.replace("_", "-")
    iface, chan = raw.get("interface"), raw.get("channel")
    if not iface and not chan:
        return None
    if not iface or not chan:
        missing = "interface" if not iface else "channel"
        raise CanConfigError(f"--device can: {missing} is missing (--can-{missing} or {missing}= in {ENV}); "
                             "both an interface and a channel are needed")
    interface = str(iface)
    if interface == "udp_multicast":
        raise CanConfigError(f"{src['interface']}: interface 'udp_multicast': the bench never uses multicast; "
                             "expected a CAN interface (socketcan, pcan, kvaser, ...)")
    if interface not in can.VALID_INTERFACES:
        raise CanConfigError(f"{src['interface']}: interface {interface!r} is not a python-can interface "
                             f"(expected one of {', '.join(sorted(can.VALID_INTERFACES))})")
    fd = _bool(src.get("fd", "--can-fd"), "fd", raw.get("fd", False))
    bitrate = _int(src.get("bitrate", "default"), "bitrate", raw.get("bitrate", DEFAULT_BITRATE), 10_000, MAX_BITRATE)
    data_bitrate = _int(src.get("data_bitrate", "default"), "data_bitrate",
                        raw.get("data_bitrate", DEFAULT_DATA_BITRATE), 10_000, MAX_DATA_BITRATE)
    if fd and data_bitrate < bitrate:
        raise CanConfigError(f"{src.get('data_bitrate', 'default')}: data_bitrate = {data_bitrate} is below bitrate "
                             f"{bitrate}: expected the FD data phase at least as fast as arbitration")
    if not fd and "data_bitrate" in src and src["data_bitrate"] != "default":
        raise CanConfigError(f"{src['data_bitrate']}: data_bitrate = {data_bitrate} given for a classic bus: "
                             "expected --can-fd (fd=1) with it, or no data bitrate")
    return CanConfig(interface, str(chan), bitrate, data_bitrate, fd)


def from_pytest(config: Any) -> CanConfig | None:
    """`resolve` on the suite's --can-* options and HAPTICSIM_HIL_CAN."""
    opts = {"interface": config.getoption("--can-interface"), "channel": config.getoption("--can-channel"),
            "bitrate": config.getoption("--can-bitrate"), "data_bitrate": config.getoption("--can-data-bitrate"),
            "fd": config.getoption("--can-fd")}
    return resolve(opts, os.environ.get(ENV))
