"""Validate hapticsim scene files (TOML) without building anything: the Python twin of the C++ loader
(host/mesh/src/scene.cpp, schema in host/scenes/README.md).

Errors read ``<file>:<line>: <key path>: <what>; expected <what>``, with the same line and key path as
the C++ loader reports for the same file (the tests run both on the same bad scenes). OBJ meshes are
read and validated as the C++ side does (tinyobjloader's v/f parsing, host/mesh/src/obj_io.cpp and
build.cpp): the same errors in the same words, and the same warning for duplicate vertices. What only
the C++ side checks: the node pairing of connectors and the generated meshes (they need the C++
generators; they are valid by construction).

Console script ``hapticsim-scene``: ``hapticsim-scene SCENE.toml [...]``; exit 0 when every file is
valid, 2 when one is not or on usage errors. Warnings go to stderr as ``warning: ...`` lines before the
file's error or OK line; they do not change the exit status.
"""

from __future__ import annotations

import math
import os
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


def _fmt(v: float) -> str:
    """A number as the C++ loader prints it (12 significant digits, shortest form)."""
    return f"{v:.12g}"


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
    base: str  # the directory OBJ paths are relative to, spelled as the C++ loader spells it
    lines: dict[str, int]
    features: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    quality: list[tuple[str, "MeshQuality"]] = field(default_factory=list)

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
    warnings: list[str] = field(default_factory=list)
    quality: list[tuple[str, "MeshQuality"]] = field(default_factory=list)  # OBJ objects: (name, report)


# A scene object may not exceed this many nodes (as the C++ loader): a typo in a resolution must be
# an error, not an exhausted machine.
MAX_NODES_PER_OBJECT = 2_000_000


def _check_size(r: "_Table", nodes: float) -> None:
    if nodes > MAX_NODES_PER_OBJECT:
        r.fail("", f"would have {nodes:.12g} nodes; expected at most {MAX_NODES_PER_OBJECT} nodes per object (lower the resolution)")


# --------------------------------------------------------------------------------------------------
# OBJ meshes: a port of the C++ reader (host/mesh/src/obj_io.cpp over tinyobjloader's parser) and of
# the mesh validator (build.cpp: validate_input and build_mesh's single-fan check), in the same order
# of checks and with the same words, so both sides name the same first problem of a mesh. The number
# parser is tinyobjloader's (not correctly rounded), so coordinates in messages agree to the last digit.

MAX_ISSUES = 64  # kMaxIssues: a broken file can have millions of problems


@dataclass
class MeshContext:
    """Where a mesh came from, for messages (the C++ Context): file and object name, either may be empty."""

    file: str = ""
    object: str = ""


class MeshError(Exception):
    """The C++ MeshError: issues formatted as format_issue() without the context prefix."""

    def __init__(self, ctx: MeshContext, issues: list[str]) -> None:
        self.ctx = ctx
        self.issues = issues
        prefix = (ctx.file + ": " if ctx.file else "") + (f"object '{ctx.object}': " if ctx.object else "")
        text = prefix + issues[0] if issues else "mesh error"
        if len(issues) > 1:
            text += f" (and {len(issues) - 1} more:"
            shown = min(len(issues), 6)
            text += "".join("\n  " + prefix + i for i in issues[1:shown])
            text += "\n  ...)" if shown < len(issues) else ")"
        super().__init__(text)


def _issue(element: str, index: int | None, value: str, kind: str, expected: str) -> str:
    s = element + (f" {index}" if element and index is not None else "")
    if value:
        s += (" = " if element else "") + value
    if element or value:
        s += ": "
    return s + kind + (f"; expected {expected}" if expected else "")


def _push(out: list[str], issue: str) -> None:
    if len(out) < MAX_ISSUES:
        out.append(issue)


def _num(v: float) -> str:
    """A double as C++ prints it with precision 17 (%.17g; NaN keeps its sign)."""
    if math.isnan(v):
        return "-nan" if math.copysign(1.0, v) < 0 else "nan"
    return f"{v:.17g}"


def _vec(p: tuple[float, float, float]) -> str:
    return f"({_num(p[0])}, {_num(p[1])}, {_num(p[2])})"


def _tri(t: tuple[int, int, int]) -> str:
    return f"({t[0]}, {t[1]}, {t[2]})"


def _cpp_path_join(base: str, file: str) -> str:
    """std::filesystem's base / file, as text."""
    if file.startswith("/") or not base:
        return file
    return base + ("" if base.endswith("/") else "/") + file


_ATOI_SPACE = b" \t\n\v\f\r"
_DOT, _PLUS, _MINUS = ord("."), ord("+"), ord("-")


def _isdigit(c: int) -> bool:
    return 48 <= c <= 57


def _wrap32(v: int) -> int:
    return (v + 2**31) % 2**32 - 2**31


def _atoi(s: bytes, i: int) -> int:
    """glibc atoi: strtol (saturating at the 64-bit long range), converted to a 32-bit int."""
    n = len(s)
    while i < n and s[i] in _ATOI_SPACE:
        i += 1
    neg = i < n and s[i] == _MINUS
    if i < n and s[i] in (_PLUS, _MINUS):
        i += 1
    j = i
    while j < n and _isdigit(s[j]):
        j += 1
    v = int(s[i:j]) if j > i else 0
    v = max(-(2**63), min(2**63 - 1, -v if neg else v))
    return _wrap32(v)


def _span(s: bytes, i: int, chars: bytes) -> int:
    while i < len(s) and s[i] in chars:
        i += 1
    return i


def _cspan(s: bytes, i: int, chars: bytes) -> int:
    while i < len(s) and s[i] not in chars:
        i += 1
    return i


_POW_LUT = (1.0, 0.1, 0.01, 0.001, 0.0001, 0.00001, 0.000001, 0.0000001)


