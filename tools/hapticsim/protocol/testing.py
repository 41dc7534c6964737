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
    if f.valid is not None:
        return _valid(f)
    lo, hi = INT_RANGE[f.base]
    return st.integers(lo, hi)


def _valid(f: FieldSpec) -> st.SearchStrategy[int]:
    """Values the field's spec `valid` rule accepts: subfields within their max, or the range without the excluded
    values, and the sentinels."""
    v = f.valid
    assert v is not None
    if v.bits:
        base = st.tuples(*[st.integers(0, mx).map(lambda x, lo=lo: x << lo) for _n, lo, _w, mx in v.bits]).map(sum)
    else:
        base = st.integers(v.lo, v.hi)
    good = base.filter(v.ok)
    return st.one_of(good, st.sampled_from(v.also)) if v.also else good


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
    """Valid messages: fields as struct_of, then each `spans` index rule met by redrawing its first index."""
    spans = getattr(cls, "SPANS", ())
    if not spans:
        return struct_of(cls)

    @st.composite
    def build(draw: Any) -> Any:
        msg = draw(struct_of(cls))
        for first, array, within in spans:
            setattr(msg, first, draw(st.integers(0, within - len(getattr(msg, array)))))
        return msg

    return build()


ALL_MESSAGES = list(_spec.MESSAGES.values())


def f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])
