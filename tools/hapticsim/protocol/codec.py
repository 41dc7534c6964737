"""Payload encoding and decoding of one message, interpreting the generated LAYOUT tables of _spec.py.

Same bytes as the generated C++ codec (protocol/include/protocol/spec_messages.hpp); the shared test vectors in
protocol/vectors/vectors.toml pin both.
"""

from __future__ import annotations

import math
import struct
from typing import Any

from hapticsim.protocol import _spec, fastpath
from hapticsim.protocol.wire import FLOAT32_MAX, STRUCT, CodecError, FieldSpec, fd_round_up, quantize


def _features(msg: Any) -> int:
    ff = type(msg).FEATURES_FIELD
    return int(getattr(msg, ff)) if ff else 0


def _present(f: FieldSpec, cls: type, features: int) -> bool:
    if not f.if_feature:
        return True
    flag_cls = next(x.of for x in cls.LAYOUT if x.name == cls.FEATURES_FIELD)  # type: ignore[attr-defined]
    return bool(features & int(flag_cls[f.if_feature.upper()]))


def _put_scalar(out: bytearray, f: FieldSpec, v: Any, where: str) -> bool:
    """Appends one scalar; returns True when a fixed-point value saturated."""
    if f.kind == "fixed":
        try:
            raw, sat = quantize(float(v), f.scale, f.base)
        except (TypeError, ValueError) as e:
            raise CodecError("bad_value", f"expected a number, got {v!r}", where) from e
        out += STRUCT[f.base].pack(raw)
        return sat
    if f.base == "f32":
        try:
            x = float(v)
        except (TypeError, ValueError) as e:
            raise CodecError("bad_value", f"expected a number, got {v!r}", where) from e
        if not math.isfinite(x) or abs(x) > FLOAT32_MAX:
            raise CodecError("non_finite", f"float32 field must be finite, got {x!r}", where)
        out += STRUCT["f32"].pack(x)
        return False
    if f.kind == "enum":
        try:
            v = f.of(v)  # type: ignore[misc]
        except ValueError as e:
            raise CodecError("bad_enum", f"{v!r} is not a {f.of.__name__}", where) from e  # type: ignore[union-attr]
    if f.kind == "flags":
        mask = getattr(_spec, _flag_mask_name(f.of))  # type: ignore[arg-type]
        if int(v) & ~mask:
            raise CodecError("bad_flags", f"0x{int(v):X} has bits outside 0x{mask:X}", where)
    if f.valid is not None:
        try:
            iv = int(v)
        except (TypeError, ValueError) as e:
            raise CodecError("bad_value", f"expected an integer, got {v!r}", where) from e
        if not f.valid.ok(iv):
            raise CodecError("out_of_range", f"{iv} is out of spec (valid: {f.valid.text})", where)
    try:
        out += STRUCT[f.base].pack(int(v))
    except (struct.error, TypeError, ValueError) as e:
        raise CodecError("bad_value", f"{v!r} does not fit {f.base}", where) from e
    return False


def _flag_mask_name(cls: type) -> str:
    name = "".join("_" + c if c.isupper() else c for c in cls.__name__).lstrip("_").upper()
    return f"{name}_MASK"


def _encode_fields(out: bytearray, obj: Any, layout: tuple[FieldSpec, ...], cls: type, features: int,
                   where: str) -> bool:
    sat = False
    for f in layout:
        w = f"{where}.{f.name}"
        if not _present(f, cls, features):
            continue
        if f.is_count:
            arr = next(a for a in layout if a.kind == "array" and a.count_field == f.name)
            n = len(getattr(obj, arr.name))
            if n > arr.max:
                raise CodecError("bad_count", f"{n} elements, capacity {arr.max}", f"{where}.{arr.name}")
            out.append(n)
            continue
        v = getattr(obj, f.name)
        if f.kind == "array":
            for i, el in enumerate(v):
                if not isinstance(el, f.of):  # type: ignore[arg-type]
                    raise CodecError("bad_value", f"expected {f.of.__name__}, got {type(el).__name__}", f"{w}[{i}]")  # type: ignore[union-attr]
                sat |= _encode_fields(out, el, f.of.LAYOUT, f.of, 0, f"{w}[{i}]")  # type: ignore[union-attr]
            continue
        if f.count > 1:
            try:
                items = list(v)
            except TypeError as e:
                raise CodecError("bad_value", f"expected {f.count} values, got {v!r}", w) from e
            if len(items) != f.count:
                raise CodecError("bad_value", f"expected {f.count} values, got {len(items)}", w)
            for i, x in enumerate(items):
                sat |= _put_scalar(out, f, x, f"{w}[{i}]")
        else:
            sat |= _put_scalar(out, f, v, w)
    return sat


def encode_payload(msg: Any) -> tuple[bytes, bool]:
    """(payload bytes, saturated). Saturation also sets the message's saturation flag bit in the bytes."""
    cls = type(msg)
    if not hasattr(cls, "ID"):
        raise CodecError("unknown_id", f"{cls.__name__} is not a protocol message")
    try:
        data = fastpath.plan(cls).encode(msg)
    except (fastpath.Slow, struct.error, TypeError, ValueError, AttributeError):
        pass  # the checked path below saturates, or names the offending field
    else:
        check_spans(msg)
        return data, False
    return encode_payload_checked(msg)


