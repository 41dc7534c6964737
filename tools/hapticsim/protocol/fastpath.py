"""Compiled fast paths of the payload codec: each message's LAYOUT is turned once into a few struct.Struct runs
(consecutive fixed fields packed by one call), so a message costs a few calls instead of one per field
(`python -m hapticsim.protocol.bench` prints the codec's rates).

The fast path only handles the good case. On any inconsistency (a value that does not fit, a bad enum, a short
payload, ...) codec.py re-runs the field-by-field path, which raises the CodecError naming the exact field; both
paths produce the same bytes (tools/tests/test_protocol_codec.py checks that on random messages)."""

from __future__ import annotations

import math
import struct
from typing import Any, Callable, Optional

from hapticsim.protocol.wire import FLOAT32_MAX, FieldSpec

_CODE = {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i", "u64": "Q", "f32": "f"}


class Slow(Exception):
    """The fast path declines; the caller falls back to the checked path."""


def _flag_mask(cls: type) -> int:
    m = 0
    for member in cls:  # type: ignore[attr-defined]
        m |= int(member)
    return m


def _encoder_for(f: FieldSpec) -> Callable[[Any], Any]:
    if f.kind == "fixed":
        scale = f.scale
        lo, hi = {"i8": (-128, 127), "u8": (0, 255), "i16": (-32768, 32767), "u16": (0, 65535)}[f.base]

        def q(v: float) -> int:
            x = v / scale
            if not lo - 0.5 < x < hi + 0.5:  # also False for NaN: the checked path saturates and flags
                raise Slow
            return math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5)

        return q
    if f.base == "f32":

        def fl(v: float) -> float:
            if not -FLOAT32_MAX <= v <= FLOAT32_MAX:
                raise Slow
            return v

        return fl
    if f.kind == "flags":
        mask = _flag_mask(f.of)  # type: ignore[arg-type]

        def fg(v: int) -> int:
            v = int(v)
            if v & ~mask:
                raise Slow
            return v

        return fg
    if f.kind == "enum":
        values = {int(m) for m in f.of}  # type: ignore[union-attr]

        def en(v: int) -> int:
            v = int(v)
            if v not in values:
                raise Slow
            return v

        return en
    if f.valid is not None:
        ok = f.valid.ok

        def vi(v: int) -> int:
            v = int(v)
            if not ok(v):
                raise Slow
            return v

        return vi
    return int


def _decoder_for(f: FieldSpec) -> Optional[Callable[[Any], Any]]:
    if f.kind == "fixed":
        scale = f.scale
        return lambda raw: raw * scale
    if f.base == "f32":

        def fl(v: float) -> float:
            if not -FLOAT32_MAX <= v <= FLOAT32_MAX:
                raise Slow
            return v

        return fl
    if f.kind == "flags":
        mask = _flag_mask(f.of)  # type: ignore[arg-type]
        cls = f.of

        def fg(v: int) -> Any:
            if v & ~mask:
                raise Slow
            return cls(v)  # type: ignore[misc]

        return fg
    if f.kind == "enum":
        lookup = {int(m): m for m in f.of}  # type: ignore[union-attr]

        def en(v: int) -> Any:
            try:
                return lookup[v]
            except KeyError:
                raise Slow from None

        return en
    if f.valid is not None:
        ok = f.valid.ok

        def vd(v: int) -> int:
            if not ok(v):
                raise Slow
            return v

        return vd
    return None


class Run:
    """Consecutive fixed fields of one struct or message, packed by one struct.Struct. values() and unpack() are
    compiled once per run into straight-line Python (no per-field loop), which is where the speed comes from."""

    def __init__(self, fields: list[FieldSpec], arrays: dict[str, str]) -> None:
        self.st = struct.Struct("<" + "".join(_CODE[f.base] * f.count for f in fields))
        env: dict[str, Any] = {"Slow": Slow}
        enc_terms: list[str] = []
        pre: list[str] = []
        dec_lines: list[str] = []
        i = 0
        self.simple = True
        for k, f in enumerate(fields):
            attr = arrays.get(f.name, f.name)
            enc, dec = _encoder_for(f), _decoder_for(f)
            env[f"e{k}"] = enc
            env[f"d{k}"] = dec
            if f.is_count:
                enc_terms.append(f"len(obj.{attr})")
                dec_lines.append(f"    counts[{attr!r}] = raw[{i}]")
                i += 1
                self.simple = False
                continue
            wrap_e = (lambda x, k=k: f"e{k}({x})") if enc is not int else (lambda x: f"int({x})")
            wrap_d = (lambda x, k=k: f"d{k}({x})") if dec is not None else (lambda x: x)
            if dec is not None or f.count > 1:
                self.simple = False
            if f.count == 1:
                enc_terms.append(wrap_e(f"obj.{attr}"))
                dec_lines.append(f"    into[{attr!r}] = {wrap_d(f'raw[{i}]')}")
                i += 1
            else:
                pre.append(f"    v{k} = obj.{attr}")
                pre.append(f"    if len(v{k}) != {f.count}: raise Slow")
                enc_terms += [wrap_e(f"v{k}[{c}]") for c in range(f.count)]
                comps = ", ".join(wrap_d(f"raw[{i + c}]") for c in range(f.count))
                dec_lines.append(f"    into[{attr!r}] = ({comps},)")
                i += f.count
        src = "def values(obj):\n" + "\n".join(pre) + ("\n" if pre else "") + \
              "    return (" + ", ".join(enc_terms) + ("," if len(enc_terms) == 1 else "") + ")\n"
        src += "def unpack(raw, into, counts):\n" + ("\n".join(dec_lines) if dec_lines else "    pass") + "\n"
        exec(compile(src, f"<protocol fastpath {','.join(f.name for f in fields)}>", "exec"), env)  # noqa: S102
        self.values: Callable[[Any], tuple[Any, ...]] = env["values"]
        self.unpack: Callable[[tuple[Any, ...], dict[str, Any], dict[str, int]], None] = env["unpack"]


