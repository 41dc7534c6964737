#!/usr/bin/env python3
"""Cortex-M4F cycle model of the boards' fast-loop tick from QEMU's per-instruction exec trace.

The QEMU image's `trace[=K]` scenario (firmware/bench/cycle_bench.cpp, run_trace_bench) sets up
the boards' engine exactly as the `cycles` scenario's board_engine cases (7/16/32 nodes, 400 settling ticks) and
runs K ticks between calls of trace_window_begin(nodes) and trace_window_end(). QEMU 7.2 runs it with
`-singlestep -d exec,nochain`, which logs one line per executed instruction (one translation block per
instruction, no chaining, so every block entry is logged). The log goes through a named pipe and only the PCs
inside the windows are kept. Each PC is mapped to its instruction (arm-none-eabi-objdump -d -C) and costed with
the Cortex-M4 timings below; the cost of a branch depends on whether it was taken, read off the next PC.

Source of every cycle count (the "TRM"): ARM Cortex-M4 Processor Technical Reference Manual r0p1,
ARM 100166_0001_00_en:
  * section 3.3.1, Table 3-1 "Cortex-M4 instruction set summary" (integer instructions, zero wait states);
  * section 3.3.2 "Load/store timings" (pipelining of neighbouring loads/stores, address-dependency stall,
    LDR PC, TBB/TBH, LDR [PC,#imm]);
  * section 7.2.3, Table 7-1 "FPU instruction set" (floating-point instructions).
  The numbers were read from TI's reproduction of both tables for the Cortex-M4F, TI SWCU192 (CC13x2/CC26x2
  technical reference manual) Table 3-25 "Cortex-M4F instruction set summary" (all multiplies 1, divide
  2 to 12, P = 1..3) and Table 3-27 "FPU instruction set" (VLDR single 2 / double 3, VLDM 1+N floats or
  1+2N doubles, VMOV to/from core registers 2, VDIV 14, VMLA/VFMA family 3, VADD/VMUL/VCMP/VCVT 1), and
  the load/store rules from TI's copy of section 3.3.2 (SWCU192 "Load/store timings"); VDIV/VSQRT 14
  agrees with GCC's Cortex-M4 FPU pipeline description (gcc/config/arm/cortex-m4-fpu.md).
Where the TRM gives a range, the model gives both ends: `low` and `high`.
  * P (pipeline refill after a taken branch) is 1..3 cycles: low uses P = 1, high P = 3.
  * SDIV/UDIV take 2..12 cycles (early termination): low 2, high 12.
  * STR takes 1 or 2 (STR Rx,[Ry,#imm] completes in one cycle into the write buffer): low 1, high 2.
  * An IT instruction folded onto a preceding 16-bit instruction takes 0 cycles: low 0 after a 16-bit
    instruction, high 1.
  * A conditional instruction inside an IT block whose condition fails takes one cycle (it issues and is
    discarded). The trace shows a skipped branch/return (next PC is the following instruction) but not whether
    a skipped load/store/FP instruction executed: for those low counts 1 (skipped) and high the full cost; the
    report states how many such instructions there were.
Rules that are not ranges, applied to both figures:
  * LDR after an LDR-family single load pipelines (one cycle less) when the first load's destination is not
    used for the second's address; an STR after an LDR likewise (TRM 3.3.2).
  * A load/store whose address register was written by the immediately preceding data-processing
    instruction stalls one cycle (no forwarding path, TRM 3.3.2).
  * LDR Rx,[PC,#imm] may add a cycle (fetch contention): high only.
  * VLDR/VSTR 2 (3 for a 64-bit D register), VLDM/VSTM/VPUSH/VPOP 1+N with N the number of 32-bit words;
    VMLA/VMLS/VNMLA/VNMLS/VFMA/VFMS/VFNMA/VFNMS 3; VDIV/VSQRT 14 (the TRM lets independent integer
    instructions complete meanwhile; not modelled, so 14 is an upper figure for them); the other FP data
    processing, VCVT, VCMP, VMOV between FP registers, VMRS, VMSR 1; VMOV to/from core registers 2.
  * All multiplies (MUL, MLA, MLS, SMULL, UMULL, SMLAL, UMLAL, DSP multiplies) 1 on the Cortex-M4.
Memory: zero wait states (code fetched from the STM32G4's CCM SRAM or hitting its ART accelerator, data in
SRAM). Flash wait states on ART misses, bus contention and interrupt entry are not modelled.

Usage:
  cycle_model.py ELF [--ticks 20] [--top 15] [--png cycles.png]
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
from collections import defaultdict
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Iterable, Iterator

CLOCK_HZ = 170e6
TARGET_US_AT_32 = 20.0
P_LOW = 1  # pipeline refill after a taken branch, TRM Table 3-1 "P": 1..3
P_HIGH = 3
QEMU_BASE = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-nic", "none", "-monitor", "none",
             "-serial", "null", "-icount", "shift=0"]
BEGIN_SYMBOL = "trace_window_begin"
END_SYMBOL = "trace_window_end"

CONDS = ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "al")

# ------------------------------------------------------------------------------------------ instruction sets
INT_LOADS = {"ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "ldrex", "ldrexb", "ldrexh", "ldrt", "ldrbt", "ldrht"}
INT_STORES = {"str", "strb", "strh", "strex", "strexb", "strexh", "strt", "strbt", "strht"}
DOUBLE_LS = {"ldrd", "strd"}
MULTI_LS = {"ldm", "ldmia", "ldmfd", "ldmdb", "ldmea", "stm", "stmia", "stmea", "stmdb", "stmfd", "push", "pop"}
MULS = {"mul", "muls", "mla", "mls", "smull", "umull", "smlal", "umlal", "umaal", "smmul", "smmla", "smmls",
        "smuad", "smusd", "smlad", "smlsd", "smlald", "smlsld", "smulbb", "smulbt", "smultb", "smultt",
        "smulwb", "smulwt", "smlabb", "smlabt", "smlatb", "smlatt", "smlawb", "smlawt", "smlalbb", "smlalbt",
        "smlaltb", "smlaltt", "smmulr", "smmlar", "smmlsr", "smuadx", "smusdx", "smladx", "smlsdx"}
DIVS = {"sdiv", "udiv"}
BRANCHES = {"b", "bl", "blx", "bx", "cbz", "cbnz", "tbb", "tbh"}
NO_DEST = {"cmp", "cmn", "tst", "teq", "nop", "it", "bkpt", "svc", "cpsid", "cpsie", "dmb", "dsb", "isb",
           "wfi", "wfe", "sev", "msr", "udf", "yield"}
BARRIERS = {"dmb", "dsb", "isb"}
FP_1 = {"vadd", "vsub", "vmul", "vnmul", "vabs", "vneg", "vcvt", "vcvtr", "vcvtb", "vcvtt", "vcmp", "vcmpe",
        "vmrs", "vmsr"}
FP_MAC = {"vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"}
FP_DIV = {"vdiv", "vsqrt"}
FP_LS = {"vldr", "vstr"}
FP_MULTI = {"vldm", "vldmia", "vldmdb", "vstm", "vstmia", "vstmdb", "vpush", "vpop"}
FP_MOV = {"vmov"}
INT_ALU = {"mov", "movs", "mvn", "mvns", "movw", "movt", "add", "adds", "addw", "adc", "adcs", "sub", "subs",
           "subw", "sbc", "sbcs", "rsb", "rsbs", "and", "ands", "orr", "orrs", "orn", "orns", "eor", "eors",
           "bic", "bics", "lsl", "lsls", "lsr", "lsrs", "asr", "asrs", "ror", "rors", "rrx", "rrxs", "neg",
           "negs", "cmp", "cmn", "tst", "teq", "adr", "clz", "rbit", "rev", "rev16", "revsh", "sxtb", "sxth",
           "uxtb", "uxth", "sxtab", "sxtah", "uxtab", "uxtah", "sxtb16", "uxtb16", "ubfx", "sbfx", "bfi", "bfc",
           "ssat", "usat", "ssat16", "usat16", "qadd", "qsub", "qdadd", "qdsub", "sel", "uadd8", "uadd16",
           "usub8", "usub16", "sadd8", "sadd16", "ssub8", "ssub16", "usad8", "usada8", "pkhbt", "pkhtb",
           "qadd8", "qadd16", "qsub8", "qsub16", "uqadd8", "uqadd16", "uqsub8", "uqsub16", "shadd8",
           "shadd16", "uhadd8", "uhadd16", "mrs", "nop"}
KNOWN = (INT_LOADS | INT_STORES | DOUBLE_LS | MULTI_LS | MULS | DIVS | BRANCHES | NO_DEST | FP_1 | FP_MAC
         | FP_DIV | FP_LS | FP_MULTI | FP_MOV | INT_ALU)

IT_RE = re.compile(r"^it[te]{0,3}$")


@lru_cache(maxsize=None)
def base_mnemonic(mnemonic: str) -> str:
    """`ldrne.w` -> `ldr`, `vmoveq.f32` -> `vmov`, `beq.n` -> `b`, `itte` -> `it`; unknown ones unchanged."""
    m = mnemonic.lower().split(".")[0]
    if IT_RE.match(m):
        return "it"
    if m in KNOWN:
        return m
    for cc in CONDS:
        if m.endswith(cc) and m[:-2] in KNOWN:
            return m[:-2]
    return m


@lru_cache(maxsize=None)
def has_condition(mnemonic: str) -> bool:
    """True for a conditional mnemonic (`beq`, `movne`, `vmovgt.f32`); `teq`, `smlal` are not conditional."""
    m = mnemonic.lower().split(".")[0]
    if m in KNOWN or IT_RE.match(m):
        return False
    return any(m.endswith(cc) and m[:-2] in KNOWN for cc in CONDS)


@dataclass(frozen=True)
class Insn:
    addr: int
    size: int  # bytes: 2 or 4
    mnemonic: str  # as objdump prints it, e.g. "ldr.w", "vmoveq.f32", "itte"
    operands: str  # comment stripped
    function: str  # demangled symbol the instruction belongs to

    @property
    def base(self) -> str:
        return base_mnemonic(self.mnemonic)

    @property
    def it_length(self) -> int:
        """Number of instructions an IT instruction covers (0 for any other instruction)."""
        m = self.mnemonic.lower().split(".")[0]
        return len(m) - 1 if IT_RE.match(m) else 0


INSN_RE = re.compile(r"^\s*([0-9a-f]+):\t(\S+)(?:\t(.*))?$")
FUNC_RE = re.compile(r"^([0-9a-f]+) <(.*)>:$")


def parse_objdump(text: str) -> dict[int, Insn]:
    """Instructions of `objdump -d -C --no-show-raw-insn` output by address. Data words (.word, .short) are
    kept out; sizes come from the next listed address (capped at 4)."""
    rows: list[tuple[int, str, str, str]] = []
    func = "?"
    for line in text.splitlines():
        if m := FUNC_RE.match(line):
            func = m.group(2)
            continue
        if m := INSN_RE.match(line):
            ops = (m.group(3) or "").split("\t@")[0].split("@ ")[0].strip()
            rows.append((int(m.group(1), 16), m.group(2), ops, func))
    rows.sort(key=lambda r: r[0])
    out: dict[int, Insn] = {}
    for i, (addr, mn, ops, fn) in enumerate(rows):
        if mn.startswith("."):
            continue
        size = rows[i + 1][0] - addr if i + 1 < len(rows) else 0
        if size not in (2, 4):
            size = 4 if mn.endswith(".w") else 2
        out[addr] = Insn(addr, size, mn, ops, fn)
    return out


def disassemble(elf: Path) -> dict[int, Insn]:
    r = subprocess.run(["arm-none-eabi-objdump", "-d", "-C", "--no-show-raw-insn", str(elf)], check=True,
                       capture_output=True, text=True)
    return parse_objdump(r.stdout)


# ---------------------------------------------------------------------------------------------- operands
REG_RE = re.compile(r"\b(r1[0-5]|r[0-9]|sp|lr|pc|ip|fp|sl|sb)\b")
ALIAS = {"ip": "r12", "fp": "r11", "sl": "r10", "sb": "r9", "sp": "r13", "lr": "r14", "pc": "r15"}


def _reg(name: str) -> str:
    return ALIAS.get(name, name)


@lru_cache(maxsize=None)
def address_regs(ops: str) -> frozenset[str]:
    """Core registers used to form the address of a load/store: those inside the brackets."""
    m = re.search(r"\[([^\]]*)\]", ops)
    return frozenset(_reg(r) for r in REG_RE.findall(m.group(1))) if m else frozenset()


@lru_cache(maxsize=None)
def first_operand(ops: str) -> str:
    return ops.split(",")[0].strip().rstrip("!")


@lru_cache(maxsize=None)
def reglist_words(ops: str) -> tuple[int, bool]:
    """(number of 32-bit words, PC in the list) of a register list `{r4, r5, lr}`, `{d8-d9}`, `{s16-s19}`."""
    m = re.search(r"\{([^}]*)\}", ops)
    if not m:
        return 1, False
    words = 0
    pc = False
    for item in (x.strip() for x in m.group(1).split(",") if x.strip()):
        lo, _, hi = item.partition("-")
        width = 2 if lo.startswith("d") else 1
        if hi:
            n = int(re.sub(r"\D", "", hi)) - int(re.sub(r"\D", "", lo)) + 1
        else:
            n = 1
        words += n * width
        pc = pc or _reg(lo) == "r15"
    return words, pc


@lru_cache(maxsize=None)
def core_dest(insn: Insn) -> str | None:
    """The core register a data-processing instruction writes (None for compares, memory ops, branches)."""
    b = insn.base
    if b in NO_DEST or b in BRANCHES or b in INT_LOADS or b in INT_STORES or b in DOUBLE_LS or b in MULTI_LS:
        return None
    if b.startswith("v") and b != "vmov":
        return None
    d = first_operand(insn.operands)
    return _reg(d) if REG_RE.fullmatch(d) else None


# ------------------------------------------------------------------------------------------------ costs
@dataclass(frozen=True)
class Cost:
    low: float
    high: float
    cls: str
    ambiguous: bool = False  # an IT-block instruction whose execution the trace cannot show


def is_load_single(insn: Insn | None) -> bool:
    return insn is not None and insn.base in INT_LOADS


@lru_cache(maxsize=1 << 16)
def insn_cost(insn: Insn, next_pc: int | None, prev: Insn | None, in_it: bool = False) -> Cost:
    """Cycles of one executed (or, inside an IT block, issued) instruction. `next_pc`: the PC executed next
    (None when unknown); `prev`: the instruction executed just before; `in_it`: inside an IT block."""
    b = insn.base
    fallthrough = insn.addr + insn.size
    taken = next_pc is not None and next_pc != fallthrough
    ops = insn.operands
    # A load/store whose address register the previous data-processing instruction wrote: +1 (TRM 3.3.2).
    dep = 0
    if prev is not None and (b in INT_LOADS or b in INT_STORES or b in DOUBLE_LS or b in FP_LS or b in MULTI_LS
                             or b in FP_MULTI):
        d = core_dest(prev)
        base_reg = _reg(first_operand(ops).rstrip("!")) if (b in MULTI_LS or b in FP_MULTI) else None
        if d is not None and (d in address_regs(ops) or d == base_reg):
            dep = 1

    if b == "it":
        low = 0.0 if prev is not None and prev.size == 2 else 1.0
        return Cost(low, 1.0, "IT")

    writes_pc = False
    if b in BRANCHES:
        writes_pc = True
    elif b in MULTI_LS:
        writes_pc = reglist_words(ops)[1]
    elif b in INT_LOADS:
        writes_pc = _reg(first_operand(ops)) == "r15"
    elif b in INT_ALU and _reg(first_operand(ops)) == "r15":
        writes_pc = True

    # Conditional instructions in an IT block (and conditional branches) that did not execute: one cycle.
    if writes_pc and (in_it or has_condition(insn.mnemonic) or b in ("cbz", "cbnz")) and not taken:
        return Cost(1.0, 1.0, "IT skipped" if in_it and b not in ("b",) else "branch not taken")

    if writes_pc:
        if b in ("tbb", "tbh"):
            return Cost(2 + P_LOW, 2 + P_HIGH, "branch taken")
        if b in MULTI_LS:
            n = reglist_words(ops)[0]
            return Cost(1 + n + P_LOW + dep, 1 + n + P_HIGH + dep, "branch taken")
        if b in INT_LOADS:
            return Cost(2 + P_LOW + dep, 2 + P_HIGH + dep, "branch taken")
        return Cost(1 + P_LOW, 1 + P_HIGH, "branch taken")

    cost: Cost
    if b in INT_LOADS:
        pipelined = is_load_single(prev) and prev is not None and \
            _reg(first_operand(prev.operands)) not in address_regs(ops)
        c = 1.0 if pipelined else 2.0
        literal = "r15" in address_regs(ops)
        cost = Cost(c + dep, c + dep + (1 if literal else 0), "load")
    elif b in INT_STORES:
        pipelined = is_load_single(prev) and prev is not None and \
            _reg(first_operand(prev.operands)) not in address_regs(ops)
        cost = Cost(1.0 + dep, (1.0 if pipelined else 2.0) + dep, "store")
    elif b in DOUBLE_LS:
        cost = Cost(3.0 + dep, 3.0 + dep, "load/store double")
    elif b in MULTI_LS:
        n = reglist_words(ops)[0]
        cost = Cost(1.0 + n + dep, 1.0 + n + dep, "ldm/stm/push/pop")
    elif b in MULS:
        cost = Cost(1.0, 1.0, "int multiply")
    elif b in DIVS:
        cost = Cost(2.0, 12.0, "int divide")
    elif b in FP_MAC:
        cost = Cost(3.0, 3.0, "fp multiply-accumulate")
    elif b in FP_DIV:
        cost = Cost(14.0, 14.0, "fp div/sqrt")
    elif b in FP_LS:
        n = 3.0 if first_operand(ops).startswith("d") else 2.0
        cost = Cost(n + dep, n + dep + (1 if "r15" in address_regs(ops) else 0), "fp load/store")
    elif b in FP_MULTI:
        n = reglist_words(ops)[0]
        cost = Cost(1.0 + n + dep, 1.0 + n + dep, "fp vldm/vstm/vpush/vpop")
    elif b == "vmov":
        regs = [x.strip() for x in ops.split(",")]
        # To/from core registers (one S, two S or one D) 2; half of a D (d0[1]) 1; between FP registers or an
        # immediate 1 (TRM Table 7-1).
        core = any(REG_RE.fullmatch(r) for r in regs) and not any("[" in r for r in regs)
        cost = Cost(2.0 if core else 1.0, 2.0 if core else 1.0, "fp move")
    elif b in ("vmrs", "vmsr"):
        cost = Cost(1.0, 1.0, "fp move")
    elif b in ("vcmp", "vcmpe") or b.startswith("vcvt"):
        cost = Cost(1.0, 1.0, "fp compare/convert")
    elif b in FP_1:
        cost = Cost(1.0, 1.0, "fp add/sub/mul/abs/neg")
    elif b in BARRIERS:
        cost = Cost(1.0, 1.0 + P_HIGH, "other")
    elif b in INT_ALU:
        cost = Cost(1.0, 1.0, "int ALU")
    else:
        cost = Cost(1.0, 1.0, "other")
    if in_it and cost.high > 1.0:
        # Executed or skipped: the PC trace cannot tell (see the module docstring).
        return Cost(1.0, cost.high, cost.cls, ambiguous=True)
    return cost


# ------------------------------------------------------------------------------------------------ trace
@dataclass
class Window:
    nodes: int
    ticks: int
    pcs: list[int]
    next_pc: int | None = None  # the first PC after the window (trace_window_end's entry)
    systick_instr_per_tick: float | None = None
    in_contact: bool = True


@dataclass
class Bucket:
    count: float = 0.0
    low: float = 0.0
    high: float = 0.0

    def add(self, c: Cost) -> None:
        self.count += 1
        self.low += c.low
        self.high += c.high


@dataclass
class WindowModel:
    nodes: int
    ticks: int
    instructions: int
    low: float
    high: float
    functions: dict[str, Bucket] = field(default_factory=dict)
    classes: dict[str, Bucket] = field(default_factory=dict)
    it_members: int = 0  # instructions inside IT blocks issued (seen in the trace or inferred)
    it_unlogged: int = 0  # IT-block members the trace jumped over (QEMU did not log them)
    ambiguous: int = 0
    ambiguous_span: float = 0.0  # high - low of the ambiguous ones
    unknown_pcs: int = 0
    systick_instr_per_tick: float | None = None

    def per_tick(self, v: float) -> float:
        return v / self.ticks

    @property
    def cpi_low(self) -> float:
        return self.low / self.instructions if self.instructions else 0.0

    @property
    def cpi_high(self) -> float:
        return self.high / self.instructions if self.instructions else 0.0

    def us(self, cycles: float) -> float:
        return cycles / self.ticks / CLOCK_HZ * 1e6


def parse_exec_log(lines: Iterable[bytes], begin: range, end: range,
                   begin_name: str = BEGIN_SYMBOL) -> Iterator[tuple[list[int], int | None]]:
    """Windows of executed PCs from a QEMU `-singlestep -d exec,nochain` log: the PCs after the return from
    the function at `begin` (named `begin_name` in the log) up to the entry of the function at `end`, with
    the PC that followed (the entry of `end`). Lines "Stopped execution of TB chain before ... [PC]" and
    "cpu_io_recompile: rewound execution of TB to PC" mean the block logged last was not executed (it runs,
    and is logged, again): it is dropped. Outside the windows only the symbol name at the end of each line is
    looked at (the log has millions of lines)."""
    state = 0  # 0 outside, 1 in the begin marker, 2 inside the window
    pcs: list[int] = []
    begin_tag = b" " + begin_name.encode() + b"\n"
    for line in lines:
        if state == 0:
            if line.endswith(begin_tag):
                state = 1
            continue
        if line.startswith(b"Trace "):
            i = line.find(b"[")
            j = line.find(b"/", i)
            pc = int(line[j + 1:j + 9], 16)
            if state == 2:
                if pc in end:
                    yield pcs, pc
                    pcs = []
                    state = 0
                else:
                    pcs.append(pc)
            elif pc in begin:
                state = 1
            else:
                state = 2
                pcs = [pc]
        elif state == 2 and pcs and (line.startswith(b"Stopped execution") or line.startswith(b"cpu_io_recompile")):
            m = re.search(rb"\[([0-9a-f]{8})\]|TB to ([0-9a-f]{8})", line)
            if m:
                pc = int(m.group(1) or m.group(2), 16)
                if pcs[-1] == pc:
                    pcs.pop()


def symbol_range(insns: dict[int, Insn], name: str) -> range:
    addrs = [a for a, i in insns.items() if i.function == name]
    if not addrs:
        raise SystemExit(f"cycle_model: no symbol {name} in the image (built without the trace scenario?)")
    last = max(addrs)
    return range(min(addrs), last + insns[last].size)


def run_trace(elf: Path, insns: dict[int, Insn], ticks: int = 20, timeout: float = 240.0) -> list[Window]:
    """Run the image's trace scenario under QEMU, stream its exec log through a FIFO, return the windows."""
    begin = symbol_range(insns, BEGIN_SYMBOL)
    end = symbol_range(insns, END_SYMBOL)
    with tempfile.TemporaryDirectory(prefix="cycle_model_") as tmp:
        fifo = Path(tmp) / "exec.log"
        out_path = Path(tmp) / "stdout.txt"
        os.mkfifo(fifo)
        cmd = QEMU_BASE + ["-singlestep", "-d", "exec,nochain", "-D", str(fifo), "-semihosting-config",
                           f"enable=on,target=native,arg=trace={ticks}", "-kernel", str(elf)]
        with open(out_path, "wb") as out:
            proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        opened = threading.Event()

        def unblock() -> None:
            # If QEMU dies before opening the log, open the FIFO's write end ourselves so our open returns.
            proc.wait()
            if not opened.is_set():
                try:
                    fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
                    os.close(fd)
                except OSError:
                    pass

        watcher = threading.Thread(target=unblock, daemon=True)
        watcher.start()
        timer = threading.Timer(timeout, proc.kill)
        timer.start()
        windows: list[tuple[list[int], int | None]] = []
        try:
            with open(fifo, "rb", buffering=1 << 20) as log:
                opened.set()
                windows = list(parse_exec_log(log, begin, end))
            rc = proc.wait()
        finally:
            timer.cancel()
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        text = out_path.read_text(errors="replace")
    if rc != 0:
        raise SystemExit(f"cycle_model: QEMU trace run exited {rc}:\n{text}")
    rows = [(int(m.group(1)), int(m.group(2)), m.group(3) == "1", float(m.group(4)))
            for m in re.finditer(r"TRACE nodes=(\d+) ticks=(\d+) in_contact=(\d) systick_instr_per_tick=([\d.]+)",
                                 text)]
    if len(rows) != len(windows) or not rows:
        raise SystemExit(f"cycle_model: {len(windows)} trace windows but {len(rows)} TRACE lines:\n{text}")
    return [Window(n, t, pcs, nxt, si, c) for (n, t, c, si), (pcs, nxt) in zip(rows, windows)]


