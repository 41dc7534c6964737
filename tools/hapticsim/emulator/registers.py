"""The board's registers: the spec's register table (protocol/spec/messages.yaml, `registers`, generated into
hapticsim.protocol._spec as REGISTER_SPECS) with the values of this board.

Values are stored decoded (int for u32, float for f32); on the wire they travel as the 32-bit pattern. A write
is checked in the spec's order, the first failure is the status the host gets and leaves the value unchanged:
unknown_register, read_only (writable in no state), out_of_range (outside [min, max] or not finite; an f32 is
compared with the nearest floats of the bounds), unsupported_feature (the register's feature, or the technique or
feature bits the value names, not built in), wrong_state (the board's state not among the register's writable
states). A read answers unsupported_feature for a register whose feature is not built in. The firmware checks the
same table in the same order (firmware/app/registers.cpp).
"""
from __future__ import annotations

import math
import struct
from typing import Any

from hapticsim.protocol._spec import DRIVING_STATES, REGISTER_SPECS, BoardState, FeatureBits, RegisterSpec, Technique


def f32_bits(x: float) -> int:
    return int(struct.unpack("<I", struct.pack("<f", x))[0])


def bits_f32(u: int) -> float:
    return float(struct.unpack("<f", struct.pack("<I", u & 0xFFFFFFFF))[0])


def nearest_f32(x: float) -> float:
    return bits_f32(f32_bits(x))


def features_named(d: RegisterSpec, value: Any) -> int:
    """The feature bits a register's value names: a technique's same-named bit, or the set itself."""
    if d.values == "technique":
        return int(FeatureBits[Technique(int(value)).name])
    if d.values == "feature_bits":
        return int(value)
    return 0


class RegisterFile:
    def __init__(self, built: int, table: dict[int, RegisterSpec] = REGISTER_SPECS) -> None:
        """`built`: the feature bits this board has."""
        self.defs = table
        self.built = int(built)
        self.by_name = {d.name: d for d in table.values()}
        self.values: dict[int, Any] = {rid: (nearest_f32(d.default) if d.type == "f32" else int(d.default))
                                       for rid, d in table.items()}

    def __getitem__(self, name: str) -> Any:
        return self.values[self.by_name[name].id]

    def set_internal(self, name: str, value: Any) -> None:
        """Board-side update (read-only registers such as uptime)."""
        self.values[self.by_name[name].id] = value

    def raw(self, rid: int) -> int:
        d = self.defs[rid]
        v = self.values[rid]
        return f32_bits(float(v)) if d.type == "f32" else int(v) & 0xFFFFFFFF

    def read_status(self, rid: int) -> str:
        """Status name of a read: ok, unknown_register or unsupported_feature."""
        d = self.defs.get(rid)
        if d is None:
            return "unknown_register"
        if int(d.feature) & ~self.built:
            return "unsupported_feature"
        return "ok"

    def check(self, rid: int, raw: int, state: BoardState) -> tuple[str, Any, str]:
        """(status name, decoded value, human-readable reason) of writing `raw` in `state`. Status names are the
        protocol's register_status names."""
        d = self.defs.get(rid)
        if d is None:
            return "unknown_register", None, f"register 0x{rid:02X} does not exist"
        if not d.writable_in:
            return "read_only", None, f"register {d.name} (0x{rid:02X}) is read-only"
        if d.type == "f32":
            v: Any = bits_f32(raw)
            lo, hi = nearest_f32(d.min), nearest_f32(d.max)
            if not math.isfinite(v):
                return "out_of_range", v, f"register {d.name} = {v!r}: expected a finite value in [{d.min}, {d.max}] {d.unit}"
        else:
            v, lo, hi = int(raw), d.min, d.max
        if not lo <= v <= hi:
            return "out_of_range", v, f"register {d.name} = {v!r}: expected [{d.min}, {d.max}] {d.unit}"
        lacking = (int(d.feature) | features_named(d, v)) & ~self.built
        if lacking:
            return "unsupported_feature", v, (f"register {d.name} = {v!r}: needs {FeatureBits(lacking)!r}; the board "
                                              f"has only 0x{self.built:X}")
        if state not in d.writable_in:
            allowed = ", ".join(sorted(s.name.lower() for s in d.writable_in))
            hint = " (the board drives: disarm first)" if state in DRIVING_STATES else ""
            return "wrong_state", v, (f"register {d.name}: written in state {state.name.lower()}{hint}; writable in "
                                      f"{allowed}")
        return "ok", v, ""

    def write(self, rid: int, raw: int, state: BoardState) -> tuple[str, str]:
        """Checks and, when ok, stores. (status name, reason)."""
        status, value, reason = self.check(rid, raw, state)
        if status == "ok":
            self.values[rid] = value
        return status, reason
