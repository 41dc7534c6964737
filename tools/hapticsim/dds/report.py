"""Plots force and deformation over time from a recording (hapticsim.dds.recorder).

    python -m hapticsim.dds.report run.jsonl [--out DIR]

Writes DIR/force_deformation.png (force magnitude and normal component per tool, largest node displacement
per object, contact and cut events marked) and DIR/summary.md.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hapticsim.dds.record_format import RecordingError, read_records  # noqa: E402

__all__ = ["summarise", "read_records", "RecordingError", "main"]


def summarise(recording: Path, out_dir: Path) -> dict[str, float]:
    force_t: dict[int, list[float]] = defaultdict(list)
    force_mag: dict[int, list[float]] = defaultdict(list)
    force_n: dict[int, list[float]] = defaultdict(list)
    disp_t: dict[int, list[float]] = defaultdict(list)
    disp_max: dict[int, list[float]] = defaultdict(list)
    rest: dict[int, np.ndarray] = {}
    events: list[tuple[float, str]] = []
    for topic, _wall, s in read_records(recording):
        if topic == "hapticsim_force":
            f = s["force"]
            tid = int(s["tool_id"])
            force_t[tid].append(s["sim_time_ns"] * 1e-9)
            force_mag[tid].append(float(np.linalg.norm([f["x"], f["y"], f["z"]])))
            force_n[tid].append(float(s["normal"]))
        elif topic == "hapticsim_mesh_positions":
            oid = int(s["object_id"])
            pts = np.asarray(s["xyz"], dtype=float).reshape(-1, 3)
            if oid not in rest or rest[oid].shape != pts.shape:
                rest[oid] = pts
            disp_t[oid].append(s["sim_time_ns"] * 1e-9)
            disp_max[oid].append(float(np.linalg.norm(pts - rest[oid], axis=1).max()))
        elif topic in ("hapticsim_contact_event", "hapticsim_cut_event"):
            events.append((s["sim_time_ns"] * 1e-9, str(s["kind"])))
    out_dir.mkdir(parents=True, exist_ok=True)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for tid in sorted(force_t):
        a1.plot(force_t[tid], force_mag[tid], label=f"tool {tid} |F|")
        a1.plot(force_t[tid], force_n[tid], "--", label=f"tool {tid} normal")
    a1.set_ylabel("force (N)")
    a1.legend(fontsize=8)
    for oid in sorted(disp_t):
        a2.plot(disp_t[oid], np.asarray(disp_max[oid]) * 1e3, label=f"object {oid}")
    a2.set_ylabel("largest displacement (mm)")
    a2.set_xlabel("simulated time (s)")
    a2.legend(fontsize=8)
    for t, kind in events:
        for a in (a1, a2):
            a.axvline(t, color="grey", lw=0.5)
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
    }
    lines = ["| figure | value |", "| --- | --- |"] + [f"| {k} | {v:.6g} |" for k, v in figures.items()]
    (out_dir / "summary.md").write_text(f"# Recording {recording.name}\n\n" + "\n".join(lines) +
                                        f"\n\n![force and deformation]({png.name})\n", encoding="utf-8")
    return figures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("recording", type=Path)
    ap.add_argument("--out", type=Path, default=Path("build/report"))
    args = ap.parse_args(argv)
    try:
        figures = summarise(args.recording, args.out)
    except (RecordingError, OSError) as exc:
        print(f"report: {exc}", file=sys.stderr)
        return 2
    for k, v in figures.items():
        print(f"{k:22s} {v:.6g}")
    print(f"wrote {args.out / 'force_deformation.png'} and {args.out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
