#!/usr/bin/env python3
"""Generates every artefact of the protocol from protocol/spec/messages.yaml.

    python protocol/generator/generate.py            # rewrite the committed files in place
    python protocol/generator/generate.py --out DIR  # write the same tree below DIR (CI diffs it: freshness)

Outputs (paths relative to the repository root):
    protocol/include/protocol/spec_enums.hpp, spec_board.hpp, spec_registers.hpp,
        spec_messages.hpp, spec_testing.hpp                                             C++ header-only codec
    tools/hapticsim/protocol/_spec.py                                                   Python message set
    protocol/generated/hapticsim.dbc                                                    DBC (CAN FD)
    protocol/README.md (the blocks between <!-- generated:NAME --> markers)             tables
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))

import emit_cpp  # noqa: E402
import emit_dbc  # noqa: E402
import emit_py  # noqa: E402
from spec_model import INT_RANGE, SCALAR_SIZE, Spec, SpecError, load  # noqa: E402


def _busload_module():  # type: ignore[no-untyped-def]
    # Loaded by path: the package __init__ imports _spec.py, which may be the stale file being regenerated.
    path = ROOT / "tools" / "hapticsim" / "protocol" / "busload.py"
    spec = importlib.util.spec_from_file_location("_hapticsim_busload", path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def _range(f) -> str:  # type: ignore[no-untyped-def]
    if f.type == "fixed":
        lo, hi = INT_RANGE[f.base]
        return f"{lo * f.scale:.6g} .. {hi * f.scale:.6g}"
    if f.base == "f32":
        return "finite"
    if f.type in ("enum", "flags", "array"):
        return ""
    if f.valid is not None:
        return f.valid.text
    lo, hi = INT_RANGE[f.base]
    return f"{lo} .. {hi}"


def _type_text(f) -> str:  # type: ignore[no-untyped-def]
    if f.type == "fixed":
        t = f"{f.base} fixed"
    elif f.type == "enum":
        t = f"enum {f.of}"
    elif f.type == "flags":
        t = f"{f.base} flags {f.of}"
    elif f.type == "array":
        return f"{f.of}[{f.count_field}], max {f.max}"
    elif f.names:
        t = f"u8 (ids of {f.names}; any value decodes)"
    else:
        t = f.base
    return f"{t} x{f.count}" if f.count > 1 else t


def readme_blocks(spec: Spec) -> dict[str, str]:
    bl = _busload_module()
    blocks: dict[str, str] = {}
    fd = spec.profiles.get("fd")
    cl = spec.profiles.get("classic")
    lines = ["| id | message | direction | payload (B) | FD frames | classic frames | rate FD / classic (Hz; events: budget) | purpose |",
             "|---|---|---|---:|---:|---:|---:|---|"]
    for m in spec.messages:
        sizes = f"{m.min_size}" if m.min_size == m.max_size else f"{m.min_size}..{m.max_size}"
        n_fd = len(bl.frame_lengths(m.max_size, m.multi_frame or m.max_size > 64, True))
        n_cl = len(bl.frame_lengths(m.max_size, m.multi_frame or m.max_size > 8, False))
        rate = " / ".join(f"{p.rates.get(m.name, 0):g}" if m.name in p.rates else "event" for p in (fd, cl) if p)
        d = "board -> host" if m.dir == "b2h" else "host -> board"
        lines.append(f"| 0x{m.id:03X} | `{m.name}` | {d} | {sizes} | {n_fd} | {n_cl} | {rate} | {m.doc} |")
    blocks["messages"] = "\n".join(lines)

    fl: list[str] = []
    for m in spec.messages:
        fl.append(f"#### `{m.name}` (0x{m.id:03X})\n")
        fl.append("| # | field | wire type | unit | resolution | range | notes |")
        fl.append("|---:|---|---|---|---|---|---|")
        for i, f in enumerate(m.fields):
            res = f"{f.scale:g}" if f.type == "fixed" else ""
            note = f.doc
            if f.if_feature:
                note = f"only with feature `{f.if_feature}`. " + note
            if f.is_count:
                note = "count of the following array. " + note
            fl.append(f"| {i} | `{f.name}` | {_type_text(f)} | {f.unit} | {res} | {_range(f)} | {note} |")
        for sp in m.spans:
            cf = next(x.count_field for x in m.fields if x.name == sp.array)
            fl.append(f"\nIndices: `{sp.first} + {cf} <= {sp.within}` ({sp.within_name}), else `out_of_range`.")
        fl.append("")
    for st in spec.structs.values():
        fl.append(f"#### struct `{st.name}` ({st.size} B)\n")
        if st.doc:
            fl.append(st.doc + "\n")
        fl.append("| field | wire type | unit | resolution | range | notes |")
        fl.append("|---|---|---|---|---|---|")
        for f in st.fields:
            res = f"{f.scale:g}" if f.type == "fixed" else ""
            fl.append(f"| `{f.name}` | {_type_text(f)} | {f.unit} | {res} | {_range(f)} | {f.doc} |")
        fl.append("")
    blocks["fields"] = "\n".join(fl).rstrip()

    el: list[str] = []
    for e in spec.enums.values():
        if e.name == "register":
            continue
        el.append(f"- `{e.name}` (u8): " + ", ".join(f"{n} = {v}" for n, v in e.values.items()) + f". {e.doc}")
    for f in spec.flags.values():
        el.append(f"- `{f.name}` ({f.base} flags): " + ", ".join(f"{n} = bit {b}" for n, b in f.bits.items())
                  + f". {f.doc}")
    blocks["enums"] = "\n".join(el)

    b = spec.board
    assert b is not None
    named = {tuple(v): k for k, v in b.state_sets.items()}

    def states_text(states: list[str]) -> str:
        return named.get(tuple(states), ", ".join(states))

    rl = ["| id | register | type | unit | min | max | default | writable in | needs | meaning |",
          "|---|---|---|---|---:|---:|---:|---|---|---|"]
    for r in spec.registers:
        needs = f"feature `{r.feature}`" if r.feature else ""
        if r.values:
            needs = (needs + "; " if needs else "") + f"built-in {r.values}"
        rl.append(f"| 0x{r.id:02X} | `{r.name}` | {r.type} | {r.unit} | {r.min:g} | {r.max:g} | {r.default:g} | "
                  f"{states_text(r.writable_in)} | {needs} | {r.doc} |")
    blocks["registers"] = "\n".join(rl)

    events = list(spec.enums["board_event"].values)
    sl = ["| state | " + " | ".join(f"`{e}`" for e in events) + " | outputs |",
          "|---|" + "---|" * len(events) + "---|"]
    for st, row in b.transitions.items():
        cells = " | ".join(row.get(e, "") for e in events)
        sl.append(f"| `{st}` | {cells} | {'driven' if st in b.driving else 'off'} |")
    sl.append("")
    sl.append("An empty cell is a rejected event (the state stays). " + ", ".join(
        f"`{k}` = {', '.join(v) if v else 'no state'}" for k, v in b.state_sets.items()) + ".")
    sl.append("")
    sl.append("| command | raises event | only on a lock-step board |")
    sl.append("|---|---|---|")
    for op, c in b.commands.items():
        sl.append(f"| `{op}` | {c.get('event', '')} | {'yes' if c.get('lockstep') else ''} |")
    fb = spec.flags["fault_bits"]
    if fb.groups:
        sl.append("")
        sl.append("Fault classes (`fault_bits`): " + "; ".join(f"`{g}`: {', '.join(m)}" for g, m in fb.groups.items())
                  + "; every other bit is cleared by `clear_fault` (and by a new handshake).")
    blocks["board"] = "\n".join(sl)

    shapes = {}
    for m in spec.messages:
        arrays = [f for f in m.fields if f.type == "array"]
        if len(arrays) == 1:
            header = sum(f.wire_size for f in m.fields if f.type != "array" and not f.if_feature)
            shapes[m.name] = bl.MessageShape(m.name, m.max_size, m.multi_frame, header,
                                             spec.structs[arrays[0].of].size, arrays[0].max)
        else:
            shapes[m.name] = bl.MessageShape(m.name, m.max_size, m.multi_frame)
    bursts = [(m.name, m.max_size) for m in spec.messages if m.multi_frame]
    tables = []
    for name, p in spec.profiles.items():
        prof = {"doc": p.doc, "fd": p.fd, "nominal_bitrate": p.nominal_bitrate, "data_bitrate": p.data_bitrate,
                "load_limit": p.load_limit, "rates": p.rates, "nodes": p.nodes}
        tables.append(bl.markdown_table(name, prof, shapes, bursts))
        total = sum(r.load for r in bl.profile_load(prof, shapes))
        if total > p.load_limit:
            raise SpecError(f"{spec.path}: profiles.{name}: bus load {total * 100:.2f} % exceeds the limit "
                            f"{p.load_limit * 100:.0f} %")
    blocks["busload"] = "\n\n".join(tables)
    return blocks


def fill_readme(text: str, blocks: dict[str, str]) -> str:
    for name, body in blocks.items():
        pat = re.compile(rf"(<!-- generated:{name} -->\n)(?:.*?\n)?(<!-- /generated:{name} -->)", re.S)
        if not pat.search(text):
            raise SpecError(f"protocol/README.md: marker <!-- generated:{name} --> ... <!-- /generated:{name} --> missing")
        text = pat.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)
    return text


def outputs(spec: Spec) -> dict[str, str]:
    readme = (ROOT / "protocol" / "README.md").read_text(encoding="utf-8")
    return {
        "protocol/include/protocol/spec_enums.hpp": emit_cpp.emit_enums(spec),
        "protocol/include/protocol/spec_board.hpp": emit_cpp.emit_board(spec),
        "protocol/include/protocol/spec_registers.hpp": emit_cpp.emit_registers(spec),
        "protocol/include/protocol/spec_messages.hpp": emit_cpp.emit_messages(spec),
        "protocol/include/protocol/spec_testing.hpp": emit_cpp.emit_testing(spec),
        "tools/hapticsim/protocol/_spec.py": emit_py.emit(spec),
        "protocol/generated/hapticsim.dbc": emit_dbc.emit(spec),
        "protocol/README.md": fill_readme(readme, readme_blocks(spec)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spec", type=Path, default=ROOT / "protocol" / "spec" / "messages.yaml")
    ap.add_argument("--out", type=Path, default=ROOT, help="root of the output tree (default: the repository)")
    args = ap.parse_args(argv)
    try:
        spec = load(args.spec)
        files = outputs(spec)
    except SpecError as e:
        print(f"generate.py: error: {e}", file=sys.stderr)
        return 2
    for rel, text in files.items():
        path = args.out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
