"""python -m hapticsim.fidelity: the fidelity benchmark (Markdown + PNG report).

For every case (trajectory, material) and technique it runs the host and the device over the virtual bus in
real time, computes the truth at every recorded tick, and prints per run: the force error against the truth
(rms and max, % of the run's peak), the excess force step at patch swaps and face changes, the energy the
rendered force puts into the hand over the closed path, the host's held-node reference against the truth (the
part of the error the board's patch, ring and bus add is board - reference), the latency and the device's missed
ticks. Targets (what the table's verdict checks): rms <= 2 %, max <= 5 %, steps <= 1 % of the peak beyond the
truth's, no net energy into the hand, tool sample to ring update p99 <= 3 ms, missed ticks <= 1 %.
"""
from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from hapticsim import cliargs
from hapticsim.demo.orchestrator import find_host_binary
from hapticsim.vbus.server_process import repo_root

from .cases import CASES, TECHNIQUES, Case, scene_variant
from .metrics import Fidelity, fidelity
from .runner import Recording, RunError, run_case
from .truth import TruthError, truth_forces

TARGETS = {"rms": 2.0, "max": 5.0, "step": 1.0, "latency_p99_ms": 3.0, "missed_pct": 1.0}


def contact_point(scene: Path, kind: str) -> str:
    host = find_host_binary()
    assert host is not None
    r = subprocess.run([str(host), "--scene", str(scene), "--suggest-contact", "--contact-kind", kind],
                       capture_output=True, text=True, timeout=60, check=True)
    return r.stdout.strip()


def reference_split(rec: Recording, truth: np.ndarray, keep: np.ndarray, peak: float) -> tuple[float, float]:
    """rms of (host reference - truth) and (board - host reference) over the samples compared, % of the peak."""
    if peak <= 0 or not keep.any():
        return math.nan, math.nan
    tr = truth[keep]
    board = rec.host_reference[keep, 1:4]
    ref = rec.host_reference[keep, 4:7]
    a = np.linalg.norm(ref - tr, axis=1)
    b = np.linalg.norm(board - ref, axis=1)
    return 100.0 * float(np.sqrt(np.mean(a * a))) / peak, 100.0 * float(np.sqrt(np.mean(b * b))) / peak


def verdict(f: Fidelity, s: dict[str, float], missed: float) -> str:
    bad = []
    if f.rms_pct > TARGETS["rms"]:
        bad.append("rms")
    if f.max_pct > TARGETS["max"]:
        bad.append("max")
    if max(f.swap_step_pct, f.face_step_pct) > TARGETS["step"]:
        bad.append("step")
    if f.energy_board_j > 1e-6:
        bad.append("energy")
    if s.get("latency_p99_ms", 0.0) > TARGETS["latency_p99_ms"]:
        bad.append("latency")
    if missed > TARGETS["missed_pct"]:
        bad.append("missed")
    return "met" if not bad else "not met: " + ",".join(bad)


