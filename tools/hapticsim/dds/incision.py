"""The incision a cut leaves, and the force across the cutting stroke, for the report (hapticsim.dds.report).

incision.png: the cut object at its home positions and at the end of the run, side by side on one scale,
zoomed on the cut (the box around the cut's new nodes and the tool's cutting path, plus a margin of a few
edge lengths), seen in the surface plane there: the mesh edges thin, the open edges the cut made (boundary
edges that the first topology did not have) bold, the tool's path in contact (dashed) and while cutting
(solid). At home the two lips of the cut lie on one line; at the end they stand apart as the cut gapes.

cut_force.png: the force of the cutting tool against time (the board's force reports as the host received
them, from the recording) and along the stroke against the tool's x (the device's own log when there is
one), the cutting intervals (cut start to cut stop) shaded and the cut threshold drawn. It shows both the
normal force that the cut test compares with the threshold (the report's `normal`, before the give) and
the rendered force |F| the motors push with, which drops by the material's cut_give while cutting ([0112]).
The host's --force-log has no samples while cutting (its force-error meter leaves them out), so it is not
a source here.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

from hapticsim.dds.record_format import RecordingError  # noqa: E402

CUT_COLOUR = "tab:red"
TOOL_COLOUR = "tab:blue"


def edges_of(triangles: np.ndarray) -> dict[tuple[int, int], int]:
    """Every undirected edge of the triangles (lower index first) with the number of faces using it."""
    count: dict[tuple[int, int], int] = defaultdict(int)
    for a, b, c in np.asarray(triangles, dtype=np.int64).reshape(-1, 3).tolist():
        for i, j in ((a, b), (b, c), (c, a)):
            count[(i, j) if i < j else (j, i)] += 1
    return count


def boundary_edges(triangles: np.ndarray) -> set[tuple[int, int]]:
    """The edges used by exactly one face."""
    return {e for e, n in edges_of(triangles).items() if n == 1}


def cut_open_edges(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """The boundary edges of `after` that `before` did not have: the lips a cut opened (node indices, E x 2).
    Node indices are those of the topology topic, where a cut appends its new nodes."""
    opened = sorted(boundary_edges(after) - boundary_edges(before))
    return np.asarray(opened, dtype=np.int64).reshape(-1, 2)


def lip_pairs(home: np.ndarray, open_edges: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """Pairs of distinct nodes on the open edges that share a home position (m, within `tol`): the two sides
    of the cut at one point of it, which the gape pulls apart."""
    nodes = np.unique(open_edges)
    pairs: list[tuple[int, int]] = []
    for k, i in enumerate(nodes.tolist()):
        for j in nodes[k + 1:].tolist():
            if float(np.linalg.norm(home[i] - home[j])) <= tol:
                pairs.append((i, j))
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 2)


@dataclass
class SurfaceFrame:
    """Projection onto the surface plane at the cut: in-plane unit axes u, v (m -> m) and their labels."""
    u: np.ndarray
    v: np.ndarray
    u_label: str
    v_label: str

    def project(self, pts: np.ndarray) -> np.ndarray:
        p = np.asarray(pts, dtype=float).reshape(-1, 3)
        return np.stack([p @ self.u, p @ self.v], axis=1)


def surface_frame(home: np.ndarray, triangles: np.ndarray, nodes: np.ndarray) -> SurfaceFrame:
    """The plane of the home faces touching `nodes` (all faces when none do): the two world axes least along
    its area-weighted normal, made orthogonal to it, so a plane normal to z is seen as x-y."""
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    near = np.isin(tri, nodes).any(axis=1) if len(nodes) else np.ones(len(tri), dtype=bool)
    t = tri[near] if near.any() else tri
    n = np.cross(home[t[:, 1]] - home[t[:, 0]], home[t[:, 2]] - home[t[:, 0]]).sum(axis=0)
    norm = float(np.linalg.norm(n))
    n = n / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
    names = "xyz"
    drop = int(np.argmax(np.abs(n)))
    keep = [k for k in range(3) if k != drop]
    axes = np.eye(3)
    u = axes[keep[0]] - float(axes[keep[0]] @ n) * n
    u /= np.linalg.norm(u)
    v = axes[keep[1]] - float(axes[keep[1]] @ n) * n - float(axes[keep[1]] @ u) * u
    v /= np.linalg.norm(v)
    return SurfaceFrame(u, v, f"{names[keep[0]]} (mm)", f"{names[keep[1]]} (mm)")


def zoom_box(points: np.ndarray, edge_length: float, margin_edges: float = 2.0) -> tuple[float, float, float, float]:
    """(u0, u1, v0, v1): the bounding box of 2-D `points` grown by `margin_edges` edge lengths on every side."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    m = margin_edges * edge_length
    return (float(p[:, 0].min()) - m, float(p[:, 0].max()) + m, float(p[:, 1].min()) - m, float(p[:, 1].max()) + m)


