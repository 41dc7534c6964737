"""Contact error against run time, joined into the error-vs-run-time report.

Reads ``contact_error_vs_runtime.csv`` written by host/contact's ``hapticsim-contact-bench`` (one file,
three studies, told apart by the ``study`` column):

* ``contact_technique``: the normal force after N bounded method 600 iterations (one propagation pass
  per iteration, [0130], or the full loop) on the first tick of a press, against a fully converged
  solve of the same patch, with the run time of those N iterations;
* ``iteration_cost``: the run time of one method 600 iteration per technique and patch size (7 to 64
  free nodes), next to one net-force pass over the same patch (``baseline_s``, measured in the same run);
* ``whole_mesh``: the whole-mesh force of a press with a rigid level-two ring and after N ticks of
  method 300 through host/physics, against the converged full-mesh reference (Newton on the whole mesh).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .common import ReportInputError, fmt, markdown_table, number, read_csv  # noqa: E402

CSV_NAME = "contact_error_vs_runtime.csv"
COLUMNS = ("study", "technique", "variant", "scalar", "free_nodes", "iterations", "run_time_s", "force_N",
           "reference_N", "error_N", "error_pct", "baseline_s")
STUDIES = ("contact_technique", "iteration_cost", "whole_mesh")
TECH_COLORS = {"sticky_node": "tab:blue", "shrink_face": "tab:orange", "push_face": "tab:green"}


@dataclass
class Row:
    study: str
    technique: str
    variant: str
    scalar: str
    free_nodes: int
    iterations: int
    run_time_s: float
    force_n: float
    reference_n: float
    error_n: float
    error_pct: float
    baseline_s: float


def load(path: Path) -> list[Row]:
    rows = read_csv(path, COLUMNS)
    out: list[Row] = []
    for i, r in enumerate(rows):
        if r["study"] not in STUDIES:
            raise ReportInputError(f"{path}: row {i + 2}, column 'study' = {r['study']!r}: expected one of "
                                   f"{', '.join(STUDIES)}")
        out.append(Row(
            study=r["study"], technique=r["technique"], variant=r["variant"], scalar=r["scalar"],
            free_nodes=int(number(r, "free_nodes", path, i)), iterations=int(number(r, "iterations", path, i)),
            run_time_s=number(r, "run_time_s", path, i), force_n=number(r, "force_N", path, i),
            reference_n=number(r, "reference_N", path, i), error_n=number(r, "error_N", path, i),
            error_pct=number(r, "error_pct", path, i), baseline_s=number(r, "baseline_s", path, i),
        ))
    return out


def iterations_to(rows: list[Row], pct: float) -> dict[tuple[str, str, str], Row]:
    """Per (technique, variant, scalar): the cheapest technique row whose error is within ``pct`` % and
    stays within it for every larger iteration count (a bounded iteration budget that is safe to use)."""
    best: dict[tuple[str, str, str], Row] = {}
    groups: dict[tuple[str, str, str], list[Row]] = {}
    for r in rows:
        if r.study == "contact_technique":
            groups.setdefault((r.technique, r.variant, r.scalar), []).append(r)
    for key, sel in groups.items():
        sel.sort(key=lambda r: r.iterations)
        for k, r in enumerate(sel):
            if all(q.error_pct <= pct for q in sel[k:]):
                best[key] = r
                break
    return best


def _style(ax: Any, xlabel: str, ylabel: str, title: str, one_pct: bool) -> None:
    """Log-log axes with labels, legend and grid; a dotted line at 1 % on the error panels."""
    if one_pct:
        ax.axhline(1.0, color="gray", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)


def _error_vs_time(ax: Any, sel: list[Row], ls: str, color: str, label: str) -> None:
    """One error-against-run-time series (errors floored at 1e-6 % so a converged point stays on a log axis)."""
    if sel:
        ax.plot([r.run_time_s * 1e6 for r in sel], [max(r.error_pct, 1e-6) for r in sel], ls, marker="o",
                color=color, label=label)


def plot(rows: list[Row], out: Path) -> Path:
    fig, axes = plt.subplots(1, 3, figsize=(17, 5))
    ax = axes[0]
    for tech, color in TECH_COLORS.items():
        for variant, ls in (("one_pass", "-"), ("full_loop", "--")):
            sel = sorted((r for r in rows if r.study == "contact_technique" and r.technique == tech
                          and r.variant == variant and r.scalar == "float"), key=lambda r: r.iterations)
            _error_vs_time(ax, sel, ls, color, f"{tech} {variant}")
    _style(ax, "run time of N method 600 iterations (us)", "normal force error vs converged (%)",
           "bounded iterations, first tick (float)", True)

    ax = axes[1]
    for tech, color in TECH_COLORS.items():
        for scalar, ls in (("float", "-"), ("double", "--")):
            sel = sorted((r for r in rows if r.study == "iteration_cost" and r.technique == tech and r.scalar == scalar),
                         key=lambda r: r.free_nodes)
            if sel:
                ax.plot([r.free_nodes for r in sel], [r.run_time_s * 1e6 for r in sel], ls, marker="o", color=color,
                        label=f"{tech} {scalar}")
    base: dict[int, float] = {}  # one force pass per patch size (the fastest of the techniques' measurements)
    for r in rows:
        if r.study == "iteration_cost" and r.scalar == "float" and not math.isnan(r.baseline_s):
            base[r.free_nodes] = min(base.get(r.free_nodes, math.inf), r.baseline_s)
    if base:
        sizes = sorted(base)
        ax.plot(sizes, [base[n] * 1e6 for n in sizes], "k:", marker="s", label="one force pass (float)")
    _style(ax, "free patch nodes", "run time per iteration (us)", "one method 600 iteration", False)

    ax = axes[2]
    for tech, color in TECH_COLORS.items():
        sel = sorted((r for r in rows if r.study == "whole_mesh" and r.technique == tech and r.variant == "method300"),
                     key=lambda r: r.iterations)
        _error_vs_time(ax, sel, "-", color, f"{tech} method 300 ticks")
        rigid = [r for r in rows if r.study == "whole_mesh" and r.technique == tech and r.variant == "rigid_ring"]
        if rigid:
            ax.scatter([r.run_time_s * 1e6 for r in rigid], [max(r.error_pct, 1e-6) for r in rigid], marker="x", s=80,
                       color=color, label=f"{tech} rigid ring")
    _style(ax, "run time (us)", "whole-mesh normal force error vs converged (%)", "whole mesh: rigid ring vs method 300",
           True)
    fig.suptitle("Contact: force error against run time")
    fig.tight_layout()
    path = out / "contact_error_vs_runtime.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def section(data: Path, out: Path) -> str:
    """The Markdown section (and its PNG in ``out``) for the joined report; empty without the CSV."""
    path = data / CSV_NAME
    if not path.is_file():
        return ("\n# Contact error against run time\n\nNo contact rows: run "
                "`hapticsim-contact-bench <data>/contact_error_vs_runtime.csv` (host/contact, HAPTICSIM_BENCHMARKS).\n")
    rows = load(path)
    out.mkdir(parents=True, exist_ok=True)
    png = plot(rows, out)
    md = ["\n# Contact error against run time\n\n",
          "Rows of host/contact's `hapticsim-contact-bench` (same run, same machine as its baselines). "
          f"Force errors are against a fully converged solve of the same case.\n\n![contact]({png.name})\n\n"]
    tech = [r for r in rows if r.study == "contact_technique"]
    if tech:
        md.append(f"## Bounded method 600 iterations (first tick of a press, {tech[0].free_nodes} free nodes)\n\n")
        md.append(markdown_table(
            ["scalar", "technique", "variant", "iterations", "run time us", "force N", "converged N", "error N",
             "error %"],
            [(r.scalar, r.technique, r.variant, r.iterations, fmt(r.run_time_s * 1e6), fmt(r.force_n, 6),
              fmt(r.reference_n, 6), fmt(r.error_n), fmt(r.error_pct)) for r in tech]))
        md.append("\nSmallest iteration budget that stays within 1 % from there on:\n\n")
        best = iterations_to(rows, 1.0)
        md.append(markdown_table(
            ["technique", "variant", "scalar", "iterations", "run time us", "error %"],
            [(k[0], k[1], k[2], r.iterations, fmt(r.run_time_s * 1e6), fmt(r.error_pct))
             for k, r in sorted(best.items())]))
    cost = [r for r in rows if r.study == "iteration_cost"]
    if cost:
        md.append("\n## Cost of one method 600 iteration per patch size\n\n")
        md.append(markdown_table(
            ["scalar", "free nodes", "technique", "iteration us", "force pass us", "ratio"],
            [(r.scalar, r.free_nodes, r.technique, fmt(r.run_time_s * 1e6), fmt(r.baseline_s * 1e6),
              fmt(r.run_time_s / r.baseline_s if r.baseline_s > 0 else math.nan)) for r in cost]))
    whole = [r for r in rows if r.study == "whole_mesh"]
    if whole:
        md.append("\n## Whole mesh: rigid ring and method 300 propagation against the converged full mesh\n\n")
        md.append(markdown_table(
            ["technique", "variant", "ticks / rounds", "run time us", "normal N", "converged N", "error N", "error %"],
            [(r.technique, r.variant, r.iterations, fmt(r.run_time_s * 1e6), fmt(r.force_n, 6), fmt(r.reference_n, 6),
              fmt(r.error_n), fmt(r.error_pct)) for r in whole]))
    return "".join(md)
