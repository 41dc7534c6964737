"""Error against run time: per poke scene, every configuration's run time per step
and to completion against its RMS / max displacement error (m and % of the poke depth) and the force
error on the poked node; the Pareto front (total run time vs RMS error) is marked, and the 1 %
target is checked against full-mesh relaxation. The contact rows (bounded technique iterations, cost per
iteration and patch size, whole-mesh propagation vs the converged full mesh) follow on the same page
(contact_error.py), so one report shows deformation and contact error against run time."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from . import contact_error  # noqa: E402
from .common import fmt, markdown_table, number, read_csv  # noqa: E402

COLUMNS = (
    "scene", "nodes", "mode", "integrator", "substeps", "min_displacement_m", "min_force_N", "level_cap", "steps",
    "ms_per_step", "total_ms", "time_to_1pct_ms", "rms_err_m", "rms_err_pct", "max_err_m", "max_err_pct",
    "force_err_N", "force_err_pct", "peak_active", "complete",
)


@dataclass
class Point:
    scene: str
    nodes: int
    mode: str
    integrator: str
    substeps: int
    threshold: str
    level_cap: str
    steps: int
    ms_per_step: float
    total_ms: float
    time_to_1pct_ms: float
    rms_m: float
    rms_pct: float
    max_m: float
    max_pct: float
    force_n: float
    force_pct: float
    peak_active: int
    complete: bool
    pareto: bool = False

    @property
    def label(self) -> str:
        thr = self.threshold
        return f"{self.mode} {self.integrator} x{self.substeps} {thr} cap {self.level_cap}"


def load(path: Path) -> list[Point]:
    rows = read_csv(path, COLUMNS)
    pts: list[Point] = []
    for i, r in enumerate(rows):
        d = number(r, "min_displacement_m", path, i)
        f = number(r, "min_force_N", path, i)
        thr = f"disp>{fmt(d)} m" if d >= 0 else (f"force>{fmt(f)} N" if f >= 0 else "level only")
        pts.append(Point(
            scene=r["scene"], nodes=int(number(r, "nodes", path, i)), mode=r["mode"], integrator=r["integrator"],
            substeps=int(number(r, "substeps", path, i)), threshold=thr, level_cap=r["level_cap"],
            steps=int(number(r, "steps", path, i)), ms_per_step=number(r, "ms_per_step", path, i),
            total_ms=number(r, "total_ms", path, i), time_to_1pct_ms=number(r, "time_to_1pct_ms", path, i),
            rms_m=number(r, "rms_err_m", path, i), rms_pct=number(r, "rms_err_pct", path, i),
            max_m=number(r, "max_err_m", path, i), max_pct=number(r, "max_err_pct", path, i),
            force_n=number(r, "force_err_N", path, i), force_pct=number(r, "force_err_pct", path, i),
            peak_active=int(number(r, "peak_active", path, i)), complete=r["complete"] == "1",
        ))
    return pts


def mark_pareto(points: list[Point]) -> None:
    """A point is on the front when no other point is both faster (total run time) and more accurate."""
    for p in points:
        p.pareto = not any(
            (q.total_ms <= p.total_ms and q.rms_pct <= p.rms_pct) and (q.total_ms < p.total_ms or q.rms_pct < p.rms_pct)
            for q in points
        )


@dataclass
class Target:
    scene: str
    best_label: str
    best_ms: float
    full_label: str
    full_ms: float

    @property
    def ratio(self) -> float:
        return self.best_ms / self.full_ms if self.full_ms > 0 else math.nan

    @property
    def met(self) -> bool:
        return self.ratio <= 0.2


def target(points: list[Point]) -> Target | None:
    """The fastest active-set point to reach 1 % RMS (and still be within 1 % at completion) against
    the fastest full-mesh relaxation to 1 % RMS: both as run time until the error first reached 1 %."""
    active = [p for p in points if p.mode == "active" and p.rms_pct <= 1.0 and not math.isnan(p.time_to_1pct_ms)]
    full = [p for p in points if p.mode == "full" and not math.isnan(p.time_to_1pct_ms)]
    if not active or not full:
        return None
    best = min(active, key=lambda p: p.time_to_1pct_ms)
    ref = min(full, key=lambda p: p.time_to_1pct_ms)
    return Target(points[0].scene, best.label, best.time_to_1pct_ms, ref.label, ref.time_to_1pct_ms)


def plot(scene: str, points: list[Point], out: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    for ax, xkey, xlabel in ((axes[0], "total_ms", "run time to completion (ms)"),
                             (axes[1], "ms_per_step", "run time per host step (ms)")):
        for mode, marker in (("active", "o"), ("full", "s")):
            for integ, color in zip(("eq3", "symplectic_euler", "velocity_verlet", "implicit_euler"),
                                    ("tab:red", "tab:blue", "tab:green", "tab:purple")):
                sel = [p for p in points if p.mode == mode and p.integrator.startswith(integ)]
                if sel:
                    ax.scatter([getattr(p, xkey) for p in sel], [max(p.rms_pct, 1e-6) for p in sel], marker=marker,
                               color=color, alpha=0.75, label=f"{mode} {integ}")
        front = sorted((p for p in points if p.pareto), key=lambda p: getattr(p, xkey))
        if xkey == "total_ms" and front:
            ax.plot([p.total_ms for p in front], [max(p.rms_pct, 1e-6) for p in front], "k--", lw=1.2,
                    label="Pareto front")
            ax.scatter([p.total_ms for p in front], [max(p.rms_pct, 1e-6) for p in front], s=120,
                       facecolors="none", edgecolors="k")
        ax.axhline(1.0, color="gray", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("RMS displacement error (% of poke depth)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Error against run time: {scene}")
    fig.tight_layout()
    path = out / f"error_vs_runtime_{scene}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write(data: Path, out: Path) -> Path:
    points = load(data / "error_vs_runtime.csv")
    out.mkdir(parents=True, exist_ok=True)
    md = ["# Error against run time (poke scenes)\n",
          "Each scene is poked 1 mm (one edge length) at its centre node and held; the reference is the Newton "
          "static equilibrium (relative residual 1e-10). RMS error is over the nodes whose reference or simulated "
          "displacement is at least 0.1 % of the depth; max over all nodes. `full` = full-mesh relaxation (every node "
          "every step), `active` = method 300 on the active set. Host step 1 ms; explicit integrators substep as the "
          "load-time stability policy requires. Time to completion is the block 380 rule; for full-mesh runs the "
          "time to 1 % is also given. Pareto points (total run time vs RMS error) are marked with a star.\n"]
    targets: list[Target] = []
    for scene in dict.fromkeys(p.scene for p in points):
        sel = [p for p in points if p.scene == scene]
        mark_pareto(sel)
        png = plot(scene, sel, out)
        t = target(sel)
        if t:
            targets.append(t)
        md.append(f"\n## {scene} ({sel[0].nodes} nodes)\n\n![plot]({png.name})\n\n")
        md.append(markdown_table(
            ["", "mode", "integrator", "sub", "continue rule", "cap", "steps", "ms/step", "total ms", "ms to 1 %",
             "RMS m", "RMS %", "max m", "max %", "force N", "force %", "peak active", "done"],
            [("*" if p.pareto else "", p.mode, p.integrator, p.substeps, p.threshold, p.level_cap, p.steps,
              fmt(p.ms_per_step), fmt(p.total_ms), fmt(p.time_to_1pct_ms), fmt(p.rms_m), fmt(p.rms_pct), fmt(p.max_m),
              fmt(p.max_pct), fmt(p.force_n), fmt(p.force_pct), p.peak_active, "yes" if p.complete else "no")
             for p in sorted(sel, key=lambda p: (p.mode, p.total_ms))]))
    md.append("\n## Target: 1 % RMS in at most 1/5 of the full-mesh run time\n\n")
    md.append(markdown_table(
        ["scene", "fastest active point to 1 %", "ms", "fastest full-mesh to 1 %", "ms", "ratio", "met"],
        [(t.scene, t.best_label, fmt(t.best_ms), t.full_label, fmt(t.full_ms), fmt(t.ratio), "yes" if t.met else "NO")
         for t in targets]))
    md.append(contact_error.section(data, out))
    path = out / "error_vs_runtime.md"
    path.write_text("".join(md))
    return path
