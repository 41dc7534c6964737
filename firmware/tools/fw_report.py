#!/usr/bin/env python3
"""Firmware measurements, printed as tables:

  1. code size and static RAM per image (arm-none-eabi-size), stack reservation shown separately;
  2. worst-case stack per entry point from GCC's -fstack-usage / -fcallgraph-info=su call graph;
  3. fast-loop cost per tick in instructions under QEMU with -icount shift=0, converted to microseconds
     at 170 MHz under a stated cycles-per-instruction assumption, for patch sizes 7, 16, 32, 64, with the
     safety-layer-only tick measured in the same run as the baseline;
  4. the modelled Cortex-M4F cycles of the boards' tick (firmware/tools/cycle_model.py): the instruction
     mix of a QEMU exec trace of the same ticks costed with the Cortex-M4 TRM's timings, so the CPI of the
     20 us verdict is measured instead of assumed: the target is judged on the model's high figure (the
     flat-CPI verdicts are kept beside it, and are the judged ones only with --no-cycle-model);
  5. optionally (--feature-sizes) the flash/RAM cost of each build-time feature switch, by rebuilding the
     QEMU image with that switch off.

Usage:
  fw_report.py --qemu-build build/fw-qemu [--stm32-build build/fw-stm32] [--feature-sizes]
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cycle_model  # noqa: E402
from check_image import Elf  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
QEMU_ELF = "firmware/board/qemu-mps2-an386/hapticsim_fw_qemu.elf"
STM32_ELF = "firmware/board/stm32g474/hapticsim_fw_stm32g474.elf"
CLOCK_HZ = 170e6
# Flat cycles-per-instruction conversions of the instruction counts: 1.25 ("typical") and 2.0 ("pessimistic").
# The cycle model (cycle_model.py) costs the traced instruction mix instead (zero wait states; its table prints
# the modelled CPI); its high figure is the judged one. Without the model (--no-cycle-model) the target is
# judged on the flat 2.0.
CPI_TYPICAL = 1.25
CPI_PESSIMISTIC = 2.0
TARGET_US_AT_32 = 20.0
FEATURES = ["CUTTING", "PUSH_FACE", "SHRINK_FACE", "FRICTION", "SECOND_TOOL"]
# Exception entry with the FPU context (lazy stacking reserves it): 26 words.
EXCEPTION_FRAME_BYTES = 104


def table(headers: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    line = lambda cells: "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(headers), sep] + [line(r) for r in rows])


# ----------------------------------------------------------------------------------------------- sizes
@dataclass
class Size:
    text: int
    data: int
    bss: int
    stack: int
    fast: int = 0  # .fasttext: the fast loop's code, counted in text (flash) and run from the fast code RAM

    @property
    def flash(self) -> int:
        return self.text + self.data

    @property
    def ram(self) -> int:
        return self.data + self.bss


def image_size(elf_path: Path) -> Size:
    out = subprocess.run(["arm-none-eabi-size", str(elf_path)], check=True, capture_output=True, text=True).stdout
    text, data, bss = (int(x) for x in out.splitlines()[1].split()[:3])
    elf = Elf(elf_path.read_bytes())
    syms = elf.symbols
    stack = syms.get("_estack", 0) - syms.get("_stack_limit", 0)
    sec = elf.sections.get(".fasttext")
    # (Counted only where it runs from its own RAM: load and run address differ.)
    fast = sec.size if sec is not None and syms.get("_sifasttext", sec.addr) != sec.addr else 0
    return Size(text, data, bss, stack, fast)


# ----------------------------------------------------------------------------------------------- stack
@dataclass
class Fn:
    title: str
    name: str
    frame: int | None  # None: no stack information (library code built without -fstack-usage)
    qualifier: str = ""
    callees: list[str] = field(default_factory=list)


NODE_RE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE_RE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
FRAME_RE = re.compile(r"(\d+) bytes \(([a-z,]+)\)")


def load_callgraph(build: Path, image_dir: str) -> dict[str, Fn]:
    fns: dict[str, Fn] = {}
    edges: list[tuple[str, str]] = []
    # (firmware/bench: the QEMU image's bench scenarios, absent from the other images' builds.)
    dirs = [build / "firmware" / "app", build / "firmware" / "board" / "cortex_m", build / "firmware" / "bench",
            build / image_dir]
    for d in (d for d in dirs if d.is_dir()):
        for ci in d.rglob("*.ci"):
            for line in ci.read_text(errors="replace").splitlines():
                if m := NODE_RE.match(line):
                    title, label = m.groups()
                    fr = FRAME_RE.search(label)
                    name = label.split("\\n")[0]
                    if fr:
                        fns[title] = Fn(title, name, int(fr.group(1)), fr.group(2))
                    elif title not in fns:
                        fns[title] = Fn(title, name, None)
                elif m := EDGE_RE.match(line):
                    edges.append(m.groups())
    for src, dst in edges:
        if src in fns:
            fns[src].callees.append(dst)
    return fns


def resolve(fns: dict[str, Fn], title: str) -> Fn | None:
    f = fns.get(title)
    if f is not None and f.frame is not None:
        return f
    # A reference by mangled name to a local (file-prefixed) definition.
    tail = title.split(":")[-1]
    for t, g in fns.items():
        if g.frame is not None and t.split(":")[-1] == tail:
            return g
    return f


def worst_stack(fns: dict[str, Fn], entry: str, indirect_targets: list[str],
                exclude: re.Pattern[str] | None = None) -> tuple[int, list[str], set[str]]:
    """Deepest path from `entry`: (bytes, path of names, notes). Recursion is reported, not followed;
    functions matching `exclude` (deliberate fault scenarios such as the stack-overflow test) are skipped."""
    notes: set[str] = set()
    memo: dict[str, tuple[int, list[str]]] = {}

    def visit(title: str, stack: tuple[str, ...]) -> tuple[int, list[str]]:
        f = resolve(fns, title)
        if f is None or f.frame is None:
            if title != "__indirect_call":
                notes.add(f"no stack data: {f.name if f else title}")
            return 0, []
        if exclude is not None and exclude.search(f.name):
            notes.add(f"excluded: {re.sub(r'[(].*', '', f.name)}")
            return 0, []
        if f.title in stack:
            notes.add(f"recursion: {f.name}")
            return 0, []
        if f.title in memo:
            return memo[f.title]
        if "dynamic" in f.qualifier and "bounded" not in f.qualifier:
            notes.add(f"dynamic frame: {f.name}")
        best, best_path = 0, []
        callees = list(f.callees)
        if "__indirect_call" in callees:
            notes.add("indirect calls: all tick callbacks and ContactEngine::step implementations")
            callees += indirect_targets
        for c in callees:
            d, p = visit(c, stack + (f.title,))
            if d > best:
                best, best_path = d, p
        memo[f.title] = (f.frame + best, [f.name] + best_path)
        return memo[f.title]

    depth, path = visit(entry, ())
    return depth, path, notes


# Targets of the function pointers and virtual calls in the firmware: the tick callbacks registered with
# the timer drivers and the ContactEngine implementations. Every indirect call is assumed to reach the
# deepest of them (an over-estimate, never an under-estimate, as long as this list is complete).
INDIRECT_TARGETS = re.compile(r"::step\(const hapticsim::fw::ToolState|"
                              r"\{anonymous\}::(app_tick|run_tick|on_tick|send_frame|uart_send_frame)\(")
# Deliberate fault scenarios of the QEMU image, not part of any real path.
EXCLUDE = re.compile(r"\brecurse\(")


def stack_report(build: Path, image_dir: str, entries: list[tuple[str, str]]) -> str:
    fns = load_callgraph(build, image_dir)
    indirect = [t for t, f in fns.items() if f.frame is not None and INDIRECT_TARGETS.search(f.name)]
    rows = []
    total = 0
    for label, entry in entries:
        d, path, notes = worst_stack(fns, entry, indirect, EXCLUDE)
        short = " > ".join(re.sub(r"\(.*", "", p).split("::")[-1] for p in path[:6]) + (" > ..." if len(path) > 6 else "")
        rows.append([label, str(d), short, "; ".join(sorted(notes))[:90]])
        total += d
    rows.append(["sum + 2 exception frames", str(total + 2 * EXCEPTION_FRAME_BYTES), "main preempted by the tick", ""])
    # The MPU guard (board/cortex_m/mpu_guard.hpp, 1 KiB) only works if no single frame can step over it.
    big = max((f for f in fns.values() if f.frame is not None), key=lambda f: f.frame or 0, default=None)
    if big is not None:
        rows.append(["largest single frame", str(big.frame), re.sub(r"\(.*", "", big.name).split("::")[-1],
                     "must stay below the 1024-byte MPU guard" if (big.frame or 0) < 1024 else "EXCEEDS the MPU guard"])
    return table(["entry", "bytes", "deepest path", "notes"], rows)


# ----------------------------------------------------------------------------------------------- cycles
def run_cycles(elf: Path) -> tuple[float, list[tuple[str, int, float]], list[str]]:
    cmd = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-nic", "none", "-monitor", "none",
           "-serial", "null", "-icount", "shift=0",
           "-semihosting-config", "enable=on,target=native,arg=cycles", "-kernel", str(elf)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    if r.returncode != 0:
        raise SystemExit(f"fw_report: QEMU cycles run exited {r.returncode}:\n{out}")
    cal = re.search(r"CAL instr_per_count=([\d.]+)", out)
    cases = [(m.group(1), int(m.group(2)), float(m.group(3)))
             for m in re.finditer(r"CYCLES case=(\S+) nodes=(\d+) instr_per_tick=([\d.]+)", out)]
    if cal is None or not cases:
        raise SystemExit(f"fw_report: no CYCLES lines in QEMU output:\n{out}")
    stats = re.findall(r"CORESTATS (.*)", out)
    phases = [(m.group(1), m.group(2), int(m.group(3)), float(m.group(4)))
              for m in re.finditer(r"PHASE variant=(\S+) case=(\S+) nodes=(\d+) instr_per_tick=([\d.]+)", out)]
    phase_stats = {(m.group(1), int(m.group(2))): float(m.group(3))
                   for m in re.finditer(r"PHASESTATS variant=(\S+) nodes=(\d+) node_updates_per_tick=([\d.]+)",
                                        out)}
    if phases:
        stats.append(("PHASES", phases, phase_stats))  # type: ignore[arg-type]
    errs = re.findall(r"FORCEERR case=(\S+) scene=(\S+) nodes=(\d+) rms_uN=(\d+) max_uN=(\d+) ref_peak_uN=(\d+) "
                      r"finite=(\d)", out)
    return float(cal.group(1)), cases, stats + [("ERR",) + e for e in errs]  # type: ignore[list-item]


def cycles_report(elf: Path) -> tuple[str, bool, dict[int, float]]:
    """The cycles table, whether the boards' tick meets the target at flat CPI 2.0, and the boards' engine
    instructions per tick by patch size."""
    cal, cases, stats = run_cycles(elf)
    base = next((c[2] for c in cases if c[1] == 0), None)
    rows = []
    ok = True
    for name, nodes, instr in cases:
        us = instr * CPI_TYPICAL / CLOCK_HZ * 1e6
        us_p = instr * CPI_PESSIMISTIC / CLOCK_HZ * 1e6
        ratio = f"{instr / base:.2f}" if base else "-"
        verdict = ""
        if nodes == 32:
            verdict = "meets" if us_p <= TARGET_US_AT_32 else "over"
            if name == "board_engine":
                ok = ok and us_p <= TARGET_US_AT_32
        rows.append([name, str(nodes), f"{instr:.1f}", ratio, f"{us:.2f}", f"{us_p:.2f}",
                     f"{100 * us / 100.0:.1f}", verdict])
    head = (f"QEMU -icount shift=0, {cal:.3f} instructions per SysTick count (calibrated in the same run);\n"
            f"us = instructions x CPI / 170 MHz, CPI {CPI_TYPICAL} typical, {CPI_PESSIMISTIC} pessimistic.\n"
            "Every case is one full FirmwareApp tick (safety layer included); baseline = safety_layer_only\n"
            "(no contact engine work). standin_spring_sweep = every patch spring's force + node update;\n"
            "core_* = core::BoardTick (patch store, face tracking, method 600, sticky node) on flat patches\n"
            "with a fixed boundary ring, the tool pressing 0.5..1.5 mm (triangle wave). *_50it: up to 50\n"
            "iterations per tick (full loop or one pass per iteration: the default TechniqueParams and its\n"
            "[0130] variant); *_1it: one [0130] pass and one iteration per tick, warm-started over ticks;\n"
            "*_1it_4nodes: the same with at most 4 node moves per tick (node_budget); *_lean: the lean\n"
            "per-tick path (snap_held, relax.lean: lean Hooke node step and held-node force, cached face normal,\n"
            "block 540 interior fast path); *_Nnodes_lean: N node moves per tick; core_innerfirst_*: the passes'\n"
            "depths in the ruler order (Propagation::kInnerFirst). board_engine = the engine the\n"
            "boards run (app/PatchContactEngine with board_params) loaded through its download path (up to 32\n"
            "nodes: the protocol's capacity); board_engine_friction = the same at 32 nodes with friction 0.3 on\n"
            "every face and the press sliding +-0.2 mm (block 650's friction and the tool-velocity estimate).\n")
    phase_rows = next((s for s in stats if isinstance(s, tuple) and s[0] == "PHASES"), None)
    errs = [s for s in stats if isinstance(s, tuple) and s[0] == "ERR"]
    stats = [s for s in stats if not isinstance(s, tuple)]
    tail = "\n" + "\n".join("core " + s for s in stats) if stats else ""
    if phase_rows is not None:
        for variant in dict.fromkeys(v for v, _c, _n, _i in phase_rows[1]):
            tail += "\n\n" + phase_table(variant, [r for r in phase_rows[1] if r[0] == variant],
                                          {n: u for (v, n), u in phase_rows[2].items() if v == variant}, cases, base)
    if errs:
        instr = {(n, nodes): i for n, nodes, i in cases}
        erows = []
        for _tag, name, scene, nodes, rms, mx, peak, finite in errs:
            it = instr.get((name, int(nodes)))
            erows.append([name, scene, nodes, f"{it:.0f}" if it and scene == "normal" else "-",
                          f"{int(rms) / 1e3:.3f}", f"{int(mx) / 1e3:.3f}", f"{int(peak) / 1e3:.1f}",
                          f"{100 * int(rms) / max(int(peak), 1):.2f}", f"{100 * int(mx) / max(int(peak), 1):.2f}",
                          "yes" if finite == "1" else "NO"])
        tail += ("\n\nForce error of each per-tick configuration against a converged solve (full loop to 1e-9 m)\n"
                 "on the same patch and trajectory, every tick from the first touch (400 ticks), float32 on the\n"
                 "target; stiff = ks 2e4 N/m, home 2e3 N/m, nodes 10 mg, presses 1..5 mm (dt^2 K/2m = 70).\n")
        tail += table(["case", "scene", "nodes", "instr/tick", "rms err mN", "max err mN", "ref peak mN",
                       "rms % of peak", "max % of peak", "finite"], erows)
    board = next((i for c, n, i in cases if c == "board_engine" and n == 32), None)
    if board is not None:
        # The target: 20 us per tick at 32 nodes = 3400 cycles at 170 MHz, i.e. 2720 instructions at
        # CPI 1.25 or 1700 at CPI 2.0. Both are printed; the judged verdict is the cycle model's (below).
        budget = TARGET_US_AT_32 * 1e-6 * CLOCK_HZ
        verdict = lambda cpi: (f"{board:.0f} instr vs {budget / cpi:.0f} at CPI {cpi}: "  # noqa: E731
                               f"{'met' if board * cpi <= budget else 'NOT met'} "
                               f"({board * cpi / CLOCK_HZ * 1e6:.1f} us)")
        tail += ("\n\nBoards' tick at 32 nodes against the 20 us target: " + verdict(CPI_TYPICAL) + "; "
                 + verdict(CPI_PESSIMISTIC) + " (flat CPIs; the judged verdict is the modelled one below, or"
                 " the flat 2.0 without the model).")
    board_instr = {n: i for c, n, i in cases if c == "board_engine"}
    return head + table(["case", "nodes", "instr/tick", "x baseline", "us (CPI typ)", "us (CPI pess)",
                         "% of 100 us tick", "20 us @32, flat CPI 2.0"], rows) + tail, ok, board_instr


def model_report(models: list[cycle_model.WindowModel], board_instr: dict[int, float]) -> tuple[str, bool]:
    """The cycle model's tables and the 20 us verdict at 32 nodes from the flat CPIs and the modelled ones
    (judged: the modelled high CPI). Returns the text and whether the judged verdict is met."""
    text = cycle_model.report(models, board_instr)
    instr = board_instr.get(32)
    m = next((x for x in models if x.nodes == 32), None)
    if instr is None or m is None:
        return text + "\n\n(no 32-node boards' engine case: no verdict)", False
    budget = TARGET_US_AT_32 * 1e-6 * CLOCK_HZ

    def verdict(label: str, cpi: float) -> str:
        us = instr * cpi / CLOCK_HZ * 1e6
        return f"{label} {cpi:.3f}: {us:.1f} us ({'met' if instr * cpi <= budget else 'NOT met'})"

    return (text + f"\n\nBoards' tick at 32 nodes ({instr:.0f} instructions, cycles run) against the 20 us target: "
            + "; ".join([verdict("flat CPI", CPI_TYPICAL), verdict("flat CPI", CPI_PESSIMISTIC),
                         verdict("modelled CPI low", m.cpi_low),
                         verdict("modelled CPI high", m.cpi_high) + " [judged]"])
            + ".\nModelled CPI = modelled cycles / traced instructions of the same ticks (zero wait states);"
            " --enforce-target judges the modelled high CPI.", instr * m.cpi_high <= budget)


class ModelRun(threading.Thread):
    """cycle_model.run in the background, so the trace's QEMU runs alongside the cycles run's."""

    def __init__(self, elf: Path, ticks: int) -> None:
        super().__init__(daemon=True)
        self.elf = elf
        self.ticks = ticks
        self.models: list[cycle_model.WindowModel] = []
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.models = cycle_model.run(self.elf, self.ticks)
        except BaseException as e:  # noqa: BLE001 - re-raised in the main thread
            self.error = e


PHASE_ORDER = ["face_tracking", "validate_select", "levels_order", "held_node", "node_updates", "one_node_step",
               "haptic_force", "held_net_force", "method600_total", "board_tick"]


def phase_table(variant: str, phases: list[tuple[str, str, int, float]], node_updates: dict[int, float],
                cases: list[tuple[str, int, float]], base: float | None) -> str:
    """Instructions per tick of each sub-step of the boards' configuration, columns = patch sizes, with the
    whole app tick and the safety layer of the same run (the phases are measured by calling the core's
    sub-steps from the same start state each tick; nothing in the tick itself is instrumented)."""
    sizes = sorted({n for _t, _c, n, _i in phases})
    by = {(c, n): i for _t, c, n, i in phases}
    whole = {n: i for c, n, i in cases if c == variant}
    rows = []
    for name in PHASE_ORDER:
        if not any((name, n) in by for n in sizes):
            continue
        note = {"levels_order": "cached: runs only when the held set changes",
                "node_updates": "per tick, within node_budget",
                "one_node_step": "relax_step of one node (degree 6 + home)",
                "held_net_force": "of haptic_force: static_net_force alone",
                "method600_total": "610..655 as one call",
                "board_tick": "checks + 540 + 600"}.get(name, "")
        rows.append([name] + [f"{by.get((name, n), 0.0):.0f}" for n in sizes] + [note])
    rows.append(["node updates per tick"] + [f"{node_updates.get(n, 0.0):.2f}" for n in sizes] + [""])
    rows.append(["per node update"] + [f"{by.get(('node_updates', n), 0.0) / node_updates[n]:.0f}"
                                       if node_updates.get(n) else "-" for n in sizes] + [""])
    if base is not None:
        rows.append(["safety_layer_only (baseline)"] + [f"{base:.0f}" for _ in sizes] + ["same run"])
    rows.append([f"app tick ({variant})"] + [f"{whole.get(n, 0.0):.0f}" for n in sizes] + ["CYCLES row"])
    if base is not None:
        rows.append(["app tick - board_tick - baseline"] +
                    [f"{whole.get(n, 0.0) - by.get(('board_tick', n), 0.0) - base:.0f}" for n in sizes] +
                    ["app glue + engine adapter"])
    return (f"Phases of {variant}, instructions per tick, same trajectory (each phase from the tick's start state,\n"
            "its call included, so the phases do not add up exactly to the tick):\n"
            + table(["phase"] + [f"{n} nodes" for n in sizes] + ["note"], rows))


# ----------------------------------------------------------------------------------------------- features
def feature_sizes(build_root: Path, base: Size, components: str) -> str:
    rows = [["(all default)", str(base.flash), str(base.ram), "-", "-"]]
    for feat in FEATURES:
        d = build_root / f"fw-qemu-no-{feat.lower()}"
        default_on = feat != "SECOND_TOOL"
        value = "OFF" if default_on else "ON"
        subprocess.run(["cmake", "--preset", "fw-qemu", "-B", str(d), f"-DHAPTICSIM_COMPONENTS={components}",
                        f"-DHAPTICSIM_FEATURE_{feat}={value}"], cwd=ROOT, check=True, capture_output=True)
        subprocess.run(["cmake", "--build", str(d), "-j2", "--target", "hapticsim_fw_qemu"], cwd=ROOT,
                       check=True, capture_output=True)
        s = image_size(d / QEMU_ELF)
        sign = 1 if default_on else -1  # cost of the feature = size with it minus size without it
        rows.append([f"{feat.lower()} {'off' if default_on else 'on'}", str(s.flash), str(s.ram),
                     f"{sign * (base.flash - s.flash):+d}", f"{sign * (base.ram - s.ram):+d}"])
    return table(["variant", "flash B", "RAM B", "feature flash cost B", "feature RAM cost B"], rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--qemu-build", type=Path, required=True)
    ap.add_argument("--stm32-build", type=Path)
    ap.add_argument("--feature-sizes", action="store_true", help="rebuild the QEMU image per feature switch")
    ap.add_argument("--no-cycles", action="store_true")
    ap.add_argument("--no-cycle-model", action="store_true", help="skip the traced cycle model (cycle_model.py)")
    ap.add_argument("--trace-ticks", type=int, default=20, help="ticks traced per case by the cycle model")
    ap.add_argument("--components", default="protocol;firmware",
                    help="HAPTICSIM_COMPONENTS of the feature-switch builds (match the measured build)")
    ap.add_argument("--enforce-target", action="store_true", help="exit 1 when the 32-node tick misses 20 us")
    args = ap.parse_args(argv)
    for tool in ("arm-none-eabi-size", "qemu-system-arm"):
        if shutil.which(tool) is None:
            raise SystemExit(f"fw_report: {tool} not found on PATH")

    images = [("qemu-mps2-an386", args.qemu_build / QEMU_ELF, "firmware/board/qemu-mps2-an386",
               [("main (Reset_Handler)", "Reset_Handler"), ("tick ISR (SysTick)", "SysTick_Handler")])]
    if args.stm32_build:
        images.append(("stm32g474", args.stm32_build / STM32_ELF, "firmware/board/stm32g474",
                       [("main (Reset_Handler)", "Reset_Handler"), ("tick ISR (TIM6)", "TIM6_DAC_IRQHandler")]))

    print("== Code size and static RAM (arm-none-eabi-size; RAM includes the stack reservation)")
    rows = []
    sizes: dict[str, Size] = {}
    for name, elf, _d, _e in images:
        s = image_size(elf)
        sizes[name] = s
        rows.append([name, str(s.text), str(s.data), str(s.bss), str(s.flash), str(s.ram), str(s.stack),
                     str(s.ram - s.stack), str(s.fast)])
    print(table(["image", "text", "data", "bss", "flash B", "static RAM B", "stack B", "RAM w/o stack B",
                 "fast code RAM B"], rows))
    print("(fast code RAM: the tick's code, copied at reset to the STM32G474's CCM SRAM (32 KiB); the QEMU image runs "
          "it in place; included in text and flash)")

    for name, elf, d, entries in images:
        build = args.qemu_build if name.startswith("qemu") else args.stm32_build
        assert build is not None
        print(f"\n== Worst-case stack, {name} (-fstack-usage + -fcallgraph-info call graph)")
        print(stack_report(build, d, entries))

    ok = True
    if not args.no_cycles:
        model = None if args.no_cycle_model else ModelRun(images[0][1], args.trace_ticks)
        if model is not None:
            model.start()
        print("\n== Fast-loop cost per tick")
        text, ok, board_instr = cycles_report(images[0][1])
        print(text)
        if model is not None:
            model.join()
            if model.error is not None:
                raise model.error
            print("\n== Modelled cycles of the boards' tick (trace of the same set-up, Cortex-M4F timings)")
            text, ok = model_report(model.models, board_instr)
            print(text)

    if args.feature_sizes:
        print("\n== Feature switches (QEMU image rebuilt with one switch flipped)")
        print(feature_sizes(args.qemu_build.parent, sizes["qemu-mps2-an386"], args.components))
    return 1 if (args.enforce_target and not ok) else 0


if __name__ == "__main__":
    sys.exit(main())
