"""Loads and checks protocol/spec/messages.yaml into a small typed model the emitters walk.

Every check names the spec file, the message/struct, the field index and name, the bad value and what was
expected, so a typo in the spec stops the generator with a sentence instead of a stack trace.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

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
FD_FRAME = 64
CLASSIC_FRAME = 8
# Bytes of the multi-frame header in every frame (transfer id, frame index) and extra in frame 0 (length).
MF_HEADER = 3
MF_START_EXTRA = 2
MF_CRC = 2


class SpecError(Exception):
    pass


@dataclass
class Enum:
    name: str
    doc: str
    values: dict[str, int]


@dataclass
class Flags:
    name: str
    doc: str
    base: str
    bits: dict[str, int]
    groups: dict[str, list[str]] = field(default_factory=dict)  # named subsets of the bits

    def group_mask(self, group: str) -> int:
        m = 0
        for b in self.groups[group]:
            m |= 1 << self.bits[b]
        return m

    @property
    def mask(self) -> int:
        m = 0
        for b in self.bits.values():
            m |= 1 << b
        return m


@dataclass
class Valid:
    """The values an integer field may hold beyond its wire type (spec: `valid`). A value is valid when it is one of
    `also` (sentinels such as 255 = none), or when it lies in [lo, hi], is not one of `excluded` and, if `bits`
    splits the byte into subfields, sets no bit outside them and keeps each subfield within its max."""
    lo: int
    hi: int
    excluded: list[int] = field(default_factory=list)
    also: list[int] = field(default_factory=list)
    bits: list[tuple[str, int, int, int]] = field(default_factory=list)  # (name, lowest bit, width, max)
    text: str = ""  # the rule in words, for the README and error messages

    @property
    def bits_mask(self) -> int:
        m = 0
        for _, lo, width, _mx in self.bits:
            m |= ((1 << width) - 1) << lo
        return m

    def ok(self, v: int) -> bool:
        if v in self.also:
            return True
        if not self.lo <= v <= self.hi or v in self.excluded:
            return False
        if self.bits:
            if v & ~self.bits_mask:
                return False
            for _, lo, width, mx in self.bits:
                if (v >> lo) & ((1 << width) - 1) > mx:
                    return False
        return True


@dataclass
class Span:
    """Message-level index rule (spec: `spans`): first + len(array) <= within, the capacity the indices address."""
    first: str
    array: str
    within: int
    within_name: str


@dataclass
class Field:
    name: str
    type: str  # scalar name, "fixed", "enum", "flags", "array"
    base: str  # wire scalar
    count: int = 1  # fixed-size vector length
    scale: float = 1.0
    unit: str = ""
    doc: str = ""
    of: str = ""  # enum/flags/struct name
    count_field: str = ""
    max: int = 0
    if_feature: str = ""
    is_count: bool = False
    # A plain u8 on the wire whose values are named by an enum (`names: register`): every value decodes, so a
    # receiver can answer "unknown" instead of failing to decode; the enum stays the source of names and ids.
    names: str = ""
    valid: Valid | None = None

    @property
    def wire_size(self) -> int:
        return SCALAR_SIZE[self.base] * self.count


@dataclass
class Struct:
    name: str
    doc: str
    fields: list[Field]

    @property
    def size(self) -> int:
        return sum(f.wire_size for f in self.fields)


@dataclass
class Message:
    name: str
    id: int
    dir: str
    doc: str
    fields: list[Field]
    multi_frame: bool = False
    features_field: str = ""
    saturation_field: str = ""
    saturation_bit: str = ""
    min_size: int = 0
    max_size: int = 0
    saturation_offset: int = -1
    spans: list[Span] = field(default_factory=list)


@dataclass
class Register:
    id: int
    name: str
    type: str
    unit: str
    min: float
    max: float
    default: float
    writable_in: list[str]  # board states in which a write is accepted; empty: read-only
    doc: str
    feature: str = ""  # feature bit the register needs built in ("" none)
    values: str = ""  # "technique" (names a feature-gated enum member), "feature_bits" (a set of them) or ""

    @property
    def writable(self) -> bool:
        return bool(self.writable_in)


@dataclass
class Board:
    """The board's contract beyond the messages: state machine, driving states, commands."""
    transitions: dict[str, dict[str, str]]  # state -> event -> next state
    driving: list[str]
    state_sets: dict[str, list[str]]
    commands: dict[str, dict[str, Any]]  # command_op -> {event: board_event} and/or {lockstep: True}


