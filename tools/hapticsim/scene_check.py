"""Validate hapticsim scene files (TOML) without building anything: the Python twin of the C++ loader
(host/mesh/src/scene.cpp, schema in host/scenes/README.md).

Errors read ``<file>:<line>: <key path>: <what>; expected <what>``, with the same line and key path as
the C++ loader reports for the same file (the tests run both on the same bad scenes). What only the
C++ side can check: mesh topology (manifoldness, orientation, zero-area faces of OBJ files) and the
node pairing of connectors (it needs the built meshes).

Console script ``hapticsim-scene``: ``hapticsim-scene SCENE.toml [...]``; exit 0 when every file is
valid, 2 when one is not, 1 on usage errors.
"""

from __future__ import annotations

import math
import re
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

from hapticsim import cliargs

KNOWN_FEATURES: tuple[str, ...] = ("deformation", "contact", "cutting", "friction", "layers", "haptics", "viewer")
INTEGRATORS: tuple[str, ...] = ("eq3", "symplectic_euler", "velocity_verlet", "implicit_euler")
POLICIES: tuple[str, ...] = ("substep", "switch_integrator", "refuse")
TOOL_KINDS: tuple[str, ...] = ("probe", "grasper", "cautery", "scalpel")
TECHNIQUES: tuple[str, ...] = ("sticky_node", "shrink_face", "push_face")
GENERATORS: tuple[str, ...] = ("grid", "disc", "icosphere", "layered_organ")
DBL_MAX = sys.float_info.max


class SceneError(Exception):
    """A scene error naming file, line (0 if unknown) and key path."""

    def __init__(self, file: str, line: int, key: str, message: str) -> None:
        self.file = file
        self.line = line
        self.key = key
        self.message = message
        where = f"{file}:{line}" if line > 0 else file
        super().__init__(f"{where}: {key + ': ' if key else ''}{message}")


# --------------------------------------------------------------------------------------------------
# Line numbers. tomllib gives values but no positions, so a small structural scanner walks the
# (already valid) TOML text and records the line of every key path, e.g. "object[0].material.ks",
# "scene.features[1]", "object[0]" (its [[object]] header), using the C++ loader's conventions:
# a key's line is where its value starts; a table's line is its header (or its inline '{').


