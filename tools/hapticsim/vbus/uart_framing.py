"""The UART framing between the firmware (UART0 under QEMU) and the virtual bus (see UART_FRAMING.md).

One packet per CAN frame::

    type_flags u8 | can_id u32 little-endian | length u8 | data (length bytes) | crc u16 big-endian

type_flags: high nibble = packet type (0 = CAN frame; others reserved and dropped), low nibble = flags
(bit 0 extended id, bit 1 FD, bit 2 BRS, bit 3 ESI). The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no
reflection, no final xor) over every byte before it. The packet is COBS-encoded and followed by one 0x00.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

from hapticsim.vbus.wire import FD_LENGTHS, WireFrame

PACKET_CAN_FRAME = 0x0
FLAG_EXTENDED = 0x1
FLAG_FD = 0x2
FLAG_BRS = 0x4
FLAG_ESI = 0x8
MAX_PACKET = 1 + 4 + 1 + 64 + 2
MAX_ENCODED = MAX_PACKET + MAX_PACKET // 254 + 1


def crc16_ccitt_false(data: bytes, crc: int = 0xFFFF) -> int:
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing: the result has no zero byte (the delimiter is added by the caller)."""
    out = bytearray([0])
    code_at = 0
    code = 1
    for b in data:
        if b == 0:
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
            continue
        out.append(b)
        code += 1
        if code == 0xFF:
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
    out[code_at] = code
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Inverse of cobs_encode; raises ValueError on a zero byte or a code running past the end."""
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ValueError(f"COBS: zero byte at offset {i} inside a packet")
        end = i + code
        if end > n:
            raise ValueError(f"COBS: code {code} at offset {i} runs past the packet end ({n} bytes)")
        out += data[i + 1:end]
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


def encode_packet(frame: WireFrame) -> bytes:
    """The bytes written to the UART for one frame: COBS(packet) + 0x00."""
    n = len(frame.data)
    if frame.is_fd and n not in FD_LENGTHS:
        raise ValueError(f"FD length {n}: expected one of {FD_LENGTHS}")
    if not frame.is_fd and n > 8:
        raise ValueError(f"classic length {n}: expected 0..8")
    limit = 0x1FFFFFFF if frame.is_extended_id else 0x7FF
    if not 0 <= frame.arbitration_id <= limit:
        raise ValueError(f"can_id {frame.arbitration_id:#x}: expected 0..{limit:#x}")
    flags = ((FLAG_EXTENDED if frame.is_extended_id else 0) | (FLAG_FD if frame.is_fd else 0)
             | (FLAG_BRS if frame.bitrate_switch else 0) | (FLAG_ESI if frame.error_state_indicator else 0))
    body = struct.pack("<BIB", (PACKET_CAN_FRAME << 4) | flags, frame.arbitration_id, n) + bytes(frame.data)
    return cobs_encode(body + struct.pack(">H", crc16_ccitt_false(body))) + b"\x00"


def decode_packet(packet: bytes) -> WireFrame:
    """Decode one COBS packet (without its 0x00 delimiter); ValueError says what is wrong."""
    raw = cobs_decode(packet)
    if len(raw) < 8:
        raise ValueError(f"packet of {len(raw)} bytes: expected at least 8 (header 6 + CRC 2)")
    body, crc = raw[:-2], struct.unpack(">H", raw[-2:])[0]
    want = crc16_ccitt_false(body)
    if crc != want:
        raise ValueError(f"CRC {crc:#06x}: expected {want:#06x}")
    type_flags, can_id, n = struct.unpack("<BIB", body[:6])
    if type_flags >> 4 != PACKET_CAN_FRAME:
        raise ValueError(f"packet type {type_flags >> 4}: expected 0 (CAN frame)")
    if len(body) - 6 != n:
        raise ValueError(f"length field {n}: packet carries {len(body) - 6} data bytes")
    fd = bool(type_flags & FLAG_FD)
    ext = bool(type_flags & FLAG_EXTENDED)
    if (fd and n not in FD_LENGTHS) or (not fd and n > 8):
        raise ValueError(f"length {n}: not valid for a {'FD' if fd else 'classic'} frame")
    if can_id > (0x1FFFFFFF if ext else 0x7FF):
        raise ValueError(f"can_id {can_id:#x}: out of range for {'an extended' if ext else 'a standard'} id")
    return WireFrame(arbitration_id=can_id, data=bytes(body[6:]), is_extended_id=ext, is_fd=fd,
                     bitrate_switch=bool(type_flags & FLAG_BRS), error_state_indicator=bool(type_flags & FLAG_ESI))


@dataclass
class PacketDecoder:
    """Splits a UART byte stream at 0x00 delimiters and decodes each packet; bad packets are counted, skipped."""

    frames_ok: int = 0
    errors: int = 0
    last_error: str = ""
    _buf: bytearray = field(default_factory=bytearray)
    _overlong: int = 0

    def feed(self, data: bytes) -> list[WireFrame]:
        out: list[WireFrame] = []
        for b in data:
            if b != 0:
                # Bounded buffer: a peer that never sends a delimiter cannot make it grow.
                if len(self._buf) < MAX_ENCODED:
                    self._buf.append(b)
                else:
                    self._overlong += 1
                continue
            if self._overlong:
                self.errors += 1
                self.last_error = (f"packet of {len(self._buf) + self._overlong} encoded bytes: "
                                   f"expected at most {MAX_ENCODED}")
                self._buf.clear()
                self._overlong = 0
                continue
            if not self._buf:
                continue  # an empty packet: senders may send a lone 0x00 to resynchronise
            packet = bytes(self._buf)
            self._buf.clear()
            try:
                out.append(decode_packet(packet))
                self.frames_ok += 1
            except ValueError as exc:
                self.errors += 1
                self.last_error = str(exc)
        return out
