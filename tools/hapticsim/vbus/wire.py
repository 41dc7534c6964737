"""The socketcand text elements the project uses (see host/transport/include/transport/socketcand_codec.hpp).

Classic frames: ``< send ID DLC B0 B1 ... >`` and ``< frame ID SEC.USEC HEX >``; CAN FD (project extension):
``< fdsend ID FLAGS LEN HEX >`` and ``< fdframe ID SEC.USEC FLAGS HEX >`` with FLAGS 0x1 = BRS, 0x2 = ESI.
An ID of 3 hex digits is an 11-bit identifier, 8 digits a 29-bit one.
"""

from __future__ import annotations

from dataclasses import dataclass

WIRE_BRS = 0x1
WIRE_ESI = 0x2
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


class ElementReader:
    """Splits a byte stream into the inner text of ``< ... >`` elements; text outside elements is discarded."""

    def __init__(self, max_element: int = 4096) -> None:
        self._buf = bytearray()
        self._max = max_element
        self.discarded = 0

    def feed(self, data: bytes | bytearray | memoryview) -> None:
        self._buf += data

    def elements(self) -> list[str]:
        """Every complete element buffered so far (one scan, one trim of the buffer at the end)."""
        out: list[str] = []
        buf = self._buf
        pos = 0
        n = len(buf)
        while pos < n:
            start = buf.find(b"<", pos)
            if start < 0:
                self.discarded += n - pos
                pos = n
                break
            self.discarded += start - pos
            end = buf.find(b">", start + 1)
            if end < 0:
                if n - start > self._max:
                    self.discarded += n - start
                    pos = n
                else:
                    pos = start
                break
            nested = buf.find(b"<", start + 1, end)
            if nested >= 0:
                self.discarded += nested - start
                pos = nested
                continue
            out.append(buf[start + 1:end].decode("ascii", "replace").strip())
            pos = end + 1
        del buf[:pos]
        return out


@dataclass
class WireFrame:
    """One frame as carried by the text protocol (timestamp in seconds since the epoch, 0 when sending)."""

    arbitration_id: int
    data: bytes
    is_extended_id: bool = False
    is_fd: bool = False
    bitrate_switch: bool = False
    error_state_indicator: bool = False
    timestamp: float = 0.0


def _id_text(frame: WireFrame) -> str:
    if frame.is_extended_id:
        if not 0 <= frame.arbitration_id <= 0x1FFFFFFF:
            raise ValueError(f"extended arbitration_id {frame.arbitration_id:#x}: expected 0..0x1FFFFFFF")
        return f"{frame.arbitration_id:08X}"
    if not 0 <= frame.arbitration_id <= 0x7FF:
        raise ValueError(f"standard arbitration_id {frame.arbitration_id:#x}: expected 0..0x7FF")
    return f"{frame.arbitration_id:03X}"


def format_send(frame: WireFrame) -> str:
    """The element a client sends for ``frame`` (classic ``send`` or FD ``fdsend``)."""
    ident = _id_text(frame)
    n = len(frame.data)
    if frame.is_fd:
        if n not in FD_LENGTHS:
            raise ValueError(f"CAN FD data length {n}: expected one of {FD_LENGTHS}")
        flags = (WIRE_BRS if frame.bitrate_switch else 0) | (WIRE_ESI if frame.error_state_indicator else 0)
        return f"< fdsend {ident} {flags:X} {n:X} {frame.data.hex().upper()} >"
    if n > 8:
        raise ValueError(f"classic CAN data length {n}: expected 0..8 (use is_fd for more)")
    body = "".join(f" {b:02X}" for b in frame.data)
    return f"< send {ident} {n:X}{body} >"


def format_frame(frame: WireFrame) -> str:
    """The element the server sends for ``frame`` (used by fake peers in tests)."""
    sec = int(frame.timestamp)
    usec = int(round((frame.timestamp - sec) * 1e6))
    ident = _id_text(frame)
    if frame.is_fd:
        flags = (WIRE_BRS if frame.bitrate_switch else 0) | (WIRE_ESI if frame.error_state_indicator else 0)
        return f"< fdframe {ident} {sec}.{usec:06d} {flags:X} {frame.data.hex().upper()} >"
    return f"< frame {ident} {sec}.{usec:06d} {frame.data.hex().upper()} >"


def parse_frame(inner: str) -> WireFrame | None:
    """Parse the inner text of a ``frame``/``fdframe`` element; None if it is another element."""
    parts = inner.split(" ")
    kind = parts[0]
    if kind not in ("frame", "fdframe"):
        return None
    fd = kind == "fdframe"
    need = 4 if fd else 3
    if len(parts) < need:
        raise ValueError(f"element '<{inner}>': expected {kind} ID SEC.USEC{' FLAGS' if fd else ''} [HEX]")
    ident = parts[1]
    if len(ident) not in (3, 8):
        raise ValueError(f"element '<{inner}>': identifier '{ident}' must have 3 or 8 hex digits")
    flags = int(parts[3], 16) if fd else 0
    hexdata = "".join(parts[need:])
    return WireFrame(
        arbitration_id=int(ident, 16),
        data=bytes.fromhex(hexdata),
        is_extended_id=len(ident) == 8,
        is_fd=fd,
        bitrate_switch=bool(flags & WIRE_BRS),
        error_state_indicator=bool(flags & WIRE_ESI),
        timestamp=float(parts[2]),
    )