class _Scanner:
    def __init__(self, text: str) -> None:
        self.s = text
        self.i = 0
        self.line = 1
        self.lines: dict[str, int] = {}
        self.array_counts: dict[str, int] = {}

    # -- low level
    def _peek(self, k: int = 0) -> str:
        j = self.i + k
        return self.s[j] if j < len(self.s) else ""

    def _advance(self, n: int = 1) -> None:
        for _ in range(n):
            if self.i < len(self.s):
                if self.s[self.i] == "\n":
                    self.line += 1
                self.i += 1

    def _skip_ws(self, newlines: bool) -> None:
        while self.i < len(self.s):
            c = self.s[self.i]
            if c in " \t\r" or (newlines and c == "\n"):
                self._advance()
            elif c == "#":
                while self.i < len(self.s) and self.s[self.i] != "\n":
                    self._advance()
            else:
                return

    def _string(self) -> str:
        q = self._peek()
        if self.s.startswith(q * 3, self.i):
            self._advance(3)
            start = self.i
            while self.i < len(self.s) and not self.s.startswith(q * 3, self.i):
                self._advance(2 if (q == '"' and self._peek() == "\\") else 1)
            out = self.s[start : self.i]
            self._advance(3)
            while self._peek() == q:  # up to two extra quotes belong to the content
                self._advance()
            return out
        self._advance()
        start = self.i
        while self.i < len(self.s) and self._peek() != q:
            self._advance(2 if (q == '"' and self._peek() == "\\") else 1)
        out = self.s[start : self.i]
        self._advance()
        return out

    def _key(self) -> list[str]:
        parts: list[str] = []
        while True:
            self._skip_ws(False)
            c = self._peek()
            if c in "\"'":
                parts.append(self._string())
            else:
                start = self.i
                while self.i < len(self.s) and (self.s[self.i].isalnum() or self.s[self.i] in "_-"):
                    self._advance()
                parts.append(self.s[start : self.i])
            self._skip_ws(False)
            if self._peek() == ".":
                self._advance()
                continue
            return parts

    # -- structure
    def _resolve(self, parts: list[str]) -> str:
        path = ""
        for p in parts:
            path = f"{path}.{p}" if path else p
            if path in self.array_counts:
                path = f"{path}[{self.array_counts[path] - 1}]"
        return path

    def _record(self, path: str, line: int) -> None:
        self.lines.setdefault(path, line)

    def _keyed_value(self, table: str, key: list[str]) -> None:
        # A dotted key a.b.c = v also creates the tables a and a.b on this line.
        base = table
        for part in key[:-1]:
            base = f"{base}.{part}" if base else part
            self._record(base, self.line)
        self._value(f"{base}.{key[-1]}" if base else key[-1])

    def _value(self, path: str) -> None:
        self._record(path, self.line)
        c = self._peek()
        if c in "\"'":
            self._string()
        elif c == "{":
            self._advance()
            while True:
                self._skip_ws(False)
                if self._peek() == "}":
                    self._advance()
                    return
                if self._peek() == ",":
                    self._advance()
                    continue
                key = self._key()
                self._skip_ws(False)
                self._advance()  # '='
                self._skip_ws(False)
                self._keyed_value(path, key)
        elif c == "[":
            self._advance()
            k = 0
            while True:
                self._skip_ws(True)
                if self._peek() == "]":
                    self._advance()
                    return
                if self._peek() == ",":
                    self._advance()
                    continue
                if self._peek() == "":
                    return
                self._value(f"{path}[{k}]")
                k += 1
        else:
            while self.i < len(self.s) and self.s[self.i] not in ",]}\n#":
                self._advance()

    def scan(self) -> dict[str, int]:
        table = ""
        while True:
            self._skip_ws(True)
            if self.i >= len(self.s):
                return self.lines
            if self.s.startswith("[[", self.i):
                line = self.line
                self._advance(2)
                parts = self._key()
                self._advance(2)
                for k in range(1, len(parts)):
                    self._record(self._resolve(parts[:k]), line)
                name = self._resolve(parts[:-1])
                name = f"{name}.{parts[-1]}" if name else parts[-1]
                self.array_counts[name] = self.array_counts.get(name, 0) + 1
                table = f"{name}[{self.array_counts[name] - 1}]"
                self._record(name, line)
                self._record(table, line)
            elif self._peek() == "[":
                line = self.line
                self._advance()
                parts = self._key()
                self._advance()
                for k in range(1, len(parts)):  # [a.b.c] also creates a and a.b here
                    self._record(self._resolve(parts[:k]), line)
                table = self._resolve(parts)
                self._record(table, line)
            else:
                key = self._key()
                self._skip_ws(False)
                self._advance()  # '='
                self._skip_ws(False)
                self._keyed_value(table, key)


def key_lines(text: str) -> dict[str, int]:
    """Line of every key path in a valid TOML text (see _Scanner)."""
    return _Scanner(text).scan()


# --------------------------------------------------------------------------------------------------
# Schema checks, in the same order as the C++ loader.


def _show(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, dict):
        return "(a table)"
    if isinstance(v, list):
        return "(an array)"
    return repr(v)


@dataclass
class _Ctx:
    file: str
    base: Path
    lines: dict[str, int]
    features: list[str] = field(default_factory=list)

    def line(self, path: str) -> int:
        return self.lines.get(path, 0)