def _try_parse_double(s: bytes) -> float | None:
    """tinyobjloader's tryParseDouble, operation for operation (None where it fails)."""
    n = len(s)
    if n == 0:
        return None
    mantissa = 0.0
    exponent = 0
    negative = False
    i = 0
    leading_dot = False
    if s[0] in (_PLUS, _MINUS):
        negative = s[0] == _MINUS
        i = 1
        leading_dot = i < n and s[i] == _DOT
    elif _isdigit(s[0]):
        pass
    elif s[0] == _DOT:
        leading_dot = True
    else:
        return None
    if not leading_dot:
        read = 0
        while i < n and _isdigit(s[i]):
            mantissa *= 10
            mantissa += s[i] - 48
            i += 1
            read += 1
        if read == 0:
            return None
    if i < n:
        if s[i] == _DOT:
            i += 1
            read = 1
            while i < n and _isdigit(s[i]):
                mantissa += (s[i] - 48) * (_POW_LUT[read] if read < len(_POW_LUT) else math.pow(10.0, -read))
                read += 1
                i += 1
        if i < n and s[i] in b"eE":
            i += 1
            exp_negative = False
            if i < n and s[i] in (_PLUS, _MINUS):
                exp_negative = s[i] == _MINUS
                i += 1
            elif not (i < n and _isdigit(s[i])):
                return None
            read = 0
            while i < n and _isdigit(s[i]):
                if exponent > 2147483647 // 10:
                    return None
                exponent = _wrap32(exponent * 10 + (s[i] - 48))
                i += 1
                read += 1
            exponent = _wrap32(-exponent) if exp_negative else exponent
            if read == 0:
                return None
    value = mantissa
    if exponent:
        try:
            power = math.pow(5.0, exponent)
        except OverflowError:
            power = math.inf
        m = mantissa * power
        try:
            value = math.ldexp(m, exponent)
        except OverflowError:
            value = math.copysign(math.inf, m)
    return (-1.0 if negative else 1.0) * value


def _parse_real(s: bytes, i: int, default: float) -> tuple[float, int]:
    i = _span(s, i, b" \t")
    end = _cspan(s, i, b" \t\r")
    v = _try_parse_double(s[i:end])
    return (default if v is None else v), end


def _fix_index(idx: int, n: int) -> int | None:
    if idx > 0:
        return idx - 1
    if idx == 0:
        return None  # zero is not an OBJ index
    return n + idx  # negative: relative to the vertices read so far


def _parse_triple(s: bytes, i: int, vsize: int) -> tuple[int | None, int]:
    """tinyobjloader's parseTriple: the vertex index (None on failure) and where parsing stopped.
    Texture and normal indices only have to be non-zero."""
    v = _fix_index(_atoi(s, i), vsize)
    if v is None:
        return None, i
    i = _cspan(s, i, b"/ \t\r")
    if i >= len(s) or s[i] != ord("/"):
        return v, i
    i += 1
    if i < len(s) and s[i] == ord("/"):
        i += 1
        if _atoi(s, i) == 0:
            return None, i
        return v, _cspan(s, i, b"/ \t\r")
    if _atoi(s, i) == 0:
        return None, i
    i = _cspan(s, i, b"/ \t\r")
    if i >= len(s) or s[i] != ord("/"):
        return v, i
    i += 1
    if _atoi(s, i) == 0:
        return None, i
    return v, _cspan(s, i, b"/ \t\r")


def _tinyobj_parse(data: bytes) -> tuple[list[tuple[float, float, float]], list[list[int]]] | str:
    """The vertices and polygons tinyobjloader reads from an OBJ text (faces of fewer than three
    vertices dropped, as it does), or its error message."""
    nodes: list[tuple[float, float, float]] = []
    polys: list[list[int]] = []
    for line_num, raw in enumerate(re.split(rb"\r\n|\r|\n", data), start=1):
        line = raw.split(b"\0", 1)[0]
        t = _span(line, 0, b" \t")
        if t >= len(line) or line[t] == ord("#"):
            continue
        head, sep = line[t : t + 1], line[t + 1 : t + 2]
        if head == b"v" and sep in (b" ", b"\t"):
            x, i = _parse_real(line, t + 2, 0.0)
            y, i = _parse_real(line, i, 0.0)
            z, i = _parse_real(line, i, 0.0)
            nodes.append((x, y, z))
        elif line[t : t + 2] == b"vw" and line[t + 2 : t + 3] in (b" ", b"\t"):
            i = _span(line, t + 3, b" \t")
            i = _cspan(line, i, b" \t\r")
            while i < len(line):
                j, i = _parse_real(line, i, -1.0)
                _, i = _parse_real(line, i, -1.0)
                if j < 0:
                    return f"Failed parse `vw' line. joint_id is negative. line {line_num}.)"
                i = _span(line, i, b" \t\r")
        elif head in (b"l", b"p", b"f") and sep in (b" ", b"\t"):
            i = _span(line, t + 2, b" \t")
            poly: list[int] = []
            while i < len(line):
                v, i = _parse_triple(line, i, len(nodes))
                if v is None:
                    what = "face" if head == b"f" else "vertex"
                    return f"Failed parse `{head.decode()}' line(e.g. zero value for {what} index. line {line_num}.)"
                poly.append(v)
                i = _span(line, i, b" \t\r")
            if head == b"f" and len(poly) >= 3:
                polys.append(poly)
    return nodes, polys


def _warn_duplicate_vertices(nodes: Sequence[tuple[float, float, float]], name: str, warnings: list[str]) -> None:
    """The C++ reader's warning (obj_io.cpp warn_duplicate_vertices), word for word."""
    first_at: dict[tuple[float, float, float], int] = {}
    count = 0
    dup = -1
    same_as = -1
    for i, p in enumerate(nodes):
        if not all(math.isfinite(c) for c in p):
            continue
        j = first_at.setdefault(p, i)  # -0.0 and 0.0 are the same position, as in C++
        if j != i:
            count += 1
            if dup < 0:
                dup, same_as = i, j
    if count:
        more = f" (and {count - 1} more)" if count > 1 else ""
        warnings.append(f"{name}: vertex {dup + 1} = {_vec(nodes[dup])}: duplicate vertex; expected each vertex at its "
                        f"own position (vertex {same_as + 1} is there too: faces on the two are not joined){more}")


def read_obj(path: str, warnings: list[str]) -> tuple[list[tuple[float, float, float]], list[tuple[int, int, int]]]:
    """The C++ read_obj: vertices and triangles (polygons split into fans); raises MeshError as it
    does; appends the duplicate-vertex warning to `warnings`."""

    def fail(what: str) -> MeshError:
        expected = "a readable Wavefront OBJ file with v and f records"
        return MeshError(MeshContext(path), [_issue("", None, what, "file error", expected)])

    try:
        data = b"" if os.path.isdir(path) else Path(path).read_bytes()  # a directory opens and reads as nothing
    except OSError:
        raise fail("cannot open the file") from None
    parsed = _tinyobj_parse(data)
    if isinstance(parsed, str):
        raise fail(parsed)
    nodes, polys = parsed
    issues: list[str] = []
    for face_no, poly in enumerate(polys):
        for vi in poly:
            if vi < 0 or vi >= len(nodes):
                _push(issues, _issue("face", face_no, f"vertex {vi + 1}", "index out of range",
                                     f"a vertex number between 1 and {len(nodes)}"))
    if issues:
        raise MeshError(MeshContext(path), issues)
    faces = [(p[0], p[k], p[k + 1]) for p in polys for k in range(1, len(p) - 1)]
    _warn_duplicate_vertices(nodes, path, warnings)
    return nodes, faces