@dataclass
class Profile:
    name: str
    doc: str
    fd: bool
    nominal_bitrate: int
    data_bitrate: int
    load_limit: float
    rates: dict[str, float]
    nodes: dict[str, int]

    @property
    def frame_capacity(self) -> int:
        return FD_FRAME if self.fd else CLASSIC_FRAME


@dataclass
class Spec:
    path: str
    version: tuple[int, int]
    capacities: dict[str, int]
    enums: dict[str, Enum]
    flags: dict[str, Flags]
    registers: list[Register]
    structs: dict[str, Struct]
    messages: list[Message]
    profiles: dict[str, Profile] = field(default_factory=dict)
    board: Board | None = None

    def message(self, name: str) -> Message:
        for m in self.messages:
            if m.name == name:
                return m
        raise KeyError(name)


_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def _need(cond: bool, where: str, msg: str) -> None:
    if not cond:
        raise SpecError(f"{where}: {msg}")


def _parse_field(raw: Any, where: str, spec: Spec) -> Field:
    _need(isinstance(raw, dict), where, f"expected a mapping, got {raw!r}")
    name = raw.get("name")
    _need(isinstance(name, str) and bool(_NAME.match(name)), where, f"name {name!r} is not a lower_snake identifier")
    where = f"{where} ({name})"
    t = raw.get("type")
    count = int(raw.get("count", 1))
    _need(1 <= count <= 8, where, f"count {count} expected 1..8")
    f = Field(name=name, type=str(t), base="", count=count, unit=str(raw.get("unit", "")), doc=str(raw.get("doc", "")))
    f.if_feature = str(raw.get("if_feature", ""))
    if t in SCALAR_SIZE:
        f.base = t
        if "names" in raw:
            f.names = str(raw["names"])
            _need(t == "u8" and count == 1, where, f"names needs a single u8, got type {t!r} count {count}")
            _need(f.names in spec.enums, where, f"names {f.names!r} is not an enum (have {sorted(spec.enums)})")
    elif t == "fixed":
        f.base = str(raw.get("base"))
        _need(f.base in ("i8", "u8", "i16", "u16"), where, f"fixed base {f.base!r} expected i8/u8/i16/u16")
        f.scale = float(raw.get("scale", 0.0))
        _need(f.scale > 0.0, where, f"scale {f.scale} expected > 0")
    elif t == "enum":
        f.of = str(raw.get("of"))
        _need(f.of in spec.enums, where, f"enum {f.of!r} is not defined (have {sorted(spec.enums)})")
        f.base = "u8"
    elif t == "flags":
        f.of = str(raw.get("of"))
        _need(f.of in spec.flags, where, f"flags {f.of!r} is not defined (have {sorted(spec.flags)})")
        f.base = spec.flags[f.of].base
    elif t == "array":
        f.of = str(raw.get("of"))
        _need(f.of in spec.structs, where, f"struct {f.of!r} is not defined (have {sorted(spec.structs)})")
        f.count_field = str(raw.get("count_field"))
        mx = raw.get("max")
        if isinstance(mx, str):
            _need(mx in spec.capacities, where, f"max {mx!r} is not a capacity (have {sorted(spec.capacities)})")
            mx = spec.capacities[mx]
        f.max = int(mx)
        _need(1 <= f.max <= 255, where, f"max {f.max} expected 1..255")
        f.base = "u8"
    else:
        raise SpecError(f"{where}: type {t!r} expected one of {sorted(SCALAR_SIZE)} fixed enum flags array")
    if "valid" in raw:
        f.valid = _parse_valid(raw["valid"], f, where, spec)
    return f