@dataclass
class Incision:
    """One object's cut at the end of a recording."""
    object_id: int
    triangles: np.ndarray     # the last topology (F x 3)
    home: np.ndarray          # home positions of its nodes (N x 3, m)
    end: np.ndarray           # positions at the end of the run (N x 3, m)
    end_time_s: float         # simulated time of `end`
    new_nodes: np.ndarray     # the nodes the cuts added (indices)
    open_edges: np.ndarray    # the boundary edges the cuts created (E x 2)
    lips: np.ndarray          # node pairs sharing a home on the cut (P x 2)
    homes_recorded: bool      # False: the recording had no homes; the first positions stand in for them

    def lip_gaps(self) -> np.ndarray:
        """Distance between the two nodes of each lip pair at the end (m)."""
        if len(self.lips) == 0:
            return np.zeros(0)
        return np.linalg.norm(self.end[self.lips[:, 0]] - self.end[self.lips[:, 1]], axis=1)

    def edge_length(self) -> float:
        """Median home length of the mesh edges (m): the scale of the zoom margin."""
        e = np.asarray(list(edges_of(self.triangles)), dtype=np.int64).reshape(-1, 2)
        lengths = np.linalg.norm(self.home[e[:, 0]] - self.home[e[:, 1]], axis=1)
        lengths = lengths[lengths > 0]
        return float(np.median(lengths)) if len(lengths) else 0.0


def find_incision(object_id: int, first_tri: np.ndarray, last_tri: np.ndarray, home: np.ndarray | None,
                  first_positions: dict[int, np.ndarray], end: tuple[float, np.ndarray]) -> Incision | None:
    """The incision of one object from its first and last topology. `home`: the last topology's home positions
    (None when the recording carries none: each node then takes its position in the first positions sample
    that has it, `first_positions` by node count). `end`: (time, positions) of the last positions sample.
    None when the last positions do not cover the last topology's nodes."""
    t_end, pts = end
    n_last = int(np.asarray(last_tri).max()) + 1
    if len(pts) < n_last:
        return None
    recorded = home is not None and len(home) >= len(pts)
    if recorded:
        assert home is not None
        h = np.asarray(home, dtype=float)[:len(pts)]
    else:
        h = np.full_like(pts, np.nan)
        for count in sorted(first_positions):
            if count <= len(pts):
                fill = np.isnan(h[:count, 0])
                h[:count][fill] = first_positions[count][:count][fill]
        if np.isnan(h).any():
            return None
    n_first = int(np.asarray(first_tri).max()) + 1
    opened = cut_open_edges(first_tri, last_tri)
    return Incision(object_id, np.asarray(last_tri, dtype=np.int64).reshape(-1, 3), h, np.asarray(pts, dtype=float),
                    t_end, np.arange(n_first, len(pts)), opened, lip_pairs(h, opened), recorded)


def cutting_intervals(cut_events: list[tuple[float, str]], t_last: float) -> list[tuple[float, float]]:
    """(start, stop) simulated times of each cut: a CUT_START to the next CUT_STOP (a cut still open at the
    end of the recording stops at `t_last`)."""
    out: list[tuple[float, float]] = []
    start: float | None = None
    for t, kind in sorted(cut_events):
        if kind == "CUT_START" and start is None:
            start = t
        elif kind == "CUT_STOP" and start is not None:
            out.append((start, t))
            start = None
    if start is not None:
        out.append((start, max(start, t_last)))
    return out