def it_blocks(insns: dict[int, Insn]) -> dict[int, list[int]]:
    """IT instruction address -> addresses of the instructions it covers (static order)."""
    addrs = sorted(insns)
    index = {a: k for k, a in enumerate(addrs)}
    out: dict[int, list[int]] = {}
    for a, insn in insns.items():
        n = insn.it_length
        if n:
            k = index[a]
            out[a] = addrs[k + 1:k + 1 + n]
    return out


def model_window(w: Window, insns: dict[int, Insn], blocks: dict[int, list[int]] | None = None) -> WindowModel:
    """Cost every instruction of a window; totals, per function (self cycles) and per class."""
    if blocks is None:
        blocks = it_blocks(insns)
    m = WindowModel(w.nodes, w.ticks, len(w.pcs), 0.0, 0.0, systick_instr_per_tick=w.systick_instr_per_tick)
    funcs: dict[str, Bucket] = defaultdict(Bucket)
    classes: dict[str, Bucket] = defaultdict(Bucket)
    prev: Insn | None = None
    pending: list[int] = []  # IT-block members still expected
    pcs = w.pcs
    for k, pc in enumerate(pcs):
        insn = insns.get(pc)
        if insn is None:
            m.unknown_pcs += 1
            prev = None
            continue
        in_it = False
        if pending:
            if pc in pending:
                # Members the trace jumped over were issued and skipped without a log line: 1 cycle each.
                skipped = pending[:pending.index(pc)]
                for _ in skipped:
                    classes["IT skipped"].add(Cost(1.0, 1.0, "IT skipped"))
                    funcs[insn.function].add(Cost(1.0, 1.0, "IT skipped"))
                    m.low += 1.0
                    m.high += 1.0
                    m.instructions += 1
                m.it_unlogged += len(skipped)
                pending = pending[pending.index(pc) + 1:]
                in_it = True
                m.it_members += 1 + len(skipped)
            else:
                m.it_unlogged += len(pending)
                m.it_members += len(pending)
                pending = []
        nxt = pcs[k + 1] if k + 1 < len(pcs) else w.next_pc
        c = insn_cost(insn, nxt, prev, in_it)
        if c.ambiguous:
            m.ambiguous += 1
            m.ambiguous_span += c.high - c.low
        m.low += c.low
        m.high += c.high
        funcs[insn.function].add(c)
        classes[c.cls].add(c)
        if insn.it_length:
            pending = list(blocks.get(pc, []))
        prev = insn
    m.functions = dict(funcs)
    m.classes = dict(classes)
    return m


