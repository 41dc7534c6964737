"""Hypothesis strategies for every generated protocol message (for tests; needs hypothesis), built from the LAYOUT
tables: values are drawn as raw wire integers (times the resolution for fixed-point fields), so a round trip must
reproduce them exactly."""

from __future__ import annotations

import struct
from typing import Any

from hypothesis import strategies as st

from hapticsim.protocol import _spec
from hapticsim.protocol.wire import INT_RANGE, FieldSpec


def _f32() -> st.SearchStrategy[float]:
    return st.floats(allow_nan=False, allow_infinity=False, width=32)


def _scalar(f: FieldSpec) -> st.SearchStrategy[Any]:
    if f.kind == "fixed":
        lo, hi = INT_RANGE[f.base]
        return st.integers(lo, hi).map(lambda r: r * f.scale)
    if f.base == "f32":
        return _f32()
    if f.kind == "enum":
        return st.sampled_from(list(f.of))  # type: ignore[arg-type]
    if f.kind == "flags":
        mask = sum(int(m) for m in f.of)  # type: ignore[union-attr]
        return st.integers(0, mask).map(lambda v: f.of(v & mask))  # type: ignore[misc]
    lo, hi = INT_RANGE[f.base]
    return st.integers(lo, hi)


def _field(f: FieldSpec) -> st.SearchStrategy[Any]:
    if f.kind == "array":
        return st.lists(struct_of(f.of), max_size=f.max)  # type: ignore[arg-type]
    if f.count > 1:
        return st.tuples(*([_scalar(f)] * f.count))
    return _scalar(f)


def struct_of(cls: type) -> st.SearchStrategy[Any]:
    fields = {f.name: _field(f) for f in cls.LAYOUT if not f.is_count}  # type: ignore[attr-defined]
    return st.builds(cls, **fields)


def message_of(cls: type) -> st.SearchStrategy[Any]:
    return struct_of(cls)


ALL_MESSAGES = list(_spec.MESSAGES.values())


def f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])