def _sub(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _norm2(a: tuple[float, float, float]) -> float:
    return a[0] * a[0] + a[1] * a[1] + a[2] * a[2]


def _cross(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _directed(n: int, faces: Sequence[tuple[int, int, int]], use: Sequence[bool] | None) -> list[list[tuple[int, int]]]:
    """DirectedHalves: per node a, the (b, corner) of every face half-spring a -> b, in face order."""
    out: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for f, t in enumerate(faces):
        if use is None or use[f]:
            for c in range(3):
                out[t[c]].append((t[(c + 1) % 3], 3 * f + c))
    return out


def _validate_input(nodes: Sequence[tuple[float, float, float]], faces: Sequence[tuple[int, int, int]]) -> list[str]:
    """validate_input() without the material (the schema has checked it): the same issues in the same order."""
    out: list[str] = []
    n = len(nodes)
    finite = [all(math.isfinite(c) for c in p) for p in nodes]
    for i, p in enumerate(nodes):
        if not finite[i]:
            _push(out, _issue("node", i, _vec(p), "non-finite coordinate", "finite coordinates (m)"))
    if not faces:
        _push(out, _issue("faces", None, "0 faces", "bad parameter", "at least one triangle"))

    use = [False] * len(faces)
    for f, t in enumerate(faces):
        if t[0] >= n or t[1] >= n or t[2] >= n:
            _push(out, _issue("face", f, _tri(t), "index out of range", f"node indices below the node count {n}"))
            continue
        if t[0] == t[1] or t[1] == t[2] or t[0] == t[2]:
            _push(out, _issue("face", f, _tri(t), "zero-area face", "three distinct nodes"))
            continue
        if finite[t[0]] and finite[t[1]] and finite[t[2]]:
            a, b, c = nodes[t[0]], nodes[t[1]], nodes[t[2]]
            area2 = _norm2(_cross(_sub(b, a), _sub(c, a)))
            longest = max(_norm2(_sub(b, a)), _norm2(_sub(c, b)), _norm2(_sub(a, c)))
            if not (area2 > 1e-24 * longest * longest) or longest == 0.0:
                _push(out, _issue("face", f, _tri(t), "zero-area face",
                                  "non-collinear corners (area > 1e-12 of the longest edge squared)"))
                continue
        use[f] = True

    keys = sorted((tuple(sorted(faces[f])), f) for f in range(len(faces)) if use[f])
    for (k0, f0), (k1, f1) in zip(keys, keys[1:]):
        if k1 == k0:
            _push(out, _issue("face", f1, _tri(faces[f1]), "duplicate face",
                              f"no other face on the same nodes (face {f0} is {_tri(faces[f0])})"))
            use[f1] = False

    dh = _directed(n, faces, use)
    edges_ok = True
    for f, t in enumerate(faces):
        if not use[f]:
            continue
        for c in range(3):
            a, b = t[c], t[(c + 1) % 3]
            my = 3 * f + c
            same = [k for d, k in dh[a] if d == b]
            rev = [k for d, k in dh[b] if d == a]
            # Each bad edge once: at its first face corner.
            if min(same + rev) != my or (len(same) + len(rev) <= 2 and len(same) < 2):
                continue
            same_f = sorted(k // 3 for k in same)
            rev_f = [k // 3 for k in rev]
            faces_list = ", ".join(str(g) for g in same_f + rev_f)
            edge = f"edge ({a}, {b})"
            if len(same_f) + len(rev_f) > 2:
                edges_ok = False
                _push(out, _issue("face", f, edge, "non-manifold edge",
                                  f"at most 2 faces on an edge, found {len(same_f) + len(rev_f)} (faces {faces_list})"))
            elif len(same_f) == 2:
                edges_ok = False
                _push(out, _issue("face", same_f[1], edge, "inconsistent orientation",
                                  f"faces {faces_list} to run along the edge in opposite directions "
                                  "(counter-clockwise corners, [0034])"))

    if edges_ok:
        gaps = [0] * n
        for f, t in enumerate(faces):
            if use[f]:
                for c in range(3):
                    a, b = t[c], t[(c + 1) % 3]
                    if not any(d == a for d, _ in dh[b]):
                        gaps[b] += 1  # the boundary half b -> a leaves b
        for v in range(n):
            if gaps[v] > 1:
                _push(out, _issue("node", v, f"{gaps[v]} boundary gaps", "non-manifold node",
                                  "the faces around a node to form a single fan (at most one boundary gap)"))

    used = [False] * n
    for t in faces:
        for v in t:
            if v < n:
                used[v] = True
    for v in range(n):
        if not used[v]:
            _push(out, _issue("node", v, _vec(nodes[v]), "unused node", "every node to belong to a face"))
    return out


def _fan_issues(n: int, faces: Sequence[tuple[int, int, int]]) -> list[str]:
    """build_mesh()'s last check on a valid input: the half-spring structure it builds, and each node's
    rotation from its first half-spring against its degree (two closed fans at one node pass the
    per-edge checks)."""
    dh = _directed(n, faces, None)
    nf = len(faces)
    half_of_corner = [-1] * (3 * nf)
    edges = 0
    boundary: list[int] = []
    for f in range(nf):
        for c in range(3):
            k = 3 * f + c
            if half_of_corner[k] >= 0:
                continue
            e = edges
            edges += 1
            half_of_corner[k] = 2 * e
            twin = -1
            for d, k2 in dh[faces[f][(c + 1) % 3]]:
                if d == faces[f][c]:
                    twin = k2
            if twin >= 0:
                half_of_corner[twin] = 2 * e + 1
            else:
                boundary.append(2 * e + 1)
    nh = 2 * edges
    origin = [-1] * nh
    nxt = [-1] * nh
    prev = [-1] * nh
    node_spring = [-1] * n
    for f in range(nf):
        for c in range(3):
            h = half_of_corner[3 * f + c]
            origin[h] = faces[f][c]
            nxt[h] = half_of_corner[3 * f + (c + 1) % 3]
            prev[h] = half_of_corner[3 * f + (c + 2) % 3]
            if node_spring[faces[f][c]] < 0:
                node_spring[faces[f][c]] = h
    for h in boundary:
        origin[h] = origin[nxt[h ^ 1]]
        node_spring[origin[h]] = h
    for h in boundary:
        following = node_spring[origin[h ^ 1]]
        nxt[h] = following
        prev[following] = h
    degree = [0] * n
    for h in range(nh):
        degree[origin[h]] += 1
    out: list[str] = []
    for v in range(n):
        first = node_spring[v]
        count = 0
        if first >= 0:
            h = first
            while True:
                count += 1
                h = prev[h] ^ 1  # next_around_node
                if h == first or count > nh:
                    break
        if count != degree[v]:
            _push(out, _issue("node", v, f"{degree[v]} springs, {count} in its first fan", "non-manifold node",
                              "the faces around a node to form a single fan"))
    return out


def validate_mesh(nodes: Sequence[tuple[float, float, float]], faces: Sequence[tuple[int, int, int]],
                  ctx: MeshContext) -> None:
    """What the C++ build_mesh() refuses, raised as the MeshError it throws. O(N + F log F)."""
    issues = _validate_input(nodes, faces)
    if not issues:
        issues = _fan_issues(len(nodes), faces)
    if issues:
        raise MeshError(ctx, issues)


MATERIAL_KEYS = ("node_mass", "ks", "kd", "kr", "home_ks", "home_kd", "cut_force_threshold", "cut_hysteresis",
                 "cut_give", "cut_new_node_home", "friction", "spring_law", "spring_power", "return_scale",
                 "half_edge_springs", "areal_density", "density", "thickness", "youngs_modulus", "poisson_ratio",
                 "home_stiffness", "damping_ratio")


def _material(obj: _Table) -> dict[str, float]:
    r = obj.sub("material", MATERIAL_KEYS, "an [object.material] table")
    # Each constant in its per-node / per-edge form or its physical form (mesh/physical.hpp), as the C++ loader.
    for a, b in (("node_mass", "areal_density"), ("node_mass", "density"), ("areal_density", "density"),
                 ("ks", "youngs_modulus"), ("home_ks", "home_stiffness"), ("kd", "damping_ratio"),
                 ("home_kd", "damping_ratio")):
        if a in r.data and b in r.data:
            r.fail(b, f"cannot be given with {a}; expected one of {a} or {b}")
    needs_thickness = "density" in r.data or "youngs_modulus" in r.data
    if "thickness" in r.data:
        if not needs_thickness:
            r.fail("thickness", "is used only with density or youngs_modulus; expected one of them too")
        r.number("thickness", 0, True, 1, False, "a thickness 0 < t <= 1 m")
    elif needs_thickness:
        r.fail("thickness", "missing required key; expected a thickness 0 < t <= 1 m (density and youngs_modulus need it)",
               line=r.line)
    m: dict[str, float] = {}
    if "areal_density" in r.data:
        r.number("areal_density", 0, True, DBL_MAX, False, "an areal density > 0 kg/m^2")
    elif "density" in r.data:
        r.number("density", 0, True, DBL_MAX, False, "a density > 0 kg/m^3")
    else:
        m["node_mass"] = r.number("node_mass", 0, True, DBL_MAX, False,
                                  "a node mass > 0 kg (or areal_density, or density with thickness)")
    if "youngs_modulus" in r.data:
        r.number("youngs_modulus", 0, True, DBL_MAX, False, "a Young's modulus > 0 Pa")
        r.number_or("poisson_ratio", 1.0 / 3.0, 0, False, 0.5, True, "a Poisson ratio 0 <= nu < 0.5")
        m["ks"] = 1.0  # replaced from the geometry
    else:
        if "poisson_ratio" in r.data:
            r.fail("poisson_ratio", "is used only with youngs_modulus; expected it too")
        m["ks"] = r.number("ks", 0, True, DBL_MAX, False, "an edge spring constant > 0 N/m (or youngs_modulus with thickness)")
    ratio = "damping_ratio" in r.data
    if ratio:
        r.number("damping_ratio", 0, False, 100, False, "a damping ratio 0 <= z <= 100 (1: critical)")
        m["kd"] = 0.0
    else:
        m["kd"] = r.number("kd", 0, False, DBL_MAX, False, "an edge damping constant >= 0 N s/m (or damping_ratio)")
    m["kr"] = r.number("kr", 0, True, 1, False, "a rest length factor 0 < kr <= 1 ([0042])")
    if "home_stiffness" in r.data:
        r.number("home_stiffness", 0, True, DBL_MAX, False, "a home stiffness > 0 N/m per m^2")
    else:
        r.number("home_ks", 0, False, DBL_MAX, False, "a home spring constant >= 0 N/m (or home_stiffness)")
    if not ratio:
        r.number("home_kd", 0, False, DBL_MAX, False, "a home damping constant >= 0 N s/m (or damping_ratio)")
    if "cut_force_threshold" in r.data:
        r.require_feature("cut_force_threshold", "cutting")
        m["cut_force_threshold"] = r.number("cut_force_threshold", 0, True, DBL_MAX, False, "a cutting force threshold > 0 N")
    if "cut_hysteresis" in r.data:
        r.require_feature("cut_hysteresis", "cutting")
        m["cut_hysteresis"] = r.number("cut_hysteresis", 0, False, 0.99, False, "a share 0 <= h <= 0.99 ([0117])")
    if "cut_give" in r.data:
        r.require_feature("cut_give", "cutting")
        m["cut_give"] = r.number("cut_give", 0, False, 1, False, "a share 0 <= g <= 1 ([0112])")
    if "cut_new_node_home" in r.data:
        r.require_feature("cut_new_node_home", "cutting")
        r.string("cut_new_node_home", ("surface", "where_made"), "where a cut's new node rests ([0115])")
    law = r.string_or("spring_law", "hooke", ("hooke", "power"), "a spring law ([0130])")
    if "spring_power" in r.data:
        if law != "power":
            r.fail("spring_power", f'value {_show(r.data["spring_power"])} needs spring_law = "power" (spring_law is "{law}")')
        m["spring_power"] = r.number("spring_power", 1, False, 10, False, "an exponent 1 <= p <= 10 ([0130])")
    elif law == "power":
        m["spring_power"] = 2.0  # [0130]: "the distance between the nodes squared"
    if "return_scale" in r.data:
        m["return_scale"] = r.number("return_scale", 0, True, 1000, False,
                                     "a return half-spring scale 0 < s <= 1000 (claims 10-12, 40-44)")
    if "half_edge_springs" in r.data and not isinstance(r.data["half_edge_springs"], bool):
        r.fail("half_edge_springs", f'value {_show(r.data["half_edge_springs"])} is not true or false ([0067])')
    if "friction" in r.data:
        r.require_feature("friction", "friction")
        m["friction"] = r.number("friction", 0, False, DBL_MAX, False, "a friction coefficient >= 0")
    return m


Vec = tuple[float, float, float]
PLACEMENT_KEYS = ("translate", "center", "up", "euler_deg", "axis_angle")
WIRE_RANGE = 0.32767  # m: tool points and patch nodes are i16 x 10 um on the wire (protocol/spec/messages.yaml)
WIRE_RESOLUTION = 1e-5
SLIVER_ANGLE_DEG = 10.0
SHORT_EDGE_SHARE = 0.1
_DEG_TO_RAD = 3.14159265358979323846 / 180.0


def _g3(v: float) -> str:
    return "%.3g" % v


@dataclass
class _Placement:
    """The C++ loader's Placement (scene.cpp): scaled, centred, turned (up, euler_deg, axis_angle), translated."""
    scale: float = 1.0
    center: bool = False
    up: int = 2
    euler: Vec | None = None
    axis: Vec | None = None
    angle_deg: float = 0.0
    translate: Vec = (0.0, 0.0, 0.0)


def _turn_about(axis: int, deg: float, v: Vec) -> Vec:
    a = deg * _DEG_TO_RAD
    c, sn = math.cos(a), math.sin(a)
    if axis == 0:
        return (v[0], c * v[1] - sn * v[2], sn * v[1] + c * v[2])
    if axis == 1:
        return (c * v[0] + sn * v[2], v[1], -sn * v[0] + c * v[2])
    return (c * v[0] - sn * v[1], sn * v[0] + c * v[1], v[2])


def _place(pl: _Placement, nodes: list[Vec]) -> list[Vec]:
    out = [(x * pl.scale, y * pl.scale, z * pl.scale) for x, y, z in nodes]
    if pl.center:
        lo = [min(v[k] for v in out) if out else DBL_MAX for k in range(3)]
        hi = [max(v[k] for v in out) if out else -DBL_MAX for k in range(3)]
        mid = [0.5 * (lo[k] + hi[k]) for k in range(3)]
        out = [(v[0] - mid[0], v[1] - mid[1], v[2] - mid[2]) for v in out]
    res: list[Vec] = []
    for v in out:
        if pl.up == 1:
            v = (v[0], -v[2], v[1])
        elif pl.up == 0:
            v = (-v[2], v[1], v[0])
        if pl.euler is not None:
            v = _turn_about(2, pl.euler[2], _turn_about(1, pl.euler[1], _turn_about(0, pl.euler[0], v)))
        if pl.axis is not None:
            a = pl.angle_deg * _DEG_TO_RAD
            c, sn = math.cos(a), math.sin(a)
            k = pl.axis
            cr = (k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0])
            d = k[0] * v[0] + k[1] * v[1] + k[2] * v[2]
            v = tuple(v[i] * c + cr[i] * sn + k[i] * (d * (1.0 - c)) for i in range(3))  # type: ignore[assignment]
        res.append((v[0] + pl.translate[0], v[1] + pl.translate[1], v[2] + pl.translate[2]))
    return res


def _read_placement(r: "_Table") -> _Placement:
    pl = _Placement()
    t = r.data
    if "translate" in t:
        pl.translate = r.vec3_of(t["translate"], "translate", False, "[x, y, z] in m")
    if "center" in t:
        if not isinstance(t["center"], bool):
            r.fail("center", f"value {_show(t['center'])} is not true or false")
        pl.center = t["center"]
    if "up" in t:
        pl.up = ("x", "y", "z").index(r.string("up", ("x", "y", "z"), "the mesh's up axis"))
    if "euler_deg" in t:
        pl.euler = r.vec3_of(t["euler_deg"], "euler_deg", False, "[about x, about y, about z] in degrees")
    if "axis_angle" in t:
        v = t["axis_angle"]
        expected = "[axis x, axis y, axis z, angle in degrees]"
        if not isinstance(v, list) or len(v) != 4:
            r.fail("axis_angle", f"value {_show(v)} is not an array of 4 numbers; expected {expected}")
        x = [r.number_of(e, f"axis_angle[{i}]", -DBL_MAX, False, DBL_MAX, False, expected) for i, e in enumerate(v)]
        n = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
        if not n > 0:
            r.fail("axis_angle", f"the axis is zero; expected {expected} with a non-zero axis")
        pl.axis = (x[0] / n, x[1] / n, x[2] / n)
        pl.angle_deg = x[3]
    return pl


def _inferred_unit(nodes: Sequence[Vec], where: str, warnings: list[str]) -> float:
    """The C++ inferred_unit: an OBJ over 1 m across without units or scale is read in dm, cm or mm."""
    fin = [v for v in nodes if all(math.isfinite(c) for c in v)]
    if not fin:
        return 1.0
    d = max(max(v[k] for v in fin) - min(v[k] for v in fin) for k in range(3))
    if not d > 1.0:
        return 1.0
    names, units = ("dm", "cm", "mm"), (0.1, 0.01, 0.001)
    best = 0
    for k in (1, 2):
        if abs(math.log10(d * units[k] / 0.1)) < abs(math.log10(d * units[best] / 0.1)):
            best = k
    warnings.append(f"{where}: no units given and the OBJ is {_g3(d)} units across, too large for metres: read as "
                    f"{names[best]} ({_g3(d * units[best])} m across); expected units = \"m\", \"dm\", \"cm\" or \"mm\" "
                    "in the mesh table to say which")
    return units[best]


@dataclass
class MeshQuality:
    """host/mesh quality.hpp's MeshQuality, computed the same way."""
    nodes: int = 0
    faces: int = 0
    edges: int = 0
    min_angle_deg: float = 180.0
    min_angle_face: int = 0
    sliver_faces: int = 0
    edge_min: float = 0.0
    edge_mean: float = 0.0
    edge_max: float = 0.0
    edge_min_a: int = 0
    edge_min_b: int = 0
    boundary_edges: int = 0
    boundary_loops: int = 0
    components: int = 0
    genus: int = 0
    ends: list[tuple[int, int]] = field(default_factory=list)


def _angle(nodes: Sequence[Vec], a: int, b: int, d: int) -> float:
    u, v = _sub(nodes[b], nodes[a]), _sub(nodes[d], nodes[a])
    cosine = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (math.sqrt(_norm2(u)) * math.sqrt(_norm2(v)))
    return math.acos(min(max(cosine, -1.0), 1.0)) * (180.0 / 3.14159265358979323846)


def mesh_quality(nodes: Sequence[Vec], faces: Sequence[tuple[int, int, int]]) -> MeshQuality:
    """The C++ mesh_quality of a valid surface. O(N + F)."""
    q = MeshQuality(nodes=len(nodes), faces=len(faces))
    edge_of: dict[tuple[int, int], int] = {}
    count: list[int] = []
    directed: set[tuple[int, int]] = set()
    root = list(range(len(nodes)))

    def find(x: int) -> int:
        while root[x] != x:
            root[x] = root[root[x]]
            x = root[x]
        return x

    for f, t in enumerate(faces):
        sliver = False
        for c in range(3):
            a, b, d = t[c], t[(c + 1) % 3], t[(c + 2) % 3]
            deg = _angle(nodes, a, b, d)
            if deg < q.min_angle_deg:
                q.min_angle_deg, q.min_angle_face = deg, f
            sliver = sliver or deg < SLIVER_ANGLE_DEG
            key = (min(a, b), max(a, b))
            if key not in edge_of:
                edge_of[key] = len(q.ends)
                q.ends.append((a, b))
                count.append(0)
            count[edge_of[key]] += 1
            directed.add((a, b))
            ra, rb = find(a), find(b)
            if ra != rb:
                root[max(ra, rb)] = min(ra, rb)
        q.sliver_faces += 1 if sliver else 0
    q.edges = len(q.ends)
    total = 0.0
    q.edge_min = math.inf
    nxt: dict[int, int] = {}
    for e, (a, b) in enumerate(q.ends):
        length = math.sqrt(_norm2(_sub(nodes[b], nodes[a])))
        total += length
        if length < q.edge_min:
            q.edge_min, q.edge_min_a, q.edge_min_b = length, a, b
        q.edge_max = max(q.edge_max, length)
        if count[e] == 1:
            q.boundary_edges += 1
            if (a, b) in directed:
                nxt[a] = b
            else:
                nxt[b] = a
    q.edge_mean = total / len(q.ends) if q.ends else 0.0
    if not q.ends:
        q.edge_min = 0.0
    seen: set[int] = set()
    for s0 in sorted(nxt):
        if s0 in seen:
            continue
        q.boundary_loops += 1
        v = s0
        while v not in seen and v in nxt:
            seen.add(v)
            v = nxt[v]
    q.components = sum(1 for i in range(len(nodes)) if find(i) == i)
    chi = q.nodes - q.edges + q.faces
    q.genus = int((2 * q.components - chi - q.boundary_loops) / 2)
    return q


def format_quality(q: MeshQuality) -> str:
    """The C++ format_quality, word for word."""
    bound = "closed" if q.boundary_loops == 0 else f"{q.boundary_loops} boundary loop(s) ({q.boundary_edges} edges)"
    return (f"quality: {q.nodes} nodes, {q.faces} faces, {q.edges} edges, min angle {_g3(q.min_angle_deg)} deg "
            f"(face {q.min_angle_face}), edges {_g3(q.edge_min)} .. {_g3(q.edge_max)} m (mean {_g3(q.edge_mean)}), "
            f"{bound}, {q.components} component(s), genus {q.genus}")


def quality_warnings(q: MeshQuality, where: str) -> list[str]:
    """The C++ quality_warnings, word for word."""
    out = []
    if q.sliver_faces > 0:
        out.append(f"{where}: {q.sliver_faces} face(s) with a corner under {_g3(SLIVER_ANGLE_DEG)} degrees (smallest "
                   f"{_g3(q.min_angle_deg)} degrees at face {q.min_angle_face}): slivers stiffen the mesh and lower the "
                   f"stable step; expected corners of {_g3(SLIVER_ANGLE_DEG)} degrees or more (remesh the OBJ)")
    if q.edges > 0 and q.edge_min < SHORT_EDGE_SHARE * q.edge_mean:
        out.append(f"{where}: shortest edge {_g3(q.edge_min)} m (vertices {q.edge_min_a + 1} and {q.edge_min_b + 1}) is "
                   f"{_g3(q.edge_min / q.edge_mean)} of the mean {_g3(q.edge_mean)} m: it sets the stable step; expected "
                   f"edges of at least {_g3(SHORT_EDGE_SHARE)} x the mean (remesh the OBJ)")
    return out


def _check_wire_range(r: "_Table", nodes: Sequence[Vec], q: MeshQuality, line: int) -> None:
    """The C++ check_wire_range (scenes with contact)."""
    for i, v in enumerate(nodes):
        for k in range(3):
            if abs(v[k]) > WIRE_RANGE:
                r.fail("", f"node {i} at ({_g3(v[0])}, {_g3(v[1])}, {_g3(v[2])}) m: {'xyz'[k]} = {_g3(v[k])} m is outside "
                       "the wire range +-0.32767 m of tool positions (tool_state.point, i16 x 10 um); expected every node "
                       "within it (set units, scale, center or translate)", line=line)
    for e, (a, b) in enumerate(q.ends):
        length = math.sqrt(_norm2(_sub(nodes[a], nodes[b])))
        if length > 0.5 * WIRE_RANGE:
            r.fail("", f"edge {e} (nodes {a}, {b}) is {_g3(length)} m long: a patch's nodes are sent relative to its face "
                   "centre within +-0.32767 m (i16 x 10 um); expected edges up to 0.164 m (refine the mesh)", line=line)
        if length < WIRE_RESOLUTION:
            r.fail("", f"edge {e} (nodes {a}, {b}) is {_g3(length)} m long, under the wire's 1e-05 m resolution (its "
                   "faces collapse on the board); expected edges of at least 1e-05 m (merge the vertices)", line=line)


def inner_layer(nodes: Sequence[Vec], faces: Sequence[tuple[int, int, int]], depth: float) -> tuple[list[Vec], int | None]:
    """The C++ make_inner_layer: every node moved `depth` inwards along its area-weighted normal; and the first face
    the move folds over (its normal against the outer face's), or None."""
    def sub(a: Vec, b: Vec) -> Vec:
        return (a[0] - b[0], a[1] - b[1], a[2] - b[2])

    def cross(a: Vec, b: Vec) -> Vec:
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])

    normal = [(0.0, 0.0, 0.0)] * len(nodes)
    for f in faces:
        n = cross(sub(nodes[f[1]], nodes[f[0]]), sub(nodes[f[2]], nodes[f[0]]))
        for v in f:
            normal[v] = (normal[v][0] + n[0], normal[v][1] + n[1], normal[v][2] + n[2])
    inner = []
    for p, n in zip(nodes, normal):
        length = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        k = depth / length if length > 0 else 0.0
        inner.append((p[0] - n[0] * k, p[1] - n[1] * k, p[2] - n[2] * k))
    for i, f in enumerate(faces):
        no = cross(sub(nodes[f[1]], nodes[f[0]]), sub(nodes[f[2]], nodes[f[0]]))
        ni = cross(sub(inner[f[1]], inner[f[0]]), sub(inner[f[2]], inner[f[0]]))
        if not no[0] * ni[0] + no[1] * ni[1] + no[2] * ni[2] > 0:
            return inner, i
    return inner, None


def _inner_layer(r: _Table, name: str, mat: dict[str, float], nodes: list[Vec], faces: list[tuple[int, int, int]],
                 q: MeshQuality, p: str, line: int) -> list[str]:
    """inner_depth on an OBJ mesh, as the C++ loader: objects <name>/outer and <name>/inner."""
    r.require_feature("inner_depth", "layers")
    depth = r.number("inner_depth", 0, True, DBL_MAX, False, "an inner layer depth > 0 m")
    r.number_or("connector_ks", mat["ks"], 0, True, DBL_MAX, False, "a connecting spring constant > 0 N/m")
    r.number_or("connector_kd", mat["kd"], 0, False, DBL_MAX, False, "a connecting damping constant >= 0 N s/m")
    r.number_or("connector_kr", mat["kr"], 0, True, 1, False, "0 < connector_kr <= 1")
    if q.boundary_loops != 0:
        r.fail("inner_depth", f"the surface has {q.boundary_loops} open boundary loop(s); expected a closed surface for "
               "an inner layer")
    inner, folded = inner_layer(nodes, faces, depth)
    if folded is not None:
        r.fail("inner_depth", f"generator.inner_depth = {depth:f}: bad parameter; expected a depth that keeps every "
               f"inner face the right way round (face {folded} folds over: the surface is thinner than about twice the "
               "depth there or too sharply curved)")
    r.ctx.warnings.extend(quality_warnings(q, f"{p}: object '{name}/outer'"))
    for suffix, surface in (("/outer", nodes), ("/inner", inner)):
        sq = q if suffix == "/outer" else mesh_quality(surface, faces)
        if suffix == "/inner":  # the offset can shrink triangles where the surface curves inwards
            r.ctx.warnings.extend(quality_warnings(sq, f"{p}: object '{name}/inner'"))
        r.ctx.quality.append((name + suffix, sq))
        if "contact" in r.ctx.features:
            _check_wire_range(r, surface, sq, line)
    return [name + "/outer", name + "/inner"]


def _mesh(obj: _Table, name: str, mat: dict[str, float]) -> list[str]:
    """Checks the mesh table; returns the object names it creates."""
    t = obj.req("mesh", 'a mesh table {generator = ...} or {obj = "file.obj"}')
    if not isinstance(t, dict):
        obj.fail("mesh", f"value {_show(t)} is not a table; expected a table")
    path = obj.key_path("mesh")
    line = obj.ctx.line(path)
    if ("generator" in t) == ("obj" in t):
        obj.fail("mesh", 'needs exactly one of generator or obj; expected {generator = "disc", ...} or {obj = "file.obj"}')
    if "obj" in t:
        r = _Table(obj.ctx, t, path, line, ("obj", "units", "scale", "inner_depth", "connector_ks", "connector_kd",
                                            "connector_kr") + PLACEMENT_KEYS)
        file = r.string("obj", (), "an OBJ file path relative to the scene file")
        pl = _read_placement(r)
        pl.scale = r.number_or("scale", 1.0, 0, True, DBL_MAX, False, "a scale factor > 0")
        if "units" in t:
            u = r.string("units", ("m", "dm", "cm", "mm"), "the OBJ's length unit")
            pl.scale *= {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001}[u]
        p = _cpp_path_join(obj.ctx.base, file)
        try:
            nodes, faces = read_obj(p, obj.ctx.warnings)
        except MeshError as e:
            r.fail("obj", f"cannot use the OBJ file: {e}")
        _check_size(r, len(nodes))
        if "units" not in t and "scale" not in t:
            where = f"{obj.ctx.file}:{line}" if line > 0 else obj.ctx.file
            pl.scale = _inferred_unit(nodes, f"{where}: {path}", obj.ctx.warnings)
        # As the C++ loader: placed, then validated and built, then its quality and the wire range.
        nodes = _place(pl, nodes)
        try:
            validate_mesh(nodes, faces, MeshContext(p, name))
        except MeshError as e:
            obj.fail("mesh", f"invalid mesh: {e}", line=line)
        q = mesh_quality(nodes, faces)
        if "inner_depth" in t:
            return _inner_layer(r, name, mat, nodes, faces, q, p, line)
        for k in ("connector_ks", "connector_kd", "connector_kr"):
            if k in t:
                r.fail(k, f"is only used with inner_depth; expected inner_depth with it or no {k}")
        obj.ctx.warnings.extend(quality_warnings(q, f"{p}: object '{name}'"))
        obj.ctx.quality.append((name, q))
        if "contact" in obj.ctx.features:
            _check_wire_range(r, nodes, q, line)
        return [name]
    gen = t["generator"]
    if not isinstance(gen, str):
        obj.fail("mesh.generator", f"value {_show(gen)} is not a string; expected one of " + ", ".join(GENERATORS))
    if gen == "grid":
        r = _Table(obj.ctx, t, path, line, ("generator", "nx", "ny", "width", "height") + PLACEMENT_KEYS)
        nx = r.integer("nx", 1, 4096, "cells along x, 1..4096")
        ny = r.integer("ny", 1, 4096, "cells along y, 1..4096")
        r.number("width", 0, True, DBL_MAX, False, "a width > 0 m")
        r.number("height", 0, True, DBL_MAX, False, "a height > 0 m")
        _read_placement(r)
        _check_size(r, (nx + 1) * (ny + 1))
    elif gen == "disc":
        r = _Table(obj.ctx, t, path, line, ("generator", "radius", "rings") + PLACEMENT_KEYS)
        r.number("radius", 0, True, DBL_MAX, False, "a radius > 0 m")
        rings = r.integer("rings", 1, 1024, "rings 1..1024")
        _read_placement(r)
        _check_size(r, 1 + 3 * rings * (rings + 1))
    elif gen == "icosphere":
        r = _Table(obj.ctx, t, path, line, ("generator", "radius", "subdivisions") + PLACEMENT_KEYS)
        r.number("radius", 0, True, DBL_MAX, False, "a radius > 0 m")
        sub = r.integer("subdivisions", 0, 7, "subdivisions 0..7")
        _read_placement(r)
        _check_size(r, 10 * 4**sub + 2)
    elif gen == "layered_organ":
        r = _Table(obj.ctx, t, path, line,
                   ("generator", "radii", "inner_scale", "subdivisions", "connector_ks", "connector_kd", "connector_kr") + PLACEMENT_KEYS)
        r.require_feature("generator", "layers")
        r.vec3_of(r.req("radii", "[a, b, c] semi-axes in m"), "radii", True, "semi-axes > 0 m")
        r.number("inner_scale", 0, True, 1, True, "0 < inner_scale < 1")
        r.integer("subdivisions", 0, 6, "subdivisions 0..6")
        _read_placement(r)
        r.number_or("connector_ks", mat["ks"], 0, True, DBL_MAX, False, "a connecting spring constant > 0 N/m")
        r.number_or("connector_kd", mat["kd"], 0, False, DBL_MAX, False, "a connecting damping constant >= 0 N s/m")
        r.number_or("connector_kr", mat["kr"], 0, True, 1, False, "0 < connector_kr <= 1")
        _check_size(r, 2 * (10 * 4 ** r.data["subdivisions"] + 2))
        return [name + "/outer", name + "/inner"]
    else:
        obj.fail("mesh.generator", f"value {_show(gen)} is not allowed; expected one of " + ", ".join(GENERATORS))
    return [name]


def check_text(text: str, file: str, base: str | Path, warnings: list[str] | None = None) -> SceneSummary:
    """Validates scene text (OBJ paths relative to `base`, as the C++ parse_scene); raises SceneError
    at the first problem. Warnings (duplicate OBJ vertices) are appended to `warnings` as they are
    found, also when an error follows, and are in the summary."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        # tomllib reports "(at line N, column M)" or, for an unterminated construct, "(at end of
        # document)": then the last line. (Syntax error lines come from two different parsers and may
        # differ from toml++'s for the same file; schema error lines do not.)
        m = re.search(r"at line (\d+)", str(e))
        line = int(m.group(1)) if m else max(1, text.count("\n") + (0 if text.endswith("\n") else 1))
        raise SceneError(file, line, "", f"TOML syntax error: {e}") from None
    ctx = _Ctx(file, str(base), key_lines(text), warnings=warnings if warnings is not None else [])
    root = _Table(ctx, data, "", 1, ("scene", "solver", "object", "tool", "connector"))

    sc = root.sub("scene", ("name", "description", "features", "contact_point"), "a [scene] table with name and features")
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
    if "contact_point" in sc.data:  # placed on the surface by the C++ loader (it has the generated meshes)
        sc.require_feature("contact_point", "contact")
        cp = sc.data["contact_point"]
        if not isinstance(cp, list) or len(cp) != 2:
            sc.fail("contact_point", f"value {_show(cp)} is not an array of 2 numbers; expected [x, y] in m")
        for k, v in enumerate(cp):
            sc.number_of(v, f"contact_point[{k}]", -DBL_MAX, False, DBL_MAX, False, "[x, y] in m")

    so = root.sub("solver", ("dt", "integrator", "substeps", "policy", "min_displacement", "min_force", "max_level",
                             "settle_pretension"),
                  "a [solver] table with dt")
    so.number("dt", 0, True, 1.0, False, "a time step 0 < dt <= 1 s")
    so.string_or("integrator", "symplectic_euler", INTEGRATORS, "an integrator")
    so.integer_or("substeps", 1, 1, 1000, "substeps 1..1000")
    so.string_or("policy", "substep", POLICIES, "a stability policy")
    so.number_or("min_displacement", 1e-7, 0, False, 1.0, False, "a displacement threshold 0 <= d <= 1 m")
    so.number_or("min_force", -1.0, 0, False, 1e6, False, "a force threshold 0 <= F <= 1e6 N")
    so.integer_or("max_level", 0, 1, 1000000, "a level cap 1..1000000")
    if "settle_pretension" in so.data and not isinstance(so.data["settle_pretension"], bool):
        so.fail("settle_pretension", f'value {_show(so.data["settle_pretension"])} is not true or false')

    objects = _table_array(root, "object")
    if not objects:
        root.fail("object", "missing; expected at least one [[object]] section", line=1)
    names: list[str] = []
    first_power = 0.0
    for i, o in enumerate(objects):
        path = f"object[{i}]"
        r = _Table(ctx, o, path, ctx.line(path), ("name", "mesh", "material"))
        oname = r.string("name", (), "a non-empty object name")
        if "/" in oname:
            r.fail("name", f'value "{oname}" contains \'/\'; expected a name without \'/\' (reserved for layers)')
        if any(n == oname or n.startswith(oname + "/") for n in names):
            r.fail("name", f'value "{oname}" is used twice; expected unique object names')
        mat = _material(r)
        power = mat.get("spring_power", 0.0)
        if i == 0:
            first_power = power
        elif power != first_power:
            r.fail("material", f"spring power {_fmt(power)} differs from object[0]'s {_fmt(first_power)}; "
                   "expected one spring law in a scene ([0130]; 0: Hooke)", line=ctx.line(path + ".material"))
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

    return SceneSummary(file, name, list(ctx.features), names, tools, len(conns), list(ctx.warnings), list(ctx.quality))


def check_file(path: str | Path, warnings: list[str] | None = None) -> SceneSummary:
    """Validates one scene file; raises SceneError (also for an unreadable file). See check_text."""
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SceneError(str(path), 0, "", f"cannot read the scene file ({e}); expected a readable UTF-8 TOML file") from None
    # OBJ paths are relative to the scene's directory spelled as the C++ loader spells it (its
    # parent_path), so both name the same OBJ path in messages.
    return check_text(text, str(path), os.path.dirname(str(path)), warnings)


def main(argv: Iterable[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim-scene", description="Validate hapticsim scene files (TOML).",
                        exit_codes="0 every scene valid, 2 bad command line or an invalid scene (one line on stderr "
                                   "per problem)")
    ap.add_argument("scenes", nargs="+", help="scene files")
    ap.add_argument("-q", "--quiet", action="store_true", help="print warnings and errors only")
    try:
        args = ap.parse_args(list(argv) if argv is not None else None)
    except SystemExit as e:
        return int(e.code or 0)
    rc = 0
    for s in args.scenes:
        # Warnings first, on stderr, as the C++ loader prints them while it reads (before any error).
        warnings: list[str] = []
        summary: SceneSummary | None = None
        error: SceneError | None = None
        try:
            summary = check_file(s, warnings)
        except SceneError as e:
            error = e
        for w in warnings:
            print(f"warning: {w}", file=sys.stderr)
        if summary is None:
            print(f"error: {error}", file=sys.stderr)
            rc = 2
            continue
        if not args.quiet:
            print(f"{s}: scene '{summary.name}' OK: objects {', '.join(summary.objects)}; "
                  f"tools {', '.join(summary.tools) or 'none'}; features {', '.join(summary.features)}")
            for oname, q in summary.quality:
                print(f"  object '{oname}': {format_quality(q)}")
    return rc


if __name__ == "__main__":
    sys.exit(main())