class Plan:
    """Ordered steps: ("run", Run), ("array", name, elem_cls, elem_run, max), ("opt", flag_bit, Run)."""

    def __init__(self, cls: type) -> None:
        layout: tuple[FieldSpec, ...] = cls.LAYOUT  # type: ignore[attr-defined]
        arrays = {f.count_field: f.name for f in layout if f.kind == "array"}
        self.cls = cls
        self.steps: list[tuple[Any, ...]] = []
        self.features_field = getattr(cls, "FEATURES_FIELD", "")
        run: list[FieldSpec] = []
        for f in layout:
            if f.kind == "array" or f.if_feature:
                if run:
                    self.steps.append(("run", Run(run, arrays)))
                    run = []
                if f.kind == "array":
                    elem = f.of
                    self.steps.append(("array", f.name, elem, Run(list(elem.LAYOUT), {}), f.max))  # type: ignore[union-attr]
                else:
                    flag_cls = next(x.of for x in layout if x.name == self.features_field)
                    self.steps.append(("opt", int(flag_cls[f.if_feature.upper()]), Run([f], arrays)))  # type: ignore[index]
            else:
                run.append(f)
        if run:
            self.steps.append(("run", Run(run, arrays)))
        self.saturation = getattr(cls, "SATURATION", None)

    def encode(self, msg: Any) -> bytes:
        parts: list[bytes] = []
        features = int(getattr(msg, self.features_field)) if self.features_field else 0
        for step in self.steps:
            kind = step[0]
            if kind == "run":
                parts.append(step[1].st.pack(*step[1].values(msg)))
            elif kind == "array":
                _, name, elem, er, mx = step
                items = getattr(msg, name)
                if len(items) > mx:
                    raise Slow
                pack = er.st.pack
                for el in items:
                    if type(el) is not elem:
                        raise Slow
                    parts.append(pack(*er.values(el)))
            elif features & step[1]:
                parts.append(step[2].st.pack(*step[2].values(msg)))
        return b"".join(parts)

    def decode(self, data: bytes) -> tuple[Any, int]:
        kwargs: dict[str, Any] = {}
        counts: dict[str, int] = {}
        pos = 0
        features = 0
        for step in self.steps:
            kind = step[0]
            if kind == "run":
                r: Run = step[1]
                if pos + r.st.size > len(data):
                    raise Slow
                r.unpack(r.st.unpack_from(data, pos), kwargs, counts)
                pos += r.st.size
                if self.features_field and self.features_field in kwargs:
                    features = int(kwargs[self.features_field])
            elif kind == "array":
                _, name, elem, er, mx = step
                n = counts[name]
                if n > mx or pos + er.st.size * n > len(data):
                    raise Slow
                out = []
                unpack_from = er.st.unpack_from
                size = er.st.size
                simple = er.simple
                for _ in range(n):
                    raw = unpack_from(data, pos)
                    pos += size
                    if simple:
                        out.append(elem(*raw))
                    else:
                        d: dict[str, Any] = {}
                        er.unpack(raw, d, counts)
                        out.append(elem(**d))
                kwargs[name] = out
            elif features & step[1]:
                r = step[2]
                if pos + r.st.size > len(data):
                    raise Slow
                r.unpack(r.st.unpack_from(data, pos), kwargs, counts)
                pos += r.st.size
        return self.cls(**kwargs), pos


_PLANS: dict[type, Plan] = {}


def plan(cls: type) -> Plan:
    p = _PLANS.get(cls)
    if p is None:
        p = _PLANS[cls] = Plan(cls)
    return p