# ----------------------------------------------------------------------------------------------- report
def table(headers: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"

    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(headers), sep] + [line(r) for r in rows])


def short_name(name: str, width: int = 64) -> str:
    """Demangled name without parameter lists, template arguments folded, `hapticsim::` dropped."""
    out: list[str] = []
    depth_t = depth_p = 0
    for ch in name:
        if ch == "(" and depth_t == 0:
            depth_p += 1
            if depth_p == 1:
                out.append("()")
            continue
        if ch == ")" and depth_t == 0 and depth_p > 0:
            depth_p -= 1
            continue
        if depth_p:
            continue
        if ch == "<":
            depth_t += 1
            if depth_t == 1:
                out.append("<>")
            continue
        if ch == ">" and depth_t > 0:
            depth_t -= 1
            continue
        if depth_t == 0:
            out.append(ch)
    s = "".join(out).replace("hapticsim::", "").replace(" const", "")
    head, paren, tail = s.partition("()")
    s = head.rsplit(" ", 1)[-1] + paren + tail  # without the return type
    return s if len(s) <= width else s[:width - 3] + "..."


def summary_table(models: list[WindowModel], cycles_instr: dict[int, float] | None = None) -> str:
    rows = []
    for m in models:
        row = [str(m.nodes), str(m.ticks), f"{m.per_tick(m.instructions):.1f}",
               f"{m.systick_instr_per_tick:.1f}" if m.systick_instr_per_tick is not None else "-"]
        if cycles_instr is not None:
            ci = cycles_instr.get(m.nodes)
            row.append(f"{ci:.1f}" if ci is not None else "-")
        row += [f"{m.per_tick(m.low):.0f}", f"{m.per_tick(m.high):.0f}", f"{m.cpi_low:.3f}", f"{m.cpi_high:.3f}",
                f"{m.us(m.low):.2f}", f"{m.us(m.high):.2f}"]
        if m.nodes == 32:
            row.append(f"low {'met' if m.us(m.low) <= TARGET_US_AT_32 else 'NOT met'}, "
                       f"high {'met' if m.us(m.high) <= TARGET_US_AT_32 else 'NOT met'}")
        else:
            row.append("")
        rows.append(row)
    heads = ["nodes", "ticks", "instr/tick (trace)", "instr/tick (SysTick, same ticks)"]
    if cycles_instr is not None:
        heads.append("instr/tick (cycles run)")
    heads += ["cycles/tick low", "cycles/tick high", "CPI low", "CPI high", "us low @170MHz", "us high @170MHz",
              "20 us @32"]
    return table(heads, rows)