def plot(out: Path, name: str, rec: Recording, truth: np.ndarray, keep: np.ndarray) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    t = rec.t[keep]
    ax[0].plot(t, np.linalg.norm(truth[keep], axis=1), label="|F| truth (full mesh, converged)", lw=1.6)
    ax[0].plot(t, np.linalg.norm(rec.force[keep], axis=1), label="|F| board (rendered)", lw=1.0)
    ax[0].set_ylabel("N")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[0].set_title(name, fontsize=10)
    ax[1].plot(t, np.linalg.norm(rec.force[keep] - truth[keep], axis=1), color="C3", lw=1.0)
    for k in np.nonzero(np.diff(rec.patch_id[keep]) != 0)[0]:
        ax[1].axvline(t[k + 1], color="0.6", lw=0.6, ls="--")
    ax[1].set_ylabel("|F_board - F_truth| (N)")
    ax[1].set_xlabel("host time (s); dashed: patch swaps")
    fig.tight_layout()
    p = out / (name.replace(" ", "_").replace("/", "_") + ".png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def run_one(case: Case, technique: str, device: str, out: Path, host_args: tuple[str, ...] = ()) -> dict[str, object]:
    work = out / "runs" / f"{case.name.replace(' ', '_')}_{technique}_{device}"
    scene = scene_variant(case, technique, work / "scene")
    rec = run_case(scene, case.scenario, contact_point(scene, case.contact_kind), case.seconds, work, device,
                   host_args)
    keep = np.ones(len(rec.t), dtype=bool)
    if rec.first_cut_row is not None:
        keep[rec.first_cut_row:] = False
    t0 = time.monotonic()
    truth, truth_contact = truth_forces(scene, technique, rec.t[keep], rec.points[keep], work=work)
    truth_s = time.monotonic() - t0
    full_truth = np.zeros_like(rec.force)
    full_truth[keep] = truth
    tc = np.zeros(len(rec.t), dtype=bool)
    tc[keep] = truth_contact
    f = fidelity(rec.force[keep], truth, rec.contact[keep], truth_contact, rec.points[keep], rec.patch_id[keep],
                 rec.face[keep])
    ref_truth, board_ref = reference_split(rec, full_truth, keep, f.peak_n)
    png = plot(out, f"{case.name} - {technique} - {device}", rec, full_truth, keep)
    return {"case": case, "technique": technique, "device": device, "fid": f, "rec": rec, "png": png,
            "ref_truth": ref_truth, "board_ref": board_ref, "truth_s": truth_s}


def fmt(x: float, nd: int = 2) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def table(rows: list[dict[str, object]]) -> list[str]:
    head = ("| case | technique | device | samples | peak N | rms % | max % | magnitude rms % | swaps | swap step % "
            "| face changes | face step % | energy into hand mJ (truth) | ref-truth rms % | board-ref rms % "
            "| latency p50/p99 ms | missed ticks % | verdict |")
    lines = [head, "|" + "|".join(["---"] * (head.count("|") - 1)) + "|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['case'].name} | {r['technique']} | {r['device']} | " + " | ".join(["-"] * 14) +
                         f" | {r['error']} |")
            continue
        f: Fidelity = r["fid"]  # type: ignore[assignment]
        rec: Recording = r["rec"]  # type: ignore[assignment]
        s = rec.summary
        lines.append(
            f"| {r['case'].name} | {r['technique']} | {r['device']} | {f.samples} | {f.peak_n:.4f} | "
            f"{f.rms_pct:.2f} | {f.max_pct:.2f} | {f.magnitude_rms_pct:.2f} | {f.swaps} | {f.swap_step_pct:.2f} | "
            f"{f.face_changes} | {f.face_step_pct:.2f} | {1e3 * f.energy_board_j:+.4f} ({1e3 * f.energy_truth_j:+.4f}) | "
            f"{fmt(r['ref_truth'])} | {fmt(r['board_ref'])} | "
            f"{s.get('latency_p50_ms', 0):.2f}/{s.get('latency_p99_ms', 0):.2f} | {fmt(rec.missed_ticks_pct)} | "
            f"{verdict(f, s, rec.missed_ticks_pct)} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.fidelity", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the CI subset (press and slow slide)")
    ap.add_argument("--cases", default=None, help="comma-separated case names (default: all, or the quick ones)")
    ap.add_argument("--techniques", default=",".join(TECHNIQUES), help="comma-separated (default all three)")
    ap.add_argument("--devices", default="emulator", help="comma-separated devices (default emulator)")
    ap.add_argument("--out", type=Path, default=repo_root() / "build" / "fidelity", help="report folder")
    ap.add_argument("--host-args", default="", help="extra host options, space-separated (e.g. '--ring-rate 1000')")
    a = ap.parse_args(argv)
    techniques = [t for t in a.techniques.split(",") if t]
    for t in techniques:
        if t not in TECHNIQUES:
            print(f"--techniques {t}: expected one of {', '.join(TECHNIQUES)}", file=sys.stderr)
            return 2
    names = {c.name for c in CASES}
    chosen = [c for c in CASES if (c.quick or not a.quick)]
    if a.cases:
        want = [n.strip() for n in a.cases.split(",") if n.strip()]
        for n in want:
            if n not in names:
                print(f"--cases {n!r}: expected one of {', '.join(sorted(names))}", file=sys.stderr)
                return 2
        chosen = [c for c in CASES if c.name in want]
    if find_host_binary() is None:
        print("hapticsim.fidelity: the hapticsim host is not built", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, object]] = []
    total = len(chosen) * len(techniques) * len(a.devices.split(","))
    k = 0
    for case in chosen:
        for technique in techniques:
            for device in [d for d in a.devices.split(",") if d]:
                k += 1
                print(f"[{k}/{total}] {case.name} / {technique} / {device} ...", flush=True)
                try:
                    r = run_one(case, technique, device, a.out, tuple(a.host_args.split()))
                    f: Fidelity = r["fid"]  # type: ignore[assignment]
                    print(f"    rms {f.rms_pct:.2f} % max {f.max_pct:.2f} % of peak {f.peak_n:.4f} N, "
                          f"truth {r['truth_s']:.1f} s", flush=True)
                except (RunError, TruthError, subprocess.SubprocessError, ValueError) as e:
                    r = {"case": case, "technique": technique, "device": device, "error": str(e)[:200]}
                    print(f"    failed: {e}", flush=True)
                rows.append(r)
    cmd = " ".join(["python -m hapticsim.fidelity", *(argv if argv is not None else sys.argv[1:])])
    lines = ["# Fidelity: the force at the hand against the full-mesh truth", "",
             f"`{cmd}`; errors in % of each run's peak "
             "truth force; steps beyond the truth's own step; energy: sum F . dx over the closed path (> 0: the "
             "rendering gave the hand energy).", "", *table(rows), ""]
    for c in chosen:
        if c.note:
            lines.append(f"- {c.name}: {c.note}")
    lines.append("")
    lines += [f"![{r['case'].name} {r['technique']}]({Path(str(r['png'])).name})" for r in rows if "png" in r]
    (a.out / "fidelity.md").write_text("\n".join(lines) + "\n")
    print("\n".join(table(rows)))
    print(f"report: {a.out / 'fidelity.md'}")
    return 0 if all("error" not in r for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
