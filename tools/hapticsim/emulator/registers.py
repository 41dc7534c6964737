"""The board's configuration registers, driven by the protocol's generated register table.

Values are stored decoded (int for u32, float for f32); on the wire they travel as the 32-bit pattern.
A write is checked in this order, each failure a distinct register_status the host can act on:
unknown register, read-only, outside [min, max] (or not finite), a feature the board lacks, wrong state.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any


def f32_bits(x: float) -> int:
    return int(struct.unpack("<I", struct.pack("<f", x))[0])


def bits_f32(u: int) -> float:
    return float(struct.unpack("<f", struct.pack("<I", u & 0xFFFFFFFF))[0])


@dataclass(frozen=True)
class RegisterDef:
    id: int
    name: str
    type: str          # "u32" or "f32"
    unit: str
    min: float
    max: float
    default: float
    writable: bool


class RegisterFile:
    def __init__(self, table: dict[int, tuple[str, str, str, float, float, float, bool]]) -> None:
        self.defs = {rid: RegisterDef(rid, *row) for rid, row in table.items()}
        self.by_name = {d.name: d for d in self.defs.values()}
        self.values: dict[int, Any] = {rid: (float(d.default) if d.type == "f32" else int(d.default))
                                       for rid, d in self.defs.items()}

    def __getitem__(self, name: str) -> Any:
        return self.values[self.by_name[name].id]

    def set_internal(self, name: str, value: Any) -> None:
        """Board-side update (read-only registers such as uptime)."""
        self.values[self.by_name[name].id] = value

    def raw(self, rid: int) -> int:
        d = self.defs[rid]
        v = self.values[rid]
        return f32_bits(float(v)) if d.type == "f32" else int(v) & 0xFFFFFFFF

    def check(self, rid: int, raw: int) -> tuple[str, Any, str]:
        """(status name, decoded value, human-readable reason). Status names match the protocol's
        register_status enum: ok, unknown_register, read_only, out_of_range."""
        d = self.defs.get(rid)
        if d is None:
            return "unknown_register", None, f"register 0x{rid:02X} does not exist"
        if not d.writable:
            return "read_only", None, f"register {d.name} (0x{rid:02X}) is read-only"
        v: Any = bits_f32(raw) if d.type == "f32" else int(raw)
        if d.type == "f32" and not math.isfinite(v):
            return "out_of_range", v, f"register {d.name} = {v!r}: expected a finite value in [{d.min}, {d.max}] {d.unit}"
        if not d.min <= v <= d.max:
            return "out_of_range", v, f"register {d.name} = {v!r}: expected [{d.min}, {d.max}] {d.unit}"
        return "ok", v, ""