def function_table(m: WindowModel, top: int = 15) -> str:
    items = sorted(m.functions.items(), key=lambda kv: -kv[1].high)
    rows = []
    shown_low = shown_high = shown_n = 0.0
    for name, b in items[:top]:
        rows.append([short_name(name), f"{m.per_tick(b.count):.1f}", f"{m.per_tick(b.low):.1f}",
                     f"{m.per_tick(b.high):.1f}", f"{b.low / b.count:.2f}", f"{b.high / b.count:.2f}",
                     f"{100 * b.high / m.high:.1f}"])
        shown_low += b.low
        shown_high += b.high
        shown_n += b.count
    rest_n = m.instructions - shown_n
    if rest_n > 0:
        rest_low, rest_high = m.low - shown_low, m.high - shown_high
        rows.append([f"({len(items) - top} others)", f"{m.per_tick(rest_n):.1f}", f"{m.per_tick(rest_low):.1f}",
                     f"{m.per_tick(rest_high):.1f}", f"{rest_low / rest_n:.2f}", f"{rest_high / rest_n:.2f}",
                     f"{100 * rest_high / m.high:.1f}"])
    note = ""
    if any(r[0].startswith("bench::") for r in rows):
        note = "\nbench::* rows: the bench's tool trajectory and tick loop (in the SysTick figures too)."
    return table(["function (self)", "instr/tick", "cycles low", "cycles high", "CPI low", "CPI high",
                  "% of cycles (high)"], rows) + note


