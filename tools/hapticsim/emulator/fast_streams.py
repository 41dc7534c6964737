"""Byte-exact fast paths for the 1 kHz streams (tool_state, patch_state, force_report) on CAN FD.

The generated Python codec goes through its layout tables for every message, too slow in CPython for two
such messages inside a 1 ms real-time tick (`python -m hapticsim.protocol.bench` prints the codec's rates). These
functions pack the same bytes with one struct call; tools/tests/test_emulator_fast_streams.py pins them against
hapticsim.protocol.encode for random values, saturation and padding included. Only single-frame CAN FD
is handled; anything else (classic CAN, where both are multi-frame) goes through the codec.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hapticsim.protocol import _spec as P
from hapticsim.protocol.wire import fd_round_up

_TOOL = struct.Struct("<BBI3h3hh")
# Resolutions from the generated layout, so a spec change cannot silently desynchronise the fast path.
_RES = {f.name: f.scale for f in P.ToolState.LAYOUT}
assert [(f.name, f.base, f.count) for f in P.ToolState.LAYOUT] == [
    ("tool", "u8", 1), ("flags", "u8", 1), ("tick", "u32", 1), ("point", "i16", 3), ("axis", "i16", 3),
    ("jaw", "i16", 1)], "tool_state layout changed: update fast_streams.py"
assert [(f.name, f.base) for f in P.PatchState.LAYOUT][:6] == [
    ("patch_id", "u8"), ("seq", "u8"), ("tick", "u16"), ("first_node", "u8"), ("scale", "u8"), ("count", "u8")], \
    "patch_state layout changed: update fast_streams.py"
assert [(f.name, f.base, f.count) for f in P.ForceReport.LAYOUT] == [
    ("tool", "u8", 1), ("flags", "u8", 1), ("tick", "u16", 1), ("force", "i16", 3), ("normal", "i16", 1),
    ("requested", "i16", 3), ("requested_normal", "i16", 1)], "force_report layout changed: update fast_streams.py"
_FORCE = struct.Struct("<BBH3hh3hh")
_RES_FORCE = {f.name: f.scale for f in P.ForceReport.LAYOUT}
_SAT_TOOL = int(P.ToolFlags.SATURATED)
_I16 = (-0x8000, 0x7FFF)


@dataclass(frozen=True)
class RawFrame:
    can_id: int
    data: bytes


def _quantize(values: npt.ArrayLike, resolution: float) -> tuple[list[int], bool]:
    """wire.quantize for i16 on a few values: round half away from zero, saturate, NaN -> 0 saturated.
    Plain floats: numpy's per-call overhead dwarfs three multiplications."""
    lo, hi = _I16
    out: list[int] = []
    sat = False
    for v in values:  # type: ignore[union-attr]
        q = float(v) / resolution
        if math.isnan(q):
            out.append(0)
            sat = True
            continue
        if not math.isfinite(q):
            out.append(hi if q > 0 else lo)
            sat = True
            continue
        r = math.floor(q + 0.5) if q >= 0 else -math.floor(-q + 0.5)
        if r > hi or r < lo:
            sat = True
            r = hi if r > hi else lo
        out.append(int(r))
    return out, sat


def tool_state_frame(tool: int, flags: int, tick: int, point: npt.ArrayLike, axis: npt.ArrayLike,
                     jaw: float = 0.0) -> RawFrame:
    p, s1 = _quantize(point, _RES["point"])
    a, s2 = _quantize(axis, _RES["axis"])
    j, s3 = _quantize((jaw,), _RES["jaw"])
    if s1 or s2 or s3:
        flags |= _SAT_TOOL
    data = _TOOL.pack(tool, flags, tick & 0xFFFFFFFF, *p, *a, j[0])
    return RawFrame(P.ToolState.ID, data + bytes(fd_round_up(len(data)) - len(data)))


def patch_state_frame(patch_id: int, seq: int, tick: int, first_node: int, scale: int,
                      deltas: npt.NDArray[np.int64]) -> RawFrame:
    """deltas: (k, 3) int8 components already block-scaled (device.pack_deltas semantics)."""
    k = int(deltas.shape[0])
    head = struct.pack("<BBHBBB", patch_id & 0xFF, seq & 0xFF, tick & 0xFFFF, first_node, scale, k)
    data = head + deltas.astype(np.int8).tobytes()
    return RawFrame(P.PatchState.ID, data + bytes(fd_round_up(len(data)) - len(data)))


def force_report_frame(tool: int, flags: int, tick: int, force: npt.ArrayLike, normal: float,
                       requested: npt.ArrayLike, requested_normal: float) -> RawFrame:
    """force_report (its rate register goes up to 1 kHz: the HIL bench reads it every tick)."""
    f, s1 = _quantize(force, _RES_FORCE["force"])
    n, s2 = _quantize((normal,), _RES_FORCE["normal"])
    r, s3 = _quantize(requested, _RES_FORCE["requested"])
    rn, s4 = _quantize((requested_normal,), _RES_FORCE["requested_normal"])
    if s1 or s2 or s3 or s4:
        flags |= _SAT_TOOL
    data = _FORCE.pack(tool, flags, tick & 0xFFFF, *f, n[0], *r, rn[0])
    return RawFrame(P.ForceReport.ID, data + bytes(fd_round_up(len(data)) - len(data)))
