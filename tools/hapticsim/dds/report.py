"""Plots force and deformation over time from a recording (hapticsim.dds.recorder).

    python -m hapticsim.dds.report run.jsonl [--out DIR] [--force-log force.csv] [--device-log emulator.csv]
                                     [--cut-threshold N]

Writes DIR/force_deformation.png (force magnitude and normal component per tool, largest node displacement
per object, face count per object, contact and cut events marked), DIR/cut_topology.png when the topology
changed (the whole mesh before and after, seen from above), DIR/incision.png (the cut zoomed, at home and at
the end, its open edges and the tool's path) and DIR/cut_force.png (the cutting tool's force across the
stroke, cutting shaded, the threshold drawn; hapticsim.dds.incision) when something was cut, and
DIR/summary.md. With the host's --force-log CSV it also writes DIR/force_vs_reference.png (the board's force
next to the host's full-mesh reference at the same board tick) and a table of the force steps at patch
hand-offs, board face changes and cuts in both, which tells whether a spike is the device's or the
reference's.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hapticsim import cliargs
from hapticsim.dds import incision  # noqa: E402
from hapticsim.dds.record_format import RecordingError, read_records  # noqa: E402

__all__ = ["summarise", "read_records", "RecordingError", "main"]


def read_force_log(path: Path) -> dict[str, Any]:
    """The host's --force-log CSV: columns t_s, tick, patch_id, face, board_f{x,y,z}, board_fn, ref_f{x,y,z},
    ref_fn, event, tool_{x,y,z} (the tool point; an older log without them is read too). Raises RecordingError
    naming the file, line and column on a malformed row."""
    cols: dict[str, list[float]] = defaultdict(list)
    events: list[str] = []
    numeric = ("t_s", "tick", "patch_id", "face", "board_fx", "board_fy", "board_fz", "board_fn",
               "ref_fx", "ref_fy", "ref_fz", "ref_fn")
    tool = ("tool_x", "tool_y", "tool_z")
    with path.open(encoding="utf-8") as f:
        header = f.readline().strip().split(",")
        expected = [*numeric, "event", *tool]
        if header not in (expected, expected[:len(numeric) + 1]):
            raise RecordingError(f"{path}:1: header {header!r}: expected {expected!r}")
        trailing = tool if len(header) == len(expected) else ()
        for lineno, line in enumerate(f, start=2):
            parts = line.rstrip("\n").split(",")
            if len(parts) != len(header):
                raise RecordingError(f"{path}:{lineno}: {len(parts)} fields, expected {len(header)}")
            values = list(zip(numeric, parts)) + list(zip(trailing, parts[len(numeric) + 1:]))
            for name, v in values:
                try:
                    cols[name].append(float(v))
                except ValueError as exc:
                    raise RecordingError(f"{path}:{lineno}: column {name} = {v!r}: expected a number") from exc
            events.append(parts[len(numeric)])
    out: dict[str, Any] = {k: np.asarray(cols[k], dtype=float) for k in (*numeric, *trailing)}
    out["event"] = events
    return out


def _magnitudes(log: dict[str, Any], who: str) -> np.ndarray:
    return np.linalg.norm(np.stack([log[f"{who}_fx"], log[f"{who}_fy"], log[f"{who}_fz"]], axis=1), axis=1)


def steps_at_events(log: dict[str, Any], window: int = 3, floor_n: float = 0.05) -> dict[str, dict[str, float]]:
    """Per event kind: the largest change of |F| from the sample before the event to the `window` samples
    from it on, for the board force and the reference, relative to |F| before (p50 and max). Events where
    |F| before is below `floor_n` (the tool barely touching, where any change is a huge ratio) are left out."""
    fb, fr = _magnitudes(log, "board"), _magnitudes(log, "ref")
    kinds: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for i, kind in enumerate(log["event"]):
        if not kind or i == 0 or i + window > len(fb) or min(float(fb[i - 1]), float(fr[i - 1])) < floor_n:
            continue
        jb = float(np.max(np.abs(fb[i:i + window] - fb[i - 1])))
        jr = float(np.max(np.abs(fr[i:i + window] - fr[i - 1])))
        kinds[str(kind)].append((jb / float(fb[i - 1]), jr / float(fr[i - 1])))
    out: dict[str, dict[str, float]] = {}
    for kind, v in kinds.items():
        a = np.asarray(v)
        out[kind] = {"count": float(len(v)), "board_p50": float(np.median(a[:, 0])), "board_max": float(a[:, 0].max()),
                     "ref_p50": float(np.median(a[:, 1])), "ref_max": float(a[:, 1].max())}
    return out


def plot_force_log(log: dict[str, Any], out_dir: Path) -> Path:
    t = np.asarray(log["t_s"])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(t, _magnitudes(log, "board"), lw=0.8, label="board |F| (force report)")
    a1.plot(t, _magnitudes(log, "ref"), lw=0.8, label="full-mesh reference |F_ref| (same board tick)")
    a1.set_ylabel("force (N)")
    err = np.linalg.norm(np.stack([log["board_fx"] - log["ref_fx"], log["board_fy"] - log["ref_fy"],
                                   log["board_fz"] - log["ref_fz"]], axis=1), axis=1)
    a2.plot(t, err, lw=0.8, color="k", label="|F_board - F_ref|")
    a2.set_ylabel("error (N)")
    a2.set_xlabel("host time (s)")
    colours = {"handoff": "tab:red", "face": "tab:green", "cut": "tab:purple", "download": "tab:grey"}
    seen: set[str] = set()
    for ti, kind in zip(t, log["event"]):
        if not kind:
            continue
        for a in (a1, a2):
            a.axvline(float(ti), color=colours.get(str(kind), "grey"), lw=0.5,
                      label=str(kind) if a is a1 and kind not in seen else None)
        seen.add(str(kind))
    a1.legend(fontsize=7)
    a2.legend(fontsize=7)
    fig.tight_layout()
    png = out_dir / "force_vs_reference.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


def plot_cut_topology(first: tuple[np.ndarray, np.ndarray], last: tuple[np.ndarray, np.ndarray], out_dir: Path) -> Path:
    """The mesh before and after the cuts, seen from above (x-y), as triangle edges."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 5), sharex=True, sharey=True)
    for ax, (pts, tri), title in zip(axes, (first, last), ("before", "after")):
        ax.triplot(pts[:, 0] * 1e3, pts[:, 1] * 1e3, tri, lw=0.3, color="k")
        ax.set_title(f"{title}: {len(tri)} faces, {len(pts)} nodes")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
    axes[0].set_ylabel("y (mm)")
    fig.tight_layout()
    png = out_dir / "cut_topology.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return png