def in_intervals(t: np.ndarray, intervals: list[tuple[float, float]]) -> np.ndarray:
    mask = np.zeros(len(t), dtype=bool)
    for a, b in intervals:
        mask |= (t >= a) & (t <= b)
    return mask


def plot_incision(inc: Incision, tool: np.ndarray, out_dir: Path, margin_edges: float = 2.0,
                  name: str = "incision.png") -> tuple[Path, dict[str, float]]:
    """Writes out_dir/name. `tool`: the tool samples of the cutting tool in contact, rows (t, x, y, z,
    cutting 0/1). Returns the file and its figures (the zoom box in the surface plane, m)."""
    frame = surface_frame(inc.home, inc.triangles, np.unique(inc.open_edges))
    home2, end2 = frame.project(inc.home), frame.project(inc.end)
    path2 = frame.project(tool[:, 1:4]) if len(tool) else np.zeros((0, 2))
    cutting = tool[:, 4] > 0.5 if len(tool) else np.zeros(0, dtype=bool)
    focus = [home2[inc.new_nodes], home2[np.unique(inc.open_edges)], path2[cutting]]
    focus_pts = np.concatenate([f for f in focus if len(f)] or [home2])
    box = zoom_box(focus_pts, inc.edge_length(), margin_edges)
    width, height = box[1] - box[0], box[3] - box[2]
    wide = width >= height
    fig, axes = plt.subplots(2 if wide else 1, 1 if wide else 2, sharex=True, sharey=True,
                             figsize=(10, max(4.0, 2 * 9.0 * height / width + 1.6)) if wide
                             else (max(6.0, 2 * 6.0 * width / height + 1.6), 7))
    gaps = inc.lip_gaps()
    edges = np.asarray(list(edges_of(inc.triangles)), dtype=np.int64).reshape(-1, 2)
    titles = ("home (undeformed) positions: the cut's two lips lie on one line"
              + ("" if inc.homes_recorded else " (first positions: no homes recorded)"),
              f"at the end of the run, t = {inc.end_time_s:.2f} s (after release)"
              + (f": lips {1e3 * float(gaps.mean()):.2f} mm apart (mean), {1e3 * float(gaps.max()):.2f} mm (max)"
                 if len(gaps) else ""))
    for ax, pts, title in zip(axes, (home2, end2), titles):
        mm = pts * 1e3
        ax.add_collection(PolyCollection(mm[inc.triangles], facecolors="#f3e6d8", edgecolors="none", zorder=0))
        ax.add_collection(LineCollection(mm[edges], colors="0.45", linewidths=0.4, zorder=1))
        ax.add_collection(LineCollection(mm[inc.open_edges], colors=CUT_COLOUR, linewidths=3.2, zorder=3,
                                         label=f"open edges the cut made ({len(inc.open_edges)})"))
        ax.plot(mm[inc.new_nodes, 0], mm[inc.new_nodes, 1], "o", ms=2.5, color="darkred", zorder=4,
                label=f"new nodes ({len(inc.new_nodes)})")
        if len(path2):
            p = path2 * 1e3
            ax.plot(p[:, 0], p[:, 1], "--", color=TOOL_COLOUR, lw=0.9, zorder=5, label="tool path in contact")
            pc = np.where(cutting[:, None], p, np.nan)
            ax.plot(pc[:, 0], pc[:, 1], "-", color=TOOL_COLOUR, lw=1.1, zorder=5,
                    label="tool path while cutting")
            ax.plot(p[0, 0], p[0, 1], ">", color=TOOL_COLOUR, ms=6, zorder=6, label="tool path start")
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(box[0] * 1e3, box[1] * 1e3)
        ax.set_ylim(box[2] * 1e3, box[3] * 1e3)
        ax.set_ylabel(frame.v_label)
    axes[-1].set_xlabel(frame.u_label)
    if not wide:
        axes[0].set_xlabel(frame.u_label)
    axes[0].legend(fontsize=7, loc="upper left", framealpha=0.9)
    fig.suptitle(f"incision in object {inc.object_id}, seen in the surface plane (zoom: the cut and the tool "
                 f"path + {margin_edges:g} edge lengths)", fontsize=11)
    fig.tight_layout()
    png = out_dir / name
    fig.savefig(png, dpi=110)
    plt.close(fig)
    figures = {"zoom_u0_m": box[0], "zoom_u1_m": box[1], "zoom_v0_m": box[2], "zoom_v1_m": box[3]}
    return png, figures


