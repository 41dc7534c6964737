"""Stability map per integrator: one node on its home spring, k/m from 1e2 to 1e10
1/s^2, dt from 1e-5 to 1e-2 s, damping ratio 0 to 2; each cell stable (energy never above 1.05 E0),
bounded (grew, but stayed below 100 E0 within the run) or diverged, with the theoretical explicit
bound dt(k/m, zeta) drawn over it."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from .common import ReportInputError, fmt, markdown_table, number, read_csv  # noqa: E402

COLUMNS = ("integrator", "k_over_m", "dt_s", "zeta", "class", "energy_ratio", "steps", "theory_bound_s")
CLASSES = {"stable": 0, "bounded": 1, "diverged": 2}


def load(path: Path) -> list[dict[str, object]]:
    rows = read_csv(path, COLUMNS)
    cells: list[dict[str, object]] = []
    for i, r in enumerate(rows):
        cls = r["class"]
        if cls not in CLASSES:
            raise ReportInputError(f"{path}: row {i + 2}, column 'class' = {cls!r}: expected one of {', '.join(CLASSES)}")
        cells.append({
            "integrator": r["integrator"], "km": number(r, "k_over_m", path, i), "dt": number(r, "dt_s", path, i),
            "zeta": number(r, "zeta", path, i), "class": cls, "ratio": number(r, "energy_ratio", path, i),
            "bound": number(r, "theory_bound_s", path, i),
        })
    return cells


def plot(integrator: str, cells: list[dict[str, object]], out: Path) -> Path:
    zetas = sorted({float(c["zeta"]) for c in cells})  # type: ignore[arg-type]
    kms = sorted({float(c["km"]) for c in cells})  # type: ignore[arg-type]
    dts = sorted({float(c["dt"]) for c in cells})  # type: ignore[arg-type]
    fig, axes = plt.subplots(1, len(zetas), figsize=(3.2 * len(zetas), 3.6), sharey=True)
    cmap = ListedColormap(["#4caf50", "#ffc107", "#e53935"])
    for ax, z in zip(axes, zetas):
        grid = [[math.nan] * len(kms) for _ in dts]
        for c in cells:
            if c["zeta"] == z:
                grid[dts.index(float(c["dt"]))][kms.index(float(c["km"]))] = CLASSES[str(c["class"])]  # type: ignore[arg-type]
        lkm = [math.log10(k) for k in kms]
        ldt = [math.log10(d) for d in dts]
        ax.pcolormesh(_edges(lkm), _edges(ldt), grid, cmap=cmap, vmin=0, vmax=2, shading="flat")
        # Theoretical bound: dt = bound(k/m), on a fine k/m axis from the cells' values.
        bounds = sorted(((float(c["km"]), float(c["bound"])) for c in cells if c["zeta"] == z and c["dt"] == dts[0]))
        xs = [math.log10(k) for k, b in bounds if b > 0 and math.isfinite(b)]
        ys = [math.log10(b) for k, b in bounds if b > 0 and math.isfinite(b)]
        if xs:
            ax.plot(xs, ys, "k-", lw=1.5, label="theory bound")
        ax.set_ylim(ldt[0] - 0.25, ldt[-1] + 0.25)
        ax.set_title(f"zeta = {z:g}")
        ax.set_xlabel("log10 k/m (1/s^2)")
    axes[0].set_ylabel("log10 dt (s)")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower left")
            break
    fig.suptitle(f"Stability map: {integrator} (green stable, amber bounded, red diverged)")
    fig.tight_layout()
    path = out / f"stability_map_{integrator}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _edges(centres: list[float]) -> list[float]:
    if len(centres) == 1:
        return [centres[0] - 0.5, centres[0] + 0.5]
    mids = [(a + b) / 2 for a, b in zip(centres, centres[1:])]
    return [centres[0] - (mids[0] - centres[0])] + mids + [centres[-1] + (centres[-1] - mids[-1])]


def write(data: Path, out: Path) -> Path:
    cells = load(data / "stability_map.csv")
    out.mkdir(parents=True, exist_ok=True)
    md = ["# Stability map per integrator\n\n",
          "One node (m = 1 g) on its home spring, released from 1 mm; run for 20 periods (at most 20000 steps, "
          "at least 200). *stable*: the energy never rose above 1.05 E0; *bounded*: it rose but stayed below "
          "100 E0 within the run; *diverged*: it passed 100 E0 or became non-finite. The black line is the "
          "theoretical bound from the integrator's 1-DOF amplification matrix (for symplectic Euler "
          "(2/w)(sqrt(1+z^2)-z), i.e. 2 sqrt(m/k) undamped; equation (3) as written has no stable step undamped).\n"]
    summary = []
    for integ in dict.fromkeys(str(c["integrator"]) for c in cells):
        sel = [c for c in cells if c["integrator"] == integ]
        png = plot(integ, sel, out)
        counts = {k: sum(1 for c in sel if c["class"] == k) for k in CLASSES}
        # Agreement with theory: cells below the bound should not diverge, cells above should not be stable.
        below = [c for c in sel if float(c["dt"]) < float(c["bound"])]  # type: ignore[arg-type]
        above = [c for c in sel if float(c["dt"]) > float(c["bound"])]  # type: ignore[arg-type]
        ok_below = sum(1 for c in below if c["class"] != "diverged")
        ok_above = sum(1 for c in above if c["class"] != "stable")
        summary.append((integ, counts["stable"], counts["bounded"], counts["diverged"], f"{ok_below}/{len(below)}",
                        f"{ok_above}/{len(above)}"))
        md.append(f"\n## {integ}\n\n![map]({png.name})\n")
    md.insert(1, "\n" + markdown_table(["integrator", "stable", "bounded", "diverged", "below bound: not diverged",
                                        "above bound: not stable"], summary) + "\n")
    path = out / "stability_map.md"
    path.write_text("".join(md))
    return path


__all__ = ["write", "load", "fmt"]
