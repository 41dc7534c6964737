"""Client for the virtual bus's ``vbus_*`` control commands (fault injection, node states, statistics).

Usable from pytest::

    ctl = VbusControl("127.0.0.1", port)
    ctl.fault("can0", "drop", p=0.5)
    ctl.stats("can0")["load"]
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable
from typing import Any

from hapticsim.vbus.wire import ElementReader

Value = int | float | str


class VbusError(RuntimeError):
    """The server answered ``< error ... >``."""


def _value(text: str) -> Value:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class VbusControl:
    """One control connection (it never opens a channel, so it is not a node of any bus)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 29536, timeout: float = 5.0) -> None:
        self._sock = socket.create_connection((host, port), timeout=timeout)
        self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._reader = ElementReader()
        self._pending: list[str] = []
        hello = self._next_element()
        if hello != "hi":
            raise VbusError(f"server {host}:{port} greeted with '<{hello}>', expected '< hi >'")

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> VbusControl:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _next_element(self) -> str:
        while not self._pending:
            data = self._sock.recv(65536)
            if not data:
                raise VbusError("the virtual bus closed the control connection")
            self._reader.feed(data)
            self._pending.extend(self._reader.elements())
        return self._pending.pop(0)

    def command(self, text: str) -> str:
        """Send ``< text >`` and return the reply's inner text; raises VbusError for ``< error ... >``."""
        self._sock.sendall(f"< {text} >".encode("ascii"))
        while True:
            reply = self._next_element()
            if reply.startswith(("frame ", "fdframe ")):
                continue  # not ours: a control connection has no channel, but be tolerant
            if reply.startswith("error"):
                raise VbusError(f"'{text}': {reply[6:]}")
            return reply

    # --- faults -----------------------------------------------------------------------------------------
    def fault(self, channel: str, kind: str, *flags: str, **params: Any) -> None:
        """``vbus_fault CHANNEL KIND k=v ...``: kind is drop, corrupt, duplicate, delay, reorder, filter, cut,
        uncut, babble or clear (see host/vbus/README.md)."""
        args = " ".join([*flags, *(f"{k}={_fmt(v)}" for k, v in params.items())])
        self.command(f"vbus_fault {channel} {kind} {args}".rstrip())

    def clear_faults(self, channel: str) -> None:
        self.fault(channel, "clear")

    def cut(self, channel: str, *, port: int | None = None, node: int | None = None, cut: bool = True) -> None:
        target = {"port": port} if port is not None else {"node": node}
        self.fault(channel, "cut" if cut else "uncut", **target)

    def babble(self, channel: str, arbitration_id: int, *, length: int = 8, period_us: int = 0,
               extended: bool = False, fd: bool = False) -> None:
        self.fault(channel, "babble", id=hex(arbitration_id), len=length, period_us=period_us, ext=extended, fd=fd)

    def babble_off(self, channel: str) -> None:
        self.fault(channel, "babble", "off")

    def set_node(self, channel: str, *, port: int | None = None, node: int | None = None, tec: int | None = None,
                 rec: int | None = None, busoff: bool = False, recover: bool = False) -> None:
        parts = [f"port={port}" if port is not None else f"node={node}"]
        if tec is not None:
            parts.append(f"tec={tec}")
        if rec is not None:
            parts.append(f"rec={rec}")
        if busoff:
            parts.append("busoff")
        if recover:
            parts.append("recover")
        self.command(f"vbus_node {channel} {' '.join(parts)}")

    # --- configuration ----------------------------------------------------------------------------------
    def config(self, channel: str, **params: Any) -> None:
        """``vbus_config``: bitrate, data_bitrate, stuffing (exact|worst|none), seed, auto_recover, restart_us."""
        args = " ".join(f"{k}={_fmt(v)}" for k, v in params.items())
        self.command(f"vbus_config {channel} {args}")

    def pause(self, channel: str) -> None:
        self.command(f"vbus_pause {channel}")

    def resume(self, channel: str) -> None:
        self.command(f"vbus_resume {channel}")

    def reset_stats(self, channel: str) -> None:
        self.command(f"vbus_reset {channel}")

    # --- reports ----------------------------------------------------------------------------------------
    def channels(self) -> list[str]:
        return self.command("vbus_channels").split()[1:]

    def stats(self, channel: str) -> dict[str, Value]:
        """Bus totals and the load over the last second (``load``, a fraction 0..1)."""
        parts = self.command(f"vbus_stats {channel}").split()[2:]
        return {k: _value(v) for k, v in (p.split("=", 1) for p in parts)}

    def ids(self, channel: str) -> dict[str, dict[str, Value]]:
        """Per identifier (hex text, 3 digits standard, 8 extended): totals and the last second's load."""
        out: dict[str, dict[str, Value]] = {}
        for item in self.command(f"vbus_ids {channel}").split()[2:]:
            fields = dict(p.split("=", 1) for p in item.split(","))
            ident = fields.pop("id")
            out[ident] = {k: _value(v) for k, v in fields.items()}
        return out

    def nodes(self, channel: str) -> list[dict[str, Value]]:
        out = []
        for item in self.command(f"vbus_nodes {channel}").split()[2:]:
            out.append({k: _value(v) for k, v in (p.split("=", 1) for p in item.split(","))})
        return out

    def node(self, channel: str, port: int) -> dict[str, Value]:
        for n in self.nodes(channel):
            if n["port"] == port:
                return n
        raise VbusError(f"no node of {channel} has TCP port {port}")

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 5.0, what: str = "condition") -> None:
        """Poll ``predicate`` until true; raise TimeoutError naming ``what`` after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError(f"virtual bus: {what} not reached within {timeout} s")
            time.sleep(0.002)