def read_device_log(path: Path) -> dict[str, np.ndarray]:
    """The device emulator's --log CSV (tools/hapticsim/emulator/README.md): the columns the force plot reads,
    by name. Raises RecordingError naming the file, line and column."""
    want = ("t", "tick", "pos_x", "pos_y", "pos_z", "force_x", "force_y", "force_z", "normal_force", "in_contact")
    with path.open(encoding="utf-8") as f:
        header = f.readline().strip().split(",")
        missing = [c for c in want if c not in header]
        if missing:
            raise RecordingError(f"{path}:1: header lacks {', '.join(missing)}: expected the emulator's log columns "
                                 f"({', '.join(want)}, ...)")
        idx = [header.index(c) for c in want]
        rows: list[list[float]] = []
        for lineno, line in enumerate(f, start=2):
            parts = line.rstrip("\n").split(",")
            if len(parts) != len(header):
                raise RecordingError(f"{path}:{lineno}: {len(parts)} fields, expected {len(header)}")
            row = []
            for name, i in zip(want, idx):
                try:
                    row.append(float(parts[i]))
                except ValueError as exc:
                    raise RecordingError(f"{path}:{lineno}: column {name} = {parts[i]!r}: expected a number") from exc
            rows.append(row)
    a = np.asarray(rows, dtype=float).reshape(-1, len(want))
    return {name: a[:, k] for k, name in enumerate(want)}


def rendered_share(normal: np.ndarray, magnitude: np.ndarray, cutting: np.ndarray,
                   floor_n: float = 0.05) -> float | None:
    """Median |F| / normal over the cutting samples with a normal force above `floor_n`: 1 - cut_give when the
    rendering applies the give ([0112]). None without such samples."""
    m = cutting & (normal > floor_n)
    if not m.any():
        return None
    return float(np.median(magnitude[m] / normal[m]))


