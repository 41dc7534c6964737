"""Byte-level primitives of the protocol: the error type, field descriptors and fixed-point quantisation.

Mirrors protocol/include/protocol/wire.hpp: little-endian, packed, round half away from zero, saturating.
"""

from __future__ import annotations

import math
import struct
from typing import Any, NamedTuple, Optional

SCALAR_SIZE = {"u8": 1, "i8": 1, "u16": 2, "i16": 2, "u32": 4, "i32": 4, "u64": 8, "f32": 4}
INT_RANGE = {
    "u8": (0, 0xFF),
    "i8": (-0x80, 0x7F),
    "u16": (0, 0xFFFF),
    "i16": (-0x8000, 0x7FFF),
    "u32": (0, 0xFFFFFFFF),
    "i32": (-0x80000000, 0x7FFFFFFF),
    "u64": (0, 0xFFFFFFFFFFFFFFFF),
}
STRUCT = {k: struct.Struct("<" + c) for k, c in
          {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i", "u64": "Q", "f32": "f"}.items()}
FLOAT32_MAX = 3.4028234663852886e38


class CodecError(ValueError):
    """The one exception the codec raises: malformed bytes, bad field values, reassembly failures.

    `kind` is the C++ Error name (too_short, bad_enum, crc, out_of_order, ...), `where` names message/field."""

    def __init__(self, kind: str, message: str, where: str = "") -> None:
        super().__init__(f"{where}: {message}" if where else message)
        self.kind = kind
        self.where = where


class Valid(NamedTuple):
    """The values an integer field may hold beyond its wire type (spec: `valid`; the C++ codec generates the same
    rule). Valid: one of `also` (sentinels), or within [lo, hi], not in `excluded`, and, when `bits` splits the
    field into subfields (name, lowest bit, width, max), no bit outside them and each subfield <= its max."""
    lo: int
    hi: int
    excluded: tuple[int, ...] = ()
    also: tuple[int, ...] = ()
    bits: tuple[tuple[str, int, int, int], ...] = ()
    text: str = ""

    def ok(self, v: int) -> bool:
        if v in self.also:
            return True
        if not self.lo <= v <= self.hi or v in self.excluded:
            return False
        if self.bits:
            mask = 0
            for _, lo, width, mx in self.bits:
                sub = (1 << width) - 1
                mask |= sub << lo
                if (v >> lo) & sub > mx:
                    return False
            if v & ~mask:
                return False
        return True


class FieldSpec(NamedTuple):
    name: str
    kind: str  # scalar name, fixed, enum, flags, array
    base: str
    count: int
    scale: float
    of: Optional[Any]  # enum / flag / struct class
    count_field: str
    max: int
    if_feature: str
    is_count: bool
    valid: Optional[Valid] = None

    @property
    def size(self) -> int:
        return SCALAR_SIZE[self.base] * self.count


def quantize(value: float, resolution: float, base: str) -> tuple[int, bool]:
    """(raw integer, saturated). NaN -> 0 saturated; out of range -> clamped, saturated."""
    lo, hi = INT_RANGE[base]
    v = float(value)
    if math.isnan(v):
        return 0, True
    q = v / resolution
    if q <= lo - 0.5:
        return lo, True
    if q >= hi + 0.5:
        return hi, True
    r = math.floor(q + 0.5) if q >= 0 else -math.floor(-q + 0.5)
    if r > hi:
        return hi, True
    if r < lo:
        return lo, True
    return int(r), False


FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


def fd_round_up(n: int) -> int:
    for x in FD_LENGTHS:
        if x >= n:
            return x
    raise CodecError("bad_length", f"{n} bytes do not fit a CAN FD frame (64 max)")
