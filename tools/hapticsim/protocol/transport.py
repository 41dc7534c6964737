"""Frames and multi-frame transfers, the Python twin of protocol/include/protocol/transport.hpp and
reassembler.hpp (same bytes, same rules; see those headers for the layout and the contract).

    frames = encode(ToolState(point=(0.01, 0.0, 0.02)))            # [(can_id, bytes)], CAN FD profile
    r = Reassembler("fd")
    for can_id, data in frames:
        msg = r.feed(can_id, data, timestamp=0.0)                    # message when complete, else None
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hapticsim.protocol import _spec
from hapticsim.protocol.codec import decode_payload, encode_payload
from hapticsim.protocol.crc import crc16
from hapticsim.protocol.wire import CodecError, fd_round_up

MF_HEADER = 3
MF_START_EXTRA = 2
MF_CRC = 2
PROFILES = ("fd", "classic")
Frames = list[tuple[int, bytes]]


def _check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise CodecError("bad_value", f"profile {profile!r} expected one of {PROFILES}")


def frame_capacity(profile: str) -> int:
    _check_profile(profile)
    return 64 if profile == "fd" else 8


def is_multi_frame(cls: type, profile: str) -> bool:
    return bool(cls.MULTI_FRAME) or cls.MAX_SIZE > frame_capacity(profile)  # type: ignore[attr-defined]


def _frame_len(used: int, profile: str) -> int:
    return fd_round_up(used) if profile == "fd" else used


def segment(can_id: int, payload: bytes, transfer_id: int, profile: str) -> Frames:
    per = frame_capacity(profile) - MF_HEADER
    n = len(payload)
    stream = n.to_bytes(2, "little") + payload + crc16(payload).to_bytes(2, "little")
    frames: Frames = []
    for index, start in enumerate(range(0, len(stream), per)):
        chunk = stream[start:start + per]
        body = bytes((transfer_id & 0xFF, index & 0xFF, index >> 8)) + chunk
        frames.append((can_id, body + bytes(_frame_len(len(body), profile) - len(body))))
    return frames


def encode(msg: Any, profile: str = "fd", transfer_id: int = 0) -> Frames:
    """Frames of one message: [(can_id, data)]. Raises CodecError for values the message cannot carry."""
    cls = type(msg)
    payload, _ = encode_payload(msg)
    if not is_multi_frame(cls, profile):
        return [(cls.ID, payload + bytes(_frame_len(len(payload), profile) - len(payload)))]
    return segment(cls.ID, payload, transfer_id, profile)


class Sender:
    """encode() with a transfer-id counter per message id, as a real node keeps."""

    def __init__(self, profile: str = "fd") -> None:
        _check_profile(profile)
        self.profile = profile
        self._tid: dict[int, int] = {}

    def encode(self, msg: Any) -> Frames:
        cls = type(msg)
        tid = self._tid.get(cls.ID, 0)
        frames = encode(msg, self.profile, tid)
        if is_multi_frame(cls, self.profile):
            self._tid[cls.ID] = (tid + 1) & 0xFF
        return frames


def decode_frame(can_id: int, data: bytes, profile: str = "fd") -> Any:
    """Decodes one single-frame message (raises CodecError for a multi-frame id: use a Reassembler)."""
    cls = _spec.MESSAGES.get(can_id)
    if cls is None:
        raise CodecError("unknown_id", f"CAN id 0x{can_id:03X} is not part of the message set")
    if is_multi_frame(cls, profile):
        raise CodecError("bad_length", f"{cls.NAME} is multi-frame in profile {profile}: feed a Reassembler")
    _check_length(can_id, data, profile)
    return decode_payload(can_id, data)


def _check_length(can_id: int, data: bytes, profile: str) -> None:
    cap = frame_capacity(profile)
    if len(data) > cap or (profile == "fd" and fd_round_up(len(data)) != len(data)):
        raise CodecError("bad_length", f"frame of {len(data)} bytes is not a valid {profile} length", f"0x{can_id:03X}")


@dataclass
class _Slot:
    active: bool = False
    tid: int = 0
    next_index: int = 0
    length: int = 0
    buf: bytearray = field(default_factory=bytearray)
    last: float = 0.0
    done_tid: Optional[int] = None
    done_at: float = 0.0


class Reassembler:
    """feed(can_id, data, timestamp) -> message | None.

    None: frame accepted and the transfer is pending, or a duplicate (counted in `duplicates`). CodecError (with
    .kind): malformed frame, CRC mismatch, out-of-order or stale frame, timed-out transfer, bad payload. The
    transfer concerned is dropped; the reassembler stays usable. `timeout` is in the timestamps' unit (s)."""

    def __init__(self, profile: str = "fd", timeout: float = 0.05) -> None:
        _check_profile(profile)
        self.profile = profile
        self.timeout = timeout
        self.duplicates = 0
        self._slots: dict[int, _Slot] = {}

    def feed(self, can_id: int, data: bytes, timestamp: float) -> Any:
        payload = self.feed_payload(can_id, data, timestamp)
        return None if payload is None else decode_payload(can_id, payload)

    def feed_payload(self, can_id: int, data: bytes, timestamp: float) -> Optional[bytes]:
        """As feed, but the message's payload bytes when complete (a single frame: its data, padding included;
        a transfer: the joined payload, CRC checked), not yet decoded: for decoders of its own, such as cantools."""
        cls = _spec.MESSAGES.get(can_id)
        if cls is None:
            raise CodecError("unknown_id", f"CAN id 0x{can_id:03X} is not part of the message set")
        data = bytes(data)
        _check_length(can_id, data, self.profile)
        if not is_multi_frame(cls, self.profile):
            return data
        where = f"{cls.NAME} transfer"
        if len(data) < MF_HEADER:
            raise CodecError("bad_length", f"{len(data)} bytes, a multi-frame frame has a 3-byte header", where)
        tid, index = data[0], data[1] | (data[2] << 8)
        slot = self._slots.get(can_id)
        expired = False
        if slot is not None and slot.active and timestamp - slot.last > self.timeout:
            slot.active = False
            expired = True
        if index == 0:
            return self._start(cls, slot, tid, data, timestamp, where)
        if slot is None or not slot.active:
            if expired:
                raise CodecError("timeout", f"transfer {tid} timed out before frame {index}", where)
            if slot is not None and slot.done_tid == tid and timestamp - slot.done_at <= self.timeout:
                self.duplicates += 1
                return None
            raise CodecError("no_start", f"frame {index} of transfer {tid} without its start frame", where)
        if tid != slot.tid:
            raise CodecError("no_start", f"frame {index} of transfer {tid} while transfer {slot.tid} runs", where)
        if index + 1 == slot.next_index:
            self.duplicates += 1
            return None
        if index != slot.next_index:
            slot.active = False
            raise CodecError("out_of_order", f"frame {index} of transfer {tid}, expected {slot.next_index}", where)
        return self._append(cls, slot, data, timestamp, where)

    def _start(self, cls: type, slot: Optional[_Slot], tid: int, data: bytes, t: float,
               where: str) -> Optional[bytes]:
        if len(data) < MF_HEADER + MF_START_EXTRA:
            raise CodecError("bad_length", f"start frame of {len(data)} bytes has no length field", where)
        length = data[3] | (data[4] << 8)
        if length > cls.MAX_SIZE:  # type: ignore[attr-defined]
            raise CodecError("too_long", f"announced {length} bytes, the message has at most {cls.MAX_SIZE}", where)  # type: ignore[attr-defined]
        if slot is not None:
            if slot.active and slot.tid == tid:
                self.duplicates += 1
                return None
            if not slot.active and slot.done_tid == tid and t - slot.done_at <= self.timeout:
                self.duplicates += 1
                return None
        else:
            slot = self._slots.setdefault(cls.ID, _Slot())  # type: ignore[attr-defined]
        slot.active, slot.tid, slot.next_index, slot.length = True, tid, 0, length
        slot.buf = bytearray()
        return self._append(cls, slot, data, t, where)

    def _append(self, cls: type, s: _Slot, data: bytes, t: float, where: str) -> Optional[bytes]:
        per = frame_capacity(self.profile) - MF_HEADER
        stream = MF_START_EXTRA + s.length + MF_CRC
        offset = s.next_index * per
        n = min(per, stream - offset)
        want = _frame_len(MF_HEADER + n, self.profile)
        if len(data) != want:
            s.active = False
            raise CodecError("bad_length", f"frame {s.next_index} has {len(data)} bytes, expected {want}", where)
        chunk = data[MF_HEADER:MF_HEADER + n]
        if offset == 0:
            chunk = chunk[MF_START_EXTRA:]
        s.buf += chunk
        s.last = t
        s.next_index += 1
        if offset + n < stream:
            return None
        s.active = False
        s.done_tid, s.done_at = s.tid, t
        payload = bytes(s.buf[:s.length])
        crc = s.buf[s.length] | (s.buf[s.length + 1] << 8)
        if crc16(payload) != crc:
            raise CodecError("crc", f"CRC 0x{crc:04X} received, 0x{crc16(payload):04X} computed", where)
        return payload