def plot_cut_force(force: np.ndarray, tool: np.ndarray, intervals: list[tuple[float, float]],
                   threshold_n: float | None, device: dict[str, np.ndarray] | None, out_dir: Path
                   ) -> tuple[Path, dict[str, float]]:
    """Writes cut_force.png. `force`: the cutting tool's force reports, rows (t, normal, |F|); `tool`: its tool
    samples, rows (t, x, y, z, ...); `intervals`: cutting (start, stop) times; `device`: read_device_log or
    None (the lower panel then takes the force reports at the tool's x interpolated from the tool samples)."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 8))
    t, fn, fm = force[:, 0], force[:, 1], force[:, 2]
    cutting = in_intervals(t, intervals)
    share = rendered_share(fn, fm, cutting)
    figures: dict[str, float] = {"cut_intervals": float(len(intervals))}
    if share is not None:
        figures["cut_rendered_share"] = share
    # Upper: against time, the region around the contact.
    touching = np.nonzero(fn > 1e-3)[0]
    lo = float(t[touching[0]]) - 0.1 if len(touching) else float(t[0])
    hi = float(t[touching[-1]]) + 0.1 if len(touching) else float(t[-1])
    for k, (a, b) in enumerate(intervals):
        a1.axvspan(a, max(b, a + 1e-3), color="tab:purple", alpha=0.15, lw=0,
                   label="cutting (cut start to cut stop)" if k == 0 else None)
    a1.plot(t, fn, lw=1.0, color="tab:green", label="normal force (report's normal, before the give: the cut test)")
    given = f": {share:.0%} of the normal while cutting (give {1 - share:.0%}, [0112])" if share is not None else ""
    a1.plot(t, fm, lw=1.0, color="tab:orange", label=f"rendered force |F| (report's force){given}")
    if threshold_n is not None:
        a1.axhline(threshold_n, color=CUT_COLOUR, ls="--", lw=1.0, label=f"cut threshold {threshold_n:g} N")
    a1.set_xlim(lo, hi)
    if intervals and share is not None:
        # The give at the first cut's start: the rendered force steps down while the normal force goes on.
        t0 = intervals[0][0]
        k = int(np.searchsorted(t, t0))
        if k < len(t):
            a1.annotate(f"cut starts: |F| drops to {share:.0%} of the normal", xy=(float(t[k]), float(fm[k])),
                        xytext=(float(t[k]) + 0.06 * (hi - lo), float(fm[k]) * 0.3), fontsize=8,
                        arrowprops={"arrowstyle": "->", "color": "0.2"})
    a1.set_xlabel("simulated time (s)")
    a1.set_ylabel("force (N)")
    a1.set_title("the board's force reports as the host received them (recording)", fontsize=10)
    top = max(float(fn.max(initial=0.0)), float(fm.max(initial=0.0)), threshold_n or 0.0)
    a1.set_ylim(min(0.0, float(fn.min(initial=0.0))) - 0.02, 1.4 * top + 0.01)
    a1.legend(fontsize=7, loc="upper left", ncol=2)
    # Lower: along the stroke, against the tool's x.
    if device is not None:
        on = device["in_contact"] > 0.5
        x = device["pos_x"][on]
        dn = device["normal_force"][on]
        dm = np.linalg.norm(np.stack([device["force_x"], device["force_y"], device["force_z"]], axis=1), axis=1)[on]
        source = "the device's own log (emulator.csv), in contact"
    else:
        tt = tool[:, 0] if len(tool) else np.zeros(0)
        on = (fn > 1e-3) & (t >= tt.min()) & (t <= tt.max()) if len(tt) else np.zeros(len(t), dtype=bool)
        x = np.interp(t[on], tt, tool[:, 1]) if len(tt) else np.zeros(0)
        dn, dm = fn[on], fm[on]
        source = "the force reports at the tool's x (recording), in contact"
    if len(tool):
        for k, (a, b) in enumerate(intervals):
            xs = np.interp([a, b], tool[:, 0], tool[:, 1]) * 1e3
            inside = tool[(tool[:, 0] >= a) & (tool[:, 0] <= b), 1] * 1e3
            x0 = float(min(xs.min(), inside.min() if len(inside) else xs.min()))
            x1 = float(max(xs.max(), inside.max() if len(inside) else xs.max()))
            a2.axvspan(x0, max(x1, x0 + 0.1), color="tab:purple", alpha=0.15, lw=0,
                       label="cutting (the tool's x from cut start to cut stop)" if k == 0 else None)
    a2.plot(x * 1e3, dn, lw=1.0, color="tab:green", label="normal force (before the give)")
    a2.plot(x * 1e3, dm, lw=1.0, color="tab:orange", label="rendered force |F|")
    if threshold_n is not None:
        a2.axhline(threshold_n, color=CUT_COLOUR, ls="--", lw=1.0, label=f"cut threshold {threshold_n:g} N")
    a2.set_xlabel("tool x (mm)")
    a2.set_ylabel("force (N)")
    a2.set_title(f"along the stroke: {source}", fontsize=10)
    top = max(float(dn.max(initial=0.0)), float(dm.max(initial=0.0)), threshold_n or 0.0)
    a2.set_ylim(min(0.0, float(dn.min(initial=0.0))) - 0.02, 1.4 * top + 0.01)
    a2.legend(fontsize=7, loc="upper left", ncol=2)
    fig.suptitle("force across the cutting stroke", fontsize=11)
    fig.tight_layout()
    png = out_dir / "cut_force.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png, figures


def tool_rows(samples: list[dict[str, Any]], tool_id: int, intervals: list[tuple[float, float]]) -> np.ndarray:
    """The tool samples of `tool_id` in contact as rows (t, x, y, z, cutting 0/1)."""
    rows = [(s["sim_time_ns"] * 1e-9, s["point"]["x"], s["point"]["y"], s["point"]["z"])
            for s in samples if int(s["tool_id"]) == tool_id and s["in_contact"]]
    a = np.asarray(rows, dtype=float).reshape(-1, 4)
    return np.concatenate([a, in_intervals(a[:, 0], intervals)[:, None].astype(float)], axis=1)