class _Table:
    """One table: unknown keys rejected on construction, then typed and range-checked getters."""

    def __init__(self, ctx: _Ctx, data: dict[str, Any], path: str, line: int, allowed: Sequence[str]) -> None:
        self.ctx = ctx
        self.data = data
        self.path = path
        self.line = line
        for key in data:
            if key not in allowed:
                self.fail(key, "unknown key; expected one of " + ", ".join(allowed))

    def key_path(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, message: str, line: int | None = None) -> None:
        path = self.key_path(key) if key else self.path
        if line is None:
            line = self.ctx.line(path) if key else self.line
        raise SceneError(self.ctx.file, line, path, message)

    def req(self, key: str, expected: str) -> Any:
        if key not in self.data:
            self.fail(key, "missing required key; expected " + expected, line=self.line)
        return self.data[key]

    def number_of(self, v: Any, key: str, lo: float, lo_open: bool, hi: float, hi_open: bool, expected: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(key, f"value {_show(v)} is not a number; expected {expected}")
        x = float(v)
        ok = math.isfinite(x) and (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi)
        if not ok:
            self.fail(key, f"value {_show(v)} is out of range; expected {expected}")
        return x

    def number(self, key: str, lo: float, lo_open: bool, hi: float, hi_open: bool, expected: str) -> float:
        return self.number_of(self.req(key, expected), key, lo, lo_open, hi, hi_open, expected)

    def number_or(self, key: str, dflt: float, lo: float, lo_open: bool, hi: float, hi_open: bool, expected: str) -> float:
        if key not in self.data:
            return dflt
        return self.number_of(self.data[key], key, lo, lo_open, hi, hi_open, expected)

    def integer_of(self, v: Any, key: str, lo: int, hi: int, expected: str) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(key, f"value {_show(v)} is not an integer; expected {expected}")
        if v < lo or v > hi:
            self.fail(key, f"value {_show(v)} is out of range; expected {expected}")
        return int(v)

    def integer(self, key: str, lo: int, hi: int, expected: str) -> int:
        return self.integer_of(self.req(key, expected), key, lo, hi, expected)

    def integer_or(self, key: str, dflt: int, lo: int, hi: int, expected: str) -> int:
        return dflt if key not in self.data else self.integer_of(self.data[key], key, lo, hi, expected)

    def string_of(self, v: Any, key: str, choices: Sequence[str], expected: str) -> str:
        if not isinstance(v, str):
            self.fail(key, f"value {_show(v)} is not a string; expected {expected}")
        if choices and v not in choices:
            self.fail(key, f"value {_show(v)} is not allowed; expected one of " + ", ".join(choices))
        if not choices and v == "":
            self.fail(key, f'value "" is empty; expected {expected}')
        return str(v)

    def string(self, key: str, choices: Sequence[str], expected: str) -> str:
        return self.string_of(self.req(key, expected), key, choices, expected)

    def string_or(self, key: str, dflt: str, choices: Sequence[str], expected: str) -> str:
        return dflt if key not in self.data else self.string_of(self.data[key], key, choices, expected)

    def vec3_of(self, v: Any, key: str, positive: bool, expected: str) -> tuple[float, float, float]:
        if not isinstance(v, list) or len(v) != 3:
            self.fail(key, f"value {_show(v)} is not an array of 3 numbers; expected {expected}")
        lo = 0.0 if positive else -DBL_MAX
        x = [self.number_of(e, f"{key}[{i}]", lo, positive, DBL_MAX, False, expected) for i, e in enumerate(v)]
        return (x[0], x[1], x[2])

    def require_feature(self, key: str, feature: str) -> None:
        if feature not in self.ctx.features:
            self.fail(key, f"requires feature '{feature}'; expected \"{feature}\" in scene.features")

    def sub(self, key: str, allowed: Sequence[str], expected: str) -> "_Table":
        v = self.req(key, expected)
        if not isinstance(v, dict):
            self.fail(key, f"value {_show(v)} is not a table; expected a table")
        path = self.key_path(key)
        return _Table(self.ctx, v, path, self.ctx.line(path), allowed)


def _table_array(root: _Table, key: str) -> list[dict[str, Any]]:
    if key not in root.data:
        return []
    v = root.data[key]
    if not isinstance(v, list):
        root.fail(key, f"value {_show(v)} is not an array of tables; expected [[{key}]] sections")
    for i, e in enumerate(v):
        if not isinstance(e, dict):
            root.fail(key, f"an element is {_show(e)}; expected [[{key}]] sections", line=root.ctx.line(f"{key}[{i}]"))
    return list(v)


@dataclass
class SceneSummary:
    """What a valid scene declares (no meshes are built)."""

    file: str
    name: str
    features: list[str]
    objects: list[str]
    tools: list[str]
    connectors: int


# A scene object may not exceed this many nodes (as the C++ loader): a typo in a resolution must be
# an error, not an exhausted machine.
MAX_NODES_PER_OBJECT = 2_000_000


def _check_size(r: "_Table", nodes: float) -> None:
    if nodes > MAX_NODES_PER_OBJECT:
        r.fail("", f"would have {nodes:.12g} nodes; expected at most {MAX_NODES_PER_OBJECT} nodes per object (lower the resolution)")


def _obj_vertex_count(p: Path) -> int:
    with p.open("rb") as f:
        return sum(1 for line in f if line.lstrip().startswith(b"v "))


MATERIAL_KEYS = ("node_mass", "ks", "kd", "kr", "home_ks", "home_kd", "cut_force_threshold", "cut_hysteresis",
                 "cut_give", "friction")


def _material(obj: _Table) -> dict[str, float]:
    r = obj.sub("material", MATERIAL_KEYS, "an [object.material] table")
    m = {
        "node_mass": r.number("node_mass", 0, True, DBL_MAX, False, "a node mass > 0 kg"),
        "ks": r.number("ks", 0, True, DBL_MAX, False, "an edge spring constant > 0 N/m"),
        "kd": r.number("kd", 0, False, DBL_MAX, False, "an edge damping constant >= 0 N s/m"),
        "kr": r.number("kr", 0, True, 1, False, "a rest length factor 0 < kr <= 1 ([0042])"),
        "home_ks": r.number("home_ks", 0, False, DBL_MAX, False, "a home spring constant >= 0 N/m"),
        "home_kd": r.number("home_kd", 0, False, DBL_MAX, False, "a home damping constant >= 0 N s/m"),
    }
    if "cut_force_threshold" in r.data:
        r.require_feature("cut_force_threshold", "cutting")
        m["cut_force_threshold"] = r.number("cut_force_threshold", 0, True, DBL_MAX, False, "a cutting force threshold > 0 N")
    if "cut_hysteresis" in r.data:
        r.require_feature("cut_hysteresis", "cutting")
        m["cut_hysteresis"] = r.number("cut_hysteresis", 0, False, 0.99, False, "a share 0 <= h <= 0.99 ([0117])")
    if "cut_give" in r.data:
        r.require_feature("cut_give", "cutting")
        m["cut_give"] = r.number("cut_give", 0, False, 1, False, "a share 0 <= g <= 1 ([0112])")
    if "friction" in r.data:
        r.require_feature("friction", "friction")
        m["friction"] = r.number("friction", 0, False, DBL_MAX, False, "a friction coefficient >= 0")
    return m


def _mesh(obj: _Table, name: str, mat: dict[str, float]) -> list[str]:
    """Checks the mesh table; returns the object names it creates."""
    t = obj.req("mesh", 'a mesh table {generator = ...} or {obj = "file.obj"}')
    if not isinstance(t, dict):
        obj.fail("mesh", f"value {_show(t)} is not a table; expected a table")
    path = obj.key_path("mesh")
    line = obj.ctx.line(path)
    if ("generator" in t) == ("obj" in t):
        obj.fail("mesh", 'needs exactly one of generator or obj; expected {generator = "disc", ...} or {obj = "file.obj"}')
    xyz = "[x, y, z] in m"
    if "obj" in t:
        r = _Table(obj.ctx, t, path, line, ("obj", "scale", "translate"))
        file = r.string("obj", (), "an OBJ file path relative to the scene file")
        r.number_or("scale", 1.0, 0, True, DBL_MAX, False, "a scale factor > 0")
        if "translate" in t:
            r.vec3_of(t["translate"], "translate", False, xyz)
        p = obj.ctx.base / file
        if not p.is_file():
            r.fail("obj", f"cannot use the OBJ file: {p}: cannot open the file; expected a readable Wavefront OBJ file")
        _check_size(r, _obj_vertex_count(p))
        return [name]
    gen = t["generator"]
    if not isinstance(gen, str):
        obj.fail("mesh.generator", f"value {_show(gen)} is not a string; expected one of " + ", ".join(GENERATORS))
    if gen == "grid":
        r = _Table(obj.ctx, t, path, line, ("generator", "nx", "ny", "width", "height", "translate"))
        nx = r.integer("nx", 1, 4096, "cells along x, 1..4096")
        ny = r.integer("ny", 1, 4096, "cells along y, 1..4096")
        r.number("width", 0, True, DBL_MAX, False, "a width > 0 m")
        r.number("height", 0, True, DBL_MAX, False, "a height > 0 m")
        if "translate" in t:
            r.vec3_of(t["translate"], "translate", False, xyz)
        _check_size(r, (nx + 1) * (ny + 1))
    elif gen == "disc":
        r = _Table(obj.ctx, t, path, line, ("generator", "radius", "rings", "translate"))
        r.number("radius", 0, True, DBL_MAX, False, "a radius > 0 m")
        rings = r.integer("rings", 1, 1024, "rings 1..1024")
        if "translate" in t:
            r.vec3_of(t["translate"], "translate", False, xyz)
        _check_size(r, 1 + 3 * rings * (rings + 1))
    elif gen == "icosphere":
        r = _Table(obj.ctx, t, path, line, ("generator", "radius", "subdivisions", "translate"))
        r.number("radius", 0, True, DBL_MAX, False, "a radius > 0 m")
        sub = r.integer("subdivisions", 0, 7, "subdivisions 0..7")
        if "translate" in t:
            r.vec3_of(t["translate"], "translate", False, xyz)
        _check_size(r, 10 * 4**sub + 2)
    elif gen == "layered_organ":
        r = _Table(obj.ctx, t, path, line,
                   ("generator", "radii", "inner_scale", "subdivisions", "translate", "connector_ks", "connector_kd", "connector_kr"))
        r.require_feature("generator", "layers")
        r.vec3_of(r.req("radii", "[a, b, c] semi-axes in m"), "radii", True, "semi-axes > 0 m")
        r.number("inner_scale", 0, True, 1, True, "0 < inner_scale < 1")
        r.integer("subdivisions", 0, 6, "subdivisions 0..6")
        if "translate" in t:
            r.vec3_of(t["translate"], "translate", False, xyz)
        r.number_or("connector_ks", mat["ks"], 0, True, DBL_MAX, False, "a connecting spring constant > 0 N/m")
        r.number_or("connector_kd", mat["kd"], 0, False, DBL_MAX, False, "a connecting damping constant >= 0 N s/m")
        r.number_or("connector_kr", mat["kr"], 0, True, 1, False, "0 < connector_kr <= 1")
        _check_size(r, 2 * (10 * 4 ** r.data["subdivisions"] + 2))
        return [name + "/outer", name + "/inner"]
    else:
        obj.fail("mesh.generator", f"value {_show(gen)} is not allowed; expected one of " + ", ".join(GENERATORS))
    return [name]


def check_text(text: str, file: str, base: Path) -> SceneSummary:
    """Validates scene text; raises SceneError at the first problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        # tomllib reports "(at line N, column M)" or, for an unterminated construct, "(at end of
        # document)": then the last line. (Syntax error lines come from two different parsers and may
        # differ from toml++'s for the same file; schema error lines do not.)
        m = re.search(r"at line (\d+)", str(e))
        line = int(m.group(1)) if m else max(1, text.count("\n") + (0 if text.endswith("\n") else 1))
        raise SceneError(file, line, "", f"TOML syntax error: {e}") from None
    ctx = _Ctx(file, base, key_lines(text))
    root = _Table(ctx, data, "", 1, ("scene", "solver", "object", "tool", "connector"))

    sc = root.sub("scene", ("name", "description", "features"), "a [scene] table with name and features")
    name = sc.string("name", (), "a non-empty scene name")
    sc.string_or("description", "-", (), "a description")
    feats = sc.req("features", "an array of feature names: " + ", ".join(KNOWN_FEATURES))
    if not isinstance(feats, list):
        sc.fail("features", f"value {_show(feats)} is not an array; expected an array of feature names")
    for i, f in enumerate(feats):
        key = f"features[{i}]"
        sc.string_of(f, key, KNOWN_FEATURES, "a feature name")
        if f in ctx.features:
            sc.fail(key, f'value "{f}" is listed twice; expected each feature once')
        ctx.features.append(f)

    so = root.sub("solver", ("dt", "integrator", "substeps", "policy", "min_displacement", "min_force", "max_level"),
                  "a [solver] table with dt")
    so.number("dt", 0, True, 1.0, False, "a time step 0 < dt <= 1 s")
    so.string_or("integrator", "symplectic_euler", INTEGRATORS, "an integrator")
    so.integer_or("substeps", 1, 1, 1000, "substeps 1..1000")
    so.string_or("policy", "substep", POLICIES, "a stability policy")
    so.number_or("min_displacement", 1e-7, 0, False, 1.0, False, "a displacement threshold 0 <= d <= 1 m")
    so.number_or("min_force", -1.0, 0, False, 1e6, False, "a force threshold 0 <= F <= 1e6 N")
    so.integer_or("max_level", 0, 1, 1000000, "a level cap 1..1000000")

    objects = _table_array(root, "object")
    if not objects:
        root.fail("object", "missing; expected at least one [[object]] section", line=1)
    names: list[str] = []
    for i, o in enumerate(objects):
        path = f"object[{i}]"
        r = _Table(ctx, o, path, ctx.line(path), ("name", "mesh", "material"))
        oname = r.string("name", (), "a non-empty object name")
        if "/" in oname:
            r.fail("name", f'value "{oname}" contains \'/\'; expected a name without \'/\' (reserved for layers)')
        if any(n == oname or n.startswith(oname + "/") for n in names):
            r.fail("name", f'value "{oname}" is used twice; expected unique object names')
        mat = _material(r)
        names.extend(_mesh(r, oname, mat))

    tools: list[str] = []
    for i, t in enumerate(_table_array(root, "tool")):
        path = f"tool[{i}]"
        r = _Table(ctx, t, path, ctx.line(path), ("name", "kind", "technique", "device"))
        tname = r.string("name", (), "a non-empty tool name")
        r.require_feature("name", "contact")
        if tname in tools:
            r.fail("name", f'value "{tname}" is used twice; expected unique tool names')
        kind = r.string("kind", TOOL_KINDS, "a tool kind")
        if kind in ("cautery", "scalpel"):
            r.require_feature("kind", "cutting")
        r.string_or("technique", "sticky_node", TECHNIQUES, "a contact technique")
        r.integer_or("device", i, 0, 15, "a haptic device index 0..15")
        tools.append(tname)

    conns = _table_array(root, "connector")
    for i, c in enumerate(conns):
        path = f"connector[{i}]"
        r = _Table(ctx, c, path, ctx.line(path), ("a", "b", "mode", "ks", "kd", "kr", "max_distance"))
        a = r.string("a", (), "the name of an object")
        r.require_feature("a", "layers")
        if a not in names:
            r.fail("a", f'value "{a}" names no object; expected one of ' + ", ".join(names))
        b = r.string("b", (), "the name of an object")
        if b not in names:
            r.fail("b", f'value "{b}" names no object; expected one of ' + ", ".join(names))
        if a == b:
            r.fail("b", f'value "{b}" is the same object as a; expected two different objects')
        r.string_or("mode", "nearest", ("nearest", "index"), "a pairing mode")
        r.number("ks", 0, True, DBL_MAX, False, "a connecting spring constant > 0 N/m")
        r.number_or("kd", 0.0, 0, False, DBL_MAX, False, "a connecting damping constant >= 0 N s/m")
        r.number_or("kr", 1.0, 0, True, 1, False, "0 < kr <= 1")
        r.number_or("max_distance", DBL_MAX, 0, True, DBL_MAX, False, "a distance > 0 m")

    return SceneSummary(file, name, list(ctx.features), names, tools, len(conns))


def check_file(path: str | Path) -> SceneSummary:
    """Validates one scene file; raises SceneError (also for an unreadable file)."""
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SceneError(str(path), 0, "", f"cannot read the scene file ({e}); expected a readable UTF-8 TOML file") from None
    return check_text(text, str(path), p.parent)


def main(argv: Iterable[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim-scene", description="Validate hapticsim scene files (TOML).",
                        exit_codes="0 every scene valid, 2 bad command line or an invalid scene (one line on stderr "
                                   "per problem)")
    ap.add_argument("scenes", nargs="+", help="scene files")
    ap.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    try:
        args = ap.parse_args(list(argv) if argv is not None else None)
    except SystemExit as e:
        return int(e.code or 0)
    rc = 0
    for s in args.scenes:
        try:
            summary = check_file(s)
        except SceneError as e:
            print(f"error: {e}", file=sys.stderr)
            rc = 2
            continue
        if not args.quiet:
            print(f"{s}: scene '{summary.name}' OK: objects {', '.join(summary.objects)}; "
                  f"tools {', '.join(summary.tools) or 'none'}; features {', '.join(summary.features)}")
    return rc


if __name__ == "__main__":
    sys.exit(main())