def _capacity_sum(x: Any, where: str, spec: Spec) -> tuple[int, str]:
    """A capacity name, a list of them (summed) or an integer."""
    names = x if isinstance(x, list) else [x]
    total = 0
    for n in names:
        if isinstance(n, int):
            total += n
        else:
            _need(n in spec.capacities, where, f"{n!r} is not a capacity (have {sorted(spec.capacities)})")
            total += spec.capacities[n]
    return total, " + ".join(str(n) for n in names)


def _parse_valid(raw: Any, f: Field, where: str, spec: Spec) -> Valid:
    _need(isinstance(raw, dict), where, f"valid {raw!r} expected a mapping")
    _need(f.type in SCALAR_SIZE and f.base != "f32" and not f.names, where,
          "valid applies to plain integer fields only")
    keys = set(raw) - {"min", "max", "below", "not", "or", "bits"}
    _need(not keys, where, f"valid keys {sorted(keys)} expected min, max, below, not, or, bits")
    blo, bhi = INT_RANGE[f.base]
    v = Valid(int(raw.get("min", blo)), int(raw.get("max", bhi)))
    words = []
    if "below" in raw:
        _need("max" not in raw, where, "valid: below and max are exclusive")
        cap, name = _capacity_sum(raw["below"], where, spec)
        v.hi = cap - 1
        words.append(f"< {name} ({cap})")
    elif "min" in raw or "max" in raw:
        words.append(f"{v.lo}..{v.hi}")
    _need(blo <= v.lo <= v.hi <= bhi, where, f"valid range {v.lo}..{v.hi} outside {f.base} {blo}..{bhi}")
    v.excluded = [int(x) for x in raw.get("not", [])]
    v.also = [int(x) for x in raw.get("or", [])]
    for x in v.excluded + v.also:
        _need(blo <= x <= bhi, where, f"valid value {x} outside {f.base}")
    if v.excluded:
        words.append("never " + ", ".join(str(x) for x in v.excluded))
    for name, b in (raw.get("bits") or {}).items():
        _need(isinstance(b, dict) and "at" in b, where, f"valid.bits.{name} expected {{at: bit or [lo, hi], max: n}}")
        at = b["at"] if isinstance(b["at"], list) else [b["at"], b["at"]]
        lo, hi = int(at[0]), int(at[1])
        _need(0 <= lo <= hi < SCALAR_SIZE[f.base] * 8, where, f"valid.bits.{name} bits {lo}..{hi} outside the field")
        width = hi - lo + 1
        mx = int(b.get("max", (1 << width) - 1))
        _need(0 <= mx < (1 << width), where, f"valid.bits.{name} max {mx} does not fit {width} bits")
        _need(not v.bits_mask & (((1 << width) - 1) << lo), where, f"valid.bits.{name} overlaps another subfield")
        v.bits.append((str(name), lo, width, mx))
        words.append(f"bits {lo}-{hi} {name}" + (f" 0..{mx}" if mx != (1 << width) - 1 else "") if width > 1
                     else f"bit {lo} {name}")
    if v.bits:
        words.append("other bits 0")
    if v.also:
        words.append("or " + ", ".join(str(x) for x in v.also))
    v.text = ", ".join(words)
    return v