def summarise(recording: Path, out_dir: Path, force_log: Path | None = None, device_log: Path | None = None,
              cut_threshold: float | None = None) -> dict[str, float]:
    """Writes the plots and summary.md of `recording` into `out_dir`; returns the figures. `device_log`: the
    device emulator's --log CSV (the force along the stroke); `cut_threshold`: the cutting threshold (N) the
    host applied, drawn in cut_force.png."""
    force_t: dict[int, list[float]] = defaultdict(list)
    force_mag: dict[int, list[float]] = defaultdict(list)
    force_n: dict[int, list[float]] = defaultdict(list)
    disp_t: dict[int, list[float]] = defaultdict(list)
    disp_max: dict[int, list[float]] = defaultdict(list)
    rest: dict[int, np.ndarray] = {}
    events: list[tuple[float, str]] = []
    # topology per object: (wall time, face count, triangles, home positions or None); the first positions
    # seen per node count, the last positions
    topo: dict[int, list[tuple[float, int, np.ndarray, np.ndarray | None]]] = defaultdict(list)
    pos_by_count: dict[tuple[int, int], np.ndarray] = {}
    last_pos: dict[int, tuple[float, np.ndarray]] = {}
    tool_samples: list[dict[str, Any]] = []
    cut_events: dict[int, list[tuple[float, str]]] = defaultdict(list)
    wall_to_sim: float | None = None
    for topic, wall, s in read_records(recording):
        if topic == "hapticsim_force":
            f = s["force"]
            tid = int(s["tool_id"])
            force_t[tid].append(s["sim_time_ns"] * 1e-9)
            force_mag[tid].append(float(np.linalg.norm([f["x"], f["y"], f["z"]])))
            force_n[tid].append(float(s["normal"]))
        elif topic == "hapticsim_mesh_topology":
            tri = np.asarray(s["triangles"], dtype=np.int64).reshape(-1, 3)
            home_xyz = s.get("home_xyz") or []
            home = np.asarray(home_xyz, dtype=float).reshape(-1, 3) if home_xyz else None
            topo[int(s["object_id"])].append((wall, len(tri), tri, home))
        elif topic == "hapticsim_mesh_positions":
            oid = int(s["object_id"])
            pts = np.asarray(s["xyz"], dtype=float).reshape(-1, 3)
            if wall_to_sim is None:
                wall_to_sim = wall - s["sim_time_ns"] * 1e-9
            pos_by_count.setdefault((oid, len(pts)), pts)
            last_pos[oid] = (s["sim_time_ns"] * 1e-9, pts)
            if oid not in rest:
                rest[oid] = pts
            elif rest[oid].shape != pts.shape:
                # A cut added nodes: the old ones keep their rest positions, the new ones start where they are.
                n_old = min(len(rest[oid]), len(pts))
                rest[oid] = np.concatenate([rest[oid][:n_old], pts[n_old:]])
            disp_t[oid].append(s["sim_time_ns"] * 1e-9)
            disp_max[oid].append(float(np.linalg.norm(pts - rest[oid], axis=1).max()))
        elif topic == "hapticsim_tool_state":
            tool_samples.append(s)
        elif topic in ("hapticsim_contact_event", "hapticsim_cut_event"):
            events.append((s["sim_time_ns"] * 1e-9, str(s["kind"])))
            if topic == "hapticsim_cut_event":
                cut_events[int(s["tool_id"])].append((s["sim_time_ns"] * 1e-9, str(s["kind"])))
    out_dir.mkdir(parents=True, exist_ok=True)
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for tid in sorted(force_t):
        a1.plot(force_t[tid], force_mag[tid], label=f"tool {tid} |F|")
        a1.plot(force_t[tid], force_n[tid], "--", label=f"tool {tid} normal")
    a1.set_ylabel("force (N)")
    a1.legend(fontsize=8)
    for oid in sorted(disp_t):
        a2.plot(disp_t[oid], np.asarray(disp_max[oid]) * 1e3, label=f"object {oid}")
    a2.set_ylabel("largest displacement (mm)")
    a2.legend(fontsize=8)
    off = wall_to_sim or 0.0
    for oid in sorted(topo):
        a3.step([w - off for w, _n, _t, _h in topo[oid]], [n for _w, n, _t, _h in topo[oid]], where="post",
                label=f"object {oid} faces")
    a3.set_ylabel("faces (cuts add faces)")
    a3.set_xlabel("simulated time (s)")
    if topo:
        a3.legend(fontsize=8)
    for t, kind in events:
        for a in (a1, a2, a3):
            a.axvline(t, color="tab:purple" if kind.startswith("CUT") else "grey", lw=0.5)
        a1.annotate(kind, (t, a1.get_ylim()[1]), fontsize=6, rotation=90, va="top")
    fig.tight_layout()
    png = out_dir / "force_deformation.png"
    fig.savefig(png, dpi=100)
    plt.close(fig)
    figures = {
        "force_samples": float(sum(len(v) for v in force_t.values())),
        "peak_force_n": max((max(v) for v in force_mag.values() if v), default=0.0),
        "peak_displacement_m": max((max(v) for v in disp_max.values() if v), default=0.0),
        "events": float(len(events)),
        "cut_events": float(sum(1 for _t, k in events if k.startswith("CUT"))),
    }
    extra = f"\n\n![force and deformation]({png.name})\n"
    # The cutting tool (the one with the most cut starts) and its cutting intervals.
    starts = {tid: sum(1 for _t, k in ev if k == "CUT_START") for tid, ev in cut_events.items()}
    cutter = max(starts, key=lambda tid: starts[tid]) if starts and max(starts.values()) > 0 else None
    t_last = max((max(v) for v in force_t.values() if v), default=0.0)
    intervals = incision.cutting_intervals(cut_events[cutter], t_last) if cutter is not None else []
    drawn: list[int] = []
    for oid in sorted(topo):
        first, last = topo[oid][0], topo[oid][-1]
        figures[f"object{oid}_faces_first"] = float(first[1])
        figures[f"object{oid}_faces_last"] = float(last[1])
        if np.array_equal(first[2], last[2]):
            continue
        n_first, n_last = int(first[2].max()) + 1, int(last[2].max()) + 1
        counts = sorted(n for (o, n) in pos_by_count if o == oid)
        c_first = next((n for n in counts if n >= n_first), None)
        c_last = next((n for n in reversed(counts) if n >= n_last), None)
        if c_first is not None and c_last is not None:
            cut_png = plot_cut_topology((pos_by_count[(oid, c_first)], first[2]), (pos_by_count[(oid, c_last)], last[2]),
                                        out_dir)
            extra += f"\n![the mesh before and after the cuts]({cut_png.name})\n"
        if oid in last_pos and cutter is not None:
            firsts = {n: p for (o, n), p in pos_by_count.items() if o == oid}
            inc = incision.find_incision(oid, first[2], last[2], last[3], firsts, last_pos[oid])
            if inc is not None:
                name = "incision.png" if not drawn else f"incision_object{oid}.png"
                inc_png, box = incision.plot_incision(inc, incision.tool_rows(tool_samples, cutter, intervals), out_dir,
                                                      name=name)
                drawn.append(oid)
                gaps = inc.lip_gaps()
                figures[f"object{oid}_cut_new_nodes"] = float(len(inc.new_nodes))
                figures[f"object{oid}_cut_open_edges"] = float(len(inc.open_edges))
                figures[f"object{oid}_cut_lip_pairs"] = float(len(inc.lips))
                if len(gaps):
                    figures[f"object{oid}_cut_lip_gap_mean_m"] = float(gaps.mean())
                    figures[f"object{oid}_cut_lip_gap_max_m"] = float(gaps.max())
                figures.update({f"object{oid}_{k}": v for k, v in box.items()})
                extra += f"\n![the incision, at home and at the end]({inc_png.name})\n"
    if cutter is not None and force_t.get(cutter):
        rows = np.stack([force_t[cutter], force_n[cutter], force_mag[cutter]], axis=1)
        device = incision.read_device_log(device_log) if device_log is not None else None
        cf_png, cf = incision.plot_cut_force(rows, incision.tool_rows(tool_samples, cutter, intervals), intervals,
                                             cut_threshold, device, out_dir)
        figures.update(cf)
        extra += f"\n![the force across the cutting stroke]({cf_png.name})\n"
    if force_log is not None and force_log.is_file() and force_log.stat().st_size > 0:
        log = read_force_log(force_log)
        if len(log["t_s"]) > 1:
            fl_png = plot_force_log(log, out_dir)
            extra += f"\n![board force against the full-mesh reference]({fl_png.name})\n"
            table = ["", "Force steps at events (largest |F| change over the 3 aligned samples from the event on, "
                     "relative to |F| just before; events with |F| < 0.05 N before left out):", "",
                     "| event | count | board p50 | board max | reference p50 | reference max |",
                     "| --- | --- | --- | --- | --- | --- |"]
            for kind, v in sorted(steps_at_events(log).items()):
                table.append(f"| {kind} | {v['count']:.0f} | {v['board_p50']:.1%} | {v['board_max']:.1%} | "
                             f"{v['ref_p50']:.1%} | {v['ref_max']:.1%} |")
                figures[f"step_{kind}_board_max"] = v["board_max"]
                figures[f"step_{kind}_ref_max"] = v["ref_max"]
            extra += "\n".join(table) + "\n"
    lines = ["| figure | value |", "| --- | --- |"] + [f"| {k} | {v:.6g} |" for k, v in figures.items()]
    (out_dir / "summary.md").write_text(f"# Recording {recording.name}\n\n" + "\n".join(lines) + extra,
                                        encoding="utf-8")
    return figures


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.dds.report", description=__doc__)
    ap.add_argument("recording", type=Path)
    ap.add_argument("--out", type=Path, default=Path("build/report"))
    ap.add_argument("--force-log", type=Path, default=None, help="the host's --force-log CSV")
    ap.add_argument("--device-log", type=Path, default=None,
                    help="the device emulator's --log CSV (the force along the cutting stroke)")
    ap.add_argument("--cut-threshold", type=cliargs.number(0, 1e3, lo_open=True, unit="N"), default=None,
                    help="the cutting threshold the host applied (N), drawn in cut_force.png")
    args = ap.parse_args(argv)
    try:
        figures = summarise(args.recording, args.out, args.force_log, args.device_log, args.cut_threshold)
    except (RecordingError, OSError) as exc:
        print(f"report: {exc}", file=sys.stderr)
        return 2
    for k, v in figures.items():
        print(f"{k:22s} {v:.6g}")
    print(f"wrote {args.out / 'force_deformation.png'} and {args.out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