def class_table(m: WindowModel) -> str:
    items = sorted(m.classes.items(), key=lambda kv: -kv[1].high)
    rows = [[cls, f"{m.per_tick(b.count):.1f}", f"{100 * b.count / m.instructions:.1f}", f"{m.per_tick(b.low):.1f}",
             f"{m.per_tick(b.high):.1f}", f"{100 * b.low / m.low:.1f}", f"{100 * b.high / m.high:.1f}"]
            for cls, b in items]
    return table(["class", "count/tick", "% of instr", "cycles low", "cycles high", "% cycles low",
                  "% cycles high"], rows)


ASSUMPTIONS = (
    "Cycle model: Cortex-M4F timings of the Cortex-M4 TRM (ARM 100166_0001_00_en, Table 3-1 and 3.3.2 for\n"
    "integer instructions, Table 7-1 for the FPU; see firmware/tools/cycle_model.py). Zero wait states assumed\n"
    "(code from CCM SRAM or ART accelerator hits, data in SRAM); taken branch 1+P with P = 1 (low) .. 3 (high);\n"
    "SDIV/UDIV 2..12; STR 1..2; IT 0 (folded) .. 1; VDIV/VSQRT 14, VFMA/VMLA family 3, VLDR/VSTR 2,\n"
    "VMOV core<->FP 2, LDR 2 (1 when pipelined after a load), LDM/STM/PUSH/POP/VPUSH/VPOP 1+N.\n"
    "Instruction counts: QEMU 7.2 -singlestep -d exec,nochain, one log line per executed instruction, PCs\n"
    "between trace_window_begin and trace_window_end of the `trace` scenario (board_engine, same set-up as\n"
    "the cycles scenario).")