def _parse_board(raw: Any, p: str, spec: Spec) -> Board | None:
    if raw is None:
        return None
    where = f"{p}: board"
    states = spec.enums.get("board_state")
    events = spec.enums.get("board_event")
    ops = spec.enums.get("command_op")
    _need(states is not None and events is not None and ops is not None, where,
          "needs the enums board_state, board_event and command_op")
    assert states is not None and events is not None and ops is not None
    tr: dict[str, dict[str, str]] = {}
    for st, row in raw.get("transitions", {}).items():
        _need(st in states.values, f"{where}.transitions", f"{st!r} is not a board_state")
        tr[str(st)] = {}
        for ev, to in (row or {}).items():
            _need(ev in events.values, f"{where}.transitions.{st}", f"{ev!r} is not a board_event")
            _need(to in states.values, f"{where}.transitions.{st}.{ev}", f"{to!r} is not a board_state")
            tr[str(st)][str(ev)] = str(to)
    _need(set(tr) == set(states.values), f"{where}.transitions", "every board_state needs a row (possibly {})")
    driving = [str(x) for x in raw.get("driving", [])]
    for st in driving:
        _need(st in states.values, f"{where}.driving", f"{st!r} is not a board_state")
    sets = {str(k): [str(x) for x in (v or [])] for k, v in raw.get("state_sets", {}).items()}
    for k, v in sets.items():
        for st in v:
            _need(st in states.values, f"{where}.state_sets.{k}", f"{st!r} is not a board_state")
    cmds: dict[str, dict[str, Any]] = {}
    for op, c in raw.get("commands", {}).items():
        _need(op in ops.values, f"{where}.commands", f"{op!r} is not a command_op")
        c = dict(c or {})
        _need(set(c) <= {"event", "lockstep"}, f"{where}.commands.{op}", f"keys {sorted(c)} expected event/lockstep")
        if "event" in c:
            _need(c["event"] in events.values, f"{where}.commands.{op}", f"event {c['event']!r} is not a board_event")
        cmds[str(op)] = c
    _need(set(cmds) == set(ops.values), f"{where}.commands", "every command_op needs an entry")
    return Board(tr, driving, sets, cmds)