def encode_payload_checked(msg: Any) -> tuple[bytes, bool]:
    """Field-by-field encoder: the reference the fast path must match, and the source of precise errors."""
    cls = type(msg)
    out = bytearray()
    sat = _encode_fields(out, msg, cls.LAYOUT, cls, _features(msg), cls.NAME)
    check_spans(msg)
    if sat and cls.SATURATION is not None:
        off, mask = cls.SATURATION
        out[off] |= mask
    return bytes(out), sat


class _Reader:
    __slots__ = ("data", "pos", "where")

    def __init__(self, data: bytes, where: str) -> None:
        self.data = data
        self.pos = 0
        self.where = where

    def take(self, base: str, field: str) -> Any:
        st = STRUCT[base]
        end = self.pos + st.size
        if end > len(self.data):
            raise CodecError("too_short", f"payload ends at byte {len(self.data)}, field needs {end}",
                             f"{self.where}.{field}")
        v = st.unpack_from(self.data, self.pos)[0]
        self.pos = end
        return v


def _get_scalar(r: _Reader, f: FieldSpec, where: str) -> Any:
    raw = r.take(f.base, where)
    if f.kind == "fixed":
        return raw * f.scale
    if f.base == "f32":
        if not math.isfinite(raw):
            raise CodecError("non_finite", f"float32 field is {raw!r}", f"{r.where}.{where}")
        return raw
    if f.kind == "enum":
        try:
            return f.of(raw)  # type: ignore[misc]
        except ValueError as e:
            raise CodecError("bad_enum", f"{raw} is not a {f.of.__name__}", f"{r.where}.{where}") from e  # type: ignore[union-attr]
    if f.kind == "flags":
        mask = getattr(_spec, _flag_mask_name(f.of))  # type: ignore[arg-type]
        if raw & ~mask:
            raise CodecError("bad_flags", f"0x{raw:X} has bits outside 0x{mask:X}", f"{r.where}.{where}")
        return f.of(raw)  # type: ignore[misc]
    if f.valid is not None and not f.valid.ok(raw):
        raise CodecError("out_of_range", f"{raw} is out of spec (valid: {f.valid.text})", f"{r.where}.{where}")
    return raw


def check_spans(msg: Any) -> None:
    """Raises out_of_range when an array addresses indices beyond the capacity its spec `spans` rule names."""
    cls = type(msg)
    for first, array, within in getattr(cls, "SPANS", ()):
        f, n = int(getattr(msg, first)), len(getattr(msg, array))
        if f + n > within:
            raise CodecError("out_of_range", f"{first} {f} + {n} {array} exceeds the {within} indices it addresses",
                             f"{cls.NAME}.{first}")


def _decode_fields(r: _Reader, cls: type, prefix: str) -> Any:
    kwargs: dict[str, Any] = {}
    counts: dict[str, int] = {}
    features = 0
    for f in cls.LAYOUT:  # type: ignore[attr-defined]
        name = f"{prefix}{f.name}"
        if f.if_feature:
            flag_cls = next(x.of for x in cls.LAYOUT if x.name == cls.FEATURES_FIELD)  # type: ignore[attr-defined]
            if not features & int(flag_cls[f.if_feature.upper()]):
                continue
        if f.is_count:
            n = r.take("u8", name)
            arr = next(a for a in cls.LAYOUT if a.kind == "array" and a.count_field == f.name)  # type: ignore[attr-defined]
            if n > arr.max:
                raise CodecError("bad_count", f"count {n} exceeds capacity {arr.max}", f"{r.where}.{name}")
            counts[f.name] = n
            continue
        if f.kind == "array":
            kwargs[f.name] = [_decode_fields(r, f.of, f"{name}[{i}].") for i in range(counts[f.count_field])]
            continue
        if f.count > 1:
            kwargs[f.name] = tuple(_get_scalar(r, f, f"{name}[{i}]") for i in range(f.count))
        else:
            kwargs[f.name] = _get_scalar(r, f, name)
        if f.name == getattr(cls, "FEATURES_FIELD", None):
            features = int(kwargs[f.name])
    return cls(**kwargs)


def decode_payload(can_id: int, data: bytes) -> Any:
    """Decodes one payload (a frame's data with its zero padding, or a reassembled multi-frame payload)."""
    cls = _spec.MESSAGES.get(can_id)
    if cls is None:
        raise CodecError("unknown_id", f"CAN id 0x{can_id:03X} is not part of the message set")
    data = bytes(data)
    try:
        msg, used = fastpath.plan(cls).decode(data)
        if used == len(data) or (len(data) <= 64 and len(data) == fd_round_up(used) and not any(data[used:])):
            check_spans(msg)
            return msg
    except (fastpath.Slow, struct.error):
        pass  # the checked path below raises the CodecError that names the field
    return decode_payload_checked(can_id, data)


def decode_payload_checked(can_id: int, data: bytes) -> Any:
    """Field-by-field decoder: the reference the fast path must match, and the source of precise errors."""
    cls = _spec.MESSAGES.get(can_id)
    if cls is None:
        raise CodecError("unknown_id", f"CAN id 0x{can_id:03X} is not part of the message set")
    data = bytes(data)
    r = _Reader(data, cls.NAME)
    msg = _decode_fields(r, cls, "")
    rest = data[r.pos:]
    if rest and (len(data) != fd_round_up(r.pos) or any(rest)):
        raise CodecError("bad_length", f"{len(rest)} bytes after the message that are not CAN FD zero padding "
                         f"(message {r.pos} B, frame {len(data)} B)", cls.NAME)
    check_spans(msg)
    return msg