def report(models: list[WindowModel], cycles_instr: dict[int, float] | None = None, top: int = 15) -> str:
    parts = [ASSUMPTIONS, "", summary_table(models, cycles_instr)]
    notes = []
    for m in models:
        notes.append(f"{m.nodes} nodes: {m.per_tick(m.it_members):.1f} IT-block instructions/tick "
                     f"({m.per_tick(m.it_unlogged):.1f} not logged by QEMU), {m.per_tick(m.ambiguous):.1f} of them "
                     f"with execution not visible in the trace (span {m.per_tick(m.ambiguous_span):.1f} cycles/tick "
                     f"between low and high)" + (f", {m.unknown_pcs} PCs outside the disassembly" if m.unknown_pcs
                                                 else ""))
    parts.append("\n".join(notes))
    big = next((m for m in models if m.nodes == 32), models[-1] if models else None)
    if big is not None:
        parts += ["", f"{big.nodes} nodes, top {top} functions by modelled cycles (self, per tick):",
                  function_table(big, top), "", f"{big.nodes} nodes, instruction classes (per tick):",
                  class_table(big)]
    return "\n".join(parts)


def bar_chart(m: WindowModel, path: Path, top: int = 15) -> bool:
    try:
        import matplotlib  # type: ignore[import-not-found]
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # type: ignore[import-not-found]
    except ImportError:
        return False
    items = sorted(m.functions.items(), key=lambda kv: -kv[1].high)[:top][::-1]
    names = [short_name(n, 48) for n, _ in items]
    lows = [m.per_tick(b.low) for _, b in items]
    highs = [m.per_tick(b.high) for _, b in items]
    fig, ax = plt.subplots(figsize=(10, 0.4 * len(items) + 1.5))
    ax.barh(names, highs, color="#d08c60", label="high")
    ax.barh(names, lows, color="#4c72b0", label="low")
    ax.set_xlabel("modelled cycles per tick (self)")
    ax.set_title(f"board_engine tick, {m.nodes} nodes: {m.per_tick(m.low):.0f}..{m.per_tick(m.high):.0f} cycles")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def run(elf: Path, ticks: int = 20) -> list[WindowModel]:
    """Trace the image's `trace` scenario and model each window (7, 16, 32 nodes)."""
    for tool in ("qemu-system-arm", "arm-none-eabi-objdump"):
        if shutil.which(tool) is None:
            raise SystemExit(f"cycle_model: {tool} not found on PATH")
    insns = disassemble(elf)
    windows = run_trace(elf, insns, ticks)
    blocks = it_blocks(insns)
    return [model_window(w, insns, blocks) for w in windows]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("elf", type=Path)
    ap.add_argument("--ticks", type=int, default=20, help="ticks traced per case (default 20)")
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--png", type=Path, help="bar chart of cycles per function (32 nodes), needs matplotlib")
    args = ap.parse_args(argv)
    models = run(args.elf, args.ticks)
    print(report(models, top=args.top))
    if args.png is not None:
        big = next((m for m in models if m.nodes == 32), models[-1])
        print(f"\nchart: {args.png}" if bar_chart(big, args.png, args.top) else "\nchart: matplotlib not available")
    return 0


if __name__ == "__main__":
    sys.exit(main())