def load(path: Path) -> Spec:
    text = path.read_text(encoding="utf-8")
    raw = yaml.safe_load(text)
    p = str(path.name)
    _need(isinstance(raw, dict), p, "top level must be a mapping")
    v = raw.get("protocol_version", {})
    spec = Spec(
        path=p,
        version=(int(v.get("major", 0)), int(v.get("minor", 0))),
        capacities={k: int(x) for k, x in raw.get("capacities", {}).items()},
        enums={},
        flags={},
        registers=[],
        structs={},
        messages=[],
    )
    for name, e in raw.get("enums", {}).items():
        vals = {str(k): int(x) for k, x in e["values"].items()}
        _need(len(set(vals.values())) == len(vals), f"{p}: enums.{name}", "duplicate values")
        _need(all(0 <= x <= 255 for x in vals.values()), f"{p}: enums.{name}", "values expected 0..255")
        spec.enums[name] = Enum(name, str(e.get("doc", "")), vals)
    for name, fl in raw.get("flags", {}).items():
        bits = {str(k): int(x) for k, x in fl["bits"].items()}
        base = str(fl["base"])
        _need(base in ("u8", "u16", "u32"), f"{p}: flags.{name}", f"base {base!r} expected u8/u16/u32")
        width = SCALAR_SIZE[base] * 8
        for bname, b in bits.items():
            _need(0 <= b < width, f"{p}: flags.{name}.{bname}", f"bit {b} expected 0..{width - 1}")
        _need(len(set(bits.values())) == len(bits), f"{p}: flags.{name}", "duplicate bit")
        groups = {str(g): [str(b) for b in members] for g, members in fl.get("groups", {}).items()}
        for g, members in groups.items():
            for b in members:
                _need(b in bits, f"{p}: flags.{name}.groups.{g}", f"{b!r} is not a bit (have {sorted(bits)})")
        spec.flags[name] = Flags(name, str(fl.get("doc", "")), base, bits, groups)
    spec.board = _parse_board(raw.get("board"), p, spec)
    seen_reg: set[int] = set()
    for i, r in enumerate(raw.get("registers", [])):
        where = f"{p}: registers[{i}] ({r.get('name')})"
        _need(spec.board is not None, where, "registers need the `board` section (state sets)")
        assert spec.board is not None
        wi = r.get("writable_in")
        states = spec.enums["board_state"].values
        if isinstance(wi, str):
            _need(wi in spec.board.state_sets, where,
                  f"writable_in {wi!r} is not a state set (have {sorted(spec.board.state_sets)})")
            writable_in = list(spec.board.state_sets[wi])
        else:
            _need(isinstance(wi, list), where, f"writable_in {wi!r} expected a state set name or a list of states")
            writable_in = [str(x) for x in wi]
            for st in writable_in:
                _need(st in states, where, f"writable_in state {st!r} is not a board_state")
        reg = Register(int(r["id"]), str(r["name"]), str(r["type"]), str(r.get("unit", "")), float(r["min"]),
                       float(r["max"]), float(r["default"]), writable_in, str(r.get("doc", "")),
                       str(r.get("feature", "")), str(r.get("values", "")))
        _need(reg.type in ("u32", "f32"), where, f"type {reg.type!r} expected u32 or f32")
        _need(not reg.feature or reg.feature in spec.flags["feature_bits"].bits, where,
              f"feature {reg.feature!r} is not a feature_bits bit")
        _need(reg.values in ("", "technique", "feature_bits"), where,
              f"values {reg.values!r} expected technique or feature_bits")
        if reg.values == "technique":
            for t in spec.enums["technique"].values:
                _need(t in spec.flags["feature_bits"].bits, where, f"technique {t!r} has no same-named feature bit")
            _need(reg.type == "u32" and reg.max <= max(spec.enums["technique"].values.values()), where,
                  "a technique register is a u32 within the technique values")
        if reg.values == "feature_bits":
            _need(reg.type == "u32" and reg.max <= spec.flags["feature_bits"].mask, where,
                  f"a feature_bits register is a u32 within the mask 0x{spec.flags['feature_bits'].mask:X}")
        if reg.type == "u32":
            _need(all(float(x).is_integer() and 0 <= x <= 0xFFFFFFFF for x in (reg.min, reg.max, reg.default)),
                  where, "u32 min/max/default must be integers in 0..2^32-1")
        _need(reg.id not in seen_reg and 0 < reg.id < 256, where, f"id {reg.id} duplicate or outside 1..255")
        _need(reg.min <= reg.default <= reg.max, where, f"default {reg.default} outside [{reg.min}, {reg.max}]")
        seen_reg.add(reg.id)
        spec.registers.append(reg)
    # The register ids double as an enumeration: names and ids for the codecs. On the wire `reg` is a plain u8
    # (`names: register`), so an id outside the table still decodes and gets an unknown_register reply.
    spec.enums["register"] = Enum("register", "Register identifiers (see the register table).",
                                  {r.name: r.id for r in spec.registers})
    for name, s in raw.get("structs", {}).items():
        fields = [_parse_field(fr, f"{p}: structs.{name}.fields[{i}]", spec) for i, fr in enumerate(s["fields"])]
        for f in fields:
            _need(f.type != "array", f"{p}: structs.{name}", "arrays inside structs are not supported")
        spec.structs[name] = Struct(name, str(s.get("doc", "")), fields)
    ids: set[int] = set()
    for mi, m in enumerate(raw.get("messages", [])):
        where = f"{p}: messages[{mi}]"
        msg = Message(name=str(m["name"]), id=int(m["id"]), dir=str(m["dir"]), doc=str(m.get("doc", "")),
                      fields=[], multi_frame=bool(m.get("multi_frame", False)),
                      features_field=str(m.get("features_field", "")))
        where = f"{where} ({msg.name})"
        _need(0 <= msg.id < 0x800, where, f"id 0x{msg.id:X} is not an 11-bit identifier")
        _need(msg.id not in ids, where, f"id 0x{msg.id:X} is used twice")
        _need(msg.dir in ("b2h", "h2b"), where, f"dir {msg.dir!r} expected b2h or h2b")
        ids.add(msg.id)
        msg.fields = [_parse_field(fr, f"{where}.fields[{i}]", spec) for i, fr in enumerate(m["fields"])]
        names = [f.name for f in msg.fields]
        _need(len(set(names)) == len(names), where, "duplicate field name")
        for i, f in enumerate(msg.fields):
            if f.type == "array":
                _need(f.count_field in names[:i], f"{where}.fields[{i}]",
                      f"count_field {f.count_field!r} must be an earlier field")
                cf = msg.fields[names.index(f.count_field)]
                _need(cf.type == "u8" and cf.count == 1, f"{where}.fields[{i}]", "count_field must be a u8")
                cf.is_count = True
            if f.if_feature:
                _need(bool(msg.features_field), f"{where}.fields[{i}]", "if_feature needs features_field")
                fl = msg.fields[names.index(msg.features_field)]
                _need(f.if_feature in spec.flags[fl.of].bits, f"{where}.fields[{i}]",
                      f"if_feature {f.if_feature!r} is not a bit of {fl.of}")
        sat = m.get("saturation_flag")
        if sat:
            msg.saturation_field = str(sat["field"])
            msg.saturation_bit = str(sat["bit"])
            _need(msg.saturation_field in names, where, f"saturation field {msg.saturation_field!r} not found")
            off = 0
            for f in msg.fields:
                if f.name == msg.saturation_field:
                    break
                _need(f.type != "array" and not f.if_feature, where, "saturation flag must sit at a fixed offset")
                off += f.wire_size
            sf = msg.fields[names.index(msg.saturation_field)]
            _need(sf.type == "flags" and msg.saturation_bit in spec.flags[sf.of].bits, where,
                  f"saturation bit {msg.saturation_bit!r} is not a bit of the field's flags")
            bit = spec.flags[sf.of].bits[msg.saturation_bit]
            msg.saturation_offset = off + bit // 8
        fixed = sum(f.wire_size for f in msg.fields if f.type != "array" and not f.if_feature)
        optional = sum(f.wire_size for f in msg.fields if f.if_feature)
        arrays = sum(spec.structs[f.of].size * f.max for f in msg.fields if f.type == "array")
        msg.min_size = fixed
        msg.max_size = fixed + optional + arrays
        if not msg.multi_frame:
            _need(msg.max_size <= FD_FRAME, where,
                  f"max size {msg.max_size} B does not fit one CAN FD frame (64 B); mark it multi_frame")
        _need(msg.max_size <= 0xFFFF, where, f"max size {msg.max_size} exceeds the 16-bit transfer length")
        for si, sp in enumerate(m.get("spans", []) or []):
            sw = f"{where}.spans[{si}]"
            _need(isinstance(sp, dict) and set(sp) == {"first", "array", "within"}, sw,
                  "expected {first: field, array: field, within: capacity}")
            _need(sp["first"] in names and msg.fields[names.index(sp["first"])].type == "u8", sw,
                  f"first {sp['first']!r} must be a u8 field")
            _need(sp["array"] in names and msg.fields[names.index(sp["array"])].type == "array", sw,
                  f"array {sp['array']!r} must be an array field")
            cap, cname = _capacity_sum(sp["within"], sw, spec)
            _need(msg.fields[names.index(sp["array"])].max <= cap, sw,
                  f"array {sp['array']!r} holds more elements than {cname} ({cap})")
            msg.spans.append(Span(str(sp["first"]), str(sp["array"]), cap, cname))
        spec.messages.append(msg)
    spec.messages.sort(key=lambda x: x.id)
    for name, pr in raw.get("profiles", {}).items():
        prof = Profile(name, str(pr.get("doc", "")), bool(pr["fd"]), int(pr["nominal_bitrate"]),
                       int(pr["data_bitrate"]), float(pr["load_limit"]),
                       {str(k): float(x) for k, x in pr["rates"].items()},
                       {str(k): int(x) for k, x in pr.get("nodes", {}).items()})
        for k in list(prof.rates) + list(prof.nodes):
            _need(any(m.name == k for m in spec.messages), f"{p}: profiles.{name}", f"unknown message {k!r}")
        spec.profiles[name] = prof
    return spec
