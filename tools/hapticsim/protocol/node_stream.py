"""Block-scaled node displacements of patch_state and ring_update (see protocol/include/protocol/node_stream.hpp
for the why): int8 components, LSB = 10 um * 2^shift, one shift per slice, bit 7 of `scale` = saturated."""

from __future__ import annotations

import math
from typing import Sequence

from hapticsim.protocol import _spec
from hapticsim.protocol.wire import quantize

NODE_DELTA_LSB = 1.0e-5
MAX_SHIFT = 12
SATURATED = 0x80
Vec3 = tuple[float, float, float]


def resolution(scale: int) -> float:
    return NODE_DELTA_LSB * float(1 << (scale & 0x0F))


def pack(displacements: Sequence[Sequence[float]]) -> tuple[int, list[_spec.NodeDelta]]:
    """(scale byte, node deltas) for displacements in metres."""
    largest = 0.0
    sat = False
    for d in displacements:
        for c in d:
            if math.isnan(c):
                sat = True
            else:
                largest = max(largest, abs(float(c)))
    shift = 0
    # Same float32 comparison as the C++ side would be overkill: the shift differs only at exact boundaries.
    while shift < MAX_SHIFT and largest / resolution(shift) > 127.49:
        shift += 1
    res = resolution(shift)
    out: list[_spec.NodeDelta] = []
    for d in displacements:
        comp = []
        for c in d:
            q, s = quantize(float(c), res, "i8")
            if q == -128:
                q, s = -127, True
            sat |= s
            comp.append(q)
        out.append(_spec.NodeDelta(d=(comp[0], comp[1], comp[2])))
    return shift | (SATURATED if sat else 0), out


def unpack(scale: int, nodes: Sequence[_spec.NodeDelta]) -> list[Vec3]:
    res = resolution(scale)
    return [(n.d[0] * res, n.d[1] * res, n.d[2] * res) for n in nodes]


def patch_state_slices(patch_id: int, seq: int, tick: int, displacements: Sequence[Sequence[float]],
                       first_node: int = 0, per_message: int | None = None) -> list[_spec.PatchState]:
    """One update of the deformation stream, split into messages of at most `per_message` nodes."""
    per = per_message or _spec.CAPACITIES["stream_nodes"]
    out = []
    for start in range(0, max(1, len(displacements)), per):
        scale, nodes = pack(displacements[start:start + per])
        out.append(_spec.PatchState(patch_id=patch_id, seq=seq & 0xFF, tick=tick & 0xFFFF,
                                    first_node=first_node + start, scale=scale, nodes=nodes))
    return out
