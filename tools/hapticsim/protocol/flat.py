"""Messages as flat {"name[i].field[k]": number} dicts: the field format of the shared test vectors
(protocol/vectors/vectors.toml) and of the C++ for_each_field() visitor. Count fields are implied by the arrays;
optional fields appear only when their feature bit is set."""

from __future__ import annotations

import re
from typing import Any, Mapping, Union

from hapticsim.protocol.codec import _present
from hapticsim.protocol.wire import CodecError

Number = Union[int, float]


def _value(f: Any, v: Any) -> Number:
    if f.kind == "fixed" or f.base == "f32":
        return float(v)
    return int(v)


def _flatten_into(out: dict[str, Number], obj: Any, prefix: str) -> None:
    cls = type(obj)
    features = int(getattr(obj, cls.FEATURES_FIELD)) if getattr(cls, "FEATURES_FIELD", "") else 0
    for f in cls.LAYOUT:
        if f.is_count or (getattr(cls, "FEATURES_FIELD", "") and not _present(f, cls, features)):
            continue
        v = getattr(obj, f.name)
        if f.kind == "array":
            for i, el in enumerate(v):
                _flatten_into(out, el, f"{prefix}{f.name}[{i}].")
        elif f.count > 1:
            for k, x in enumerate(v):
                out[f"{prefix}{f.name}[{k}]"] = _value(f, x)
        else:
            out[f"{prefix}{f.name}"] = _value(f, v)


def flatten(msg: Any) -> dict[str, Number]:
    out: dict[str, Number] = {}
    _flatten_into(out, msg, "")
    return out


_INDEX = re.compile(r"^([a-z0-9_]+)\[(\d+)\]\.(.+)$")


def _build(cls: type, flat: Mapping[str, Any], where: str) -> Any:
    kwargs: dict[str, Any] = {}
    used: set[str] = set()
    for f in cls.LAYOUT:  # type: ignore[attr-defined]
        if f.is_count:
            continue
        if f.kind == "array":
            groups: dict[int, dict[str, Any]] = {}
            for k, v in flat.items():
                m = _INDEX.match(k)
                if m and m.group(1) == f.name:
                    groups.setdefault(int(m.group(2)), {})[m.group(3)] = v
                    used.add(k)
            if sorted(groups) != list(range(len(groups))):
                raise CodecError("bad_value", f"array elements {sorted(groups)} are not 0..n-1", f"{where}.{f.name}")
            kwargs[f.name] = [_build(f.of, groups[i], f"{where}.{f.name}[{i}]") for i in range(len(groups))]
        elif f.count > 1:
            keys = [f"{f.name}[{k}]" for k in range(f.count)]
            if all(k in flat for k in keys):
                kwargs[f.name] = tuple(_cast(f, flat[k]) for k in keys)
                used.update(keys)
        elif f.name in flat:
            kwargs[f.name] = _cast(f, flat[f.name])
            used.add(f.name)
    extra = set(flat) - used
    if extra:
        raise CodecError("bad_value", f"unknown fields {sorted(extra)}", where)
    return cls(**kwargs)


def _cast(f: Any, v: Any) -> Any:
    if f.kind in ("enum", "flags"):
        return f.of(int(v))
    if f.kind == "fixed" or f.base == "f32":
        return float(v)
    return int(v)


def unflatten(cls: type, flat: Mapping[str, Any]) -> Any:
    return _build(cls, flat, cls.NAME)  # type: ignore[attr-defined]
