"""The truth of a run: the converged whole-mesh force at every sampled tool point (library call and CLI).

``truth_forces`` writes the tool samples as a trajectory CSV (``t,x,y,z,ax,ay,az``) and runs host/contact's
``hapticsim-contact-reference`` on the scene with the technique: per sample, method 600 iterated to convergence
on the region patch and the whole mesh's static equilibrium with the constrained (and pinned) nodes held,
repeated until the force settles (relative 1e-8; Newton relative residual 1e-12). The technique's state
carries over from sample to sample, so the samples must follow the tool in small steps, as recorded ticks do.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hapticsim import cliargs
from hapticsim.emulator.reference import find_reference

FloatArray = npt.NDArray[np.float64]


class TruthError(RuntimeError):
    pass


def find_reference_binary() -> Path | None:
    """hapticsim-contact-reference, where the emulator's cross-check finds it ($HAPTICSIM_CONTACT_REFERENCE or the
    presets' build folders)."""
    return find_reference()[0]


def truth_forces(scene: Path, technique: str, t: FloatArray, points: FloatArray, axes: FloatArray | None = None,
                 work: Path | None = None, obj: str | None = None,
                 rendering: str = "normal") -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Forces (N, one row per sample) and in-contact flags of the truth at the tool points (m, workspace frame),
    rendered as a board renders them: "normal", the component along the contact face's outward normal times
    that normal ([0095], block 655), or "vector", the whole net spring force; plus the scene's friction on the
    sliding tool in both.

    Raises TruthError naming the binary, the scene and the reference's message when it cannot run."""
    exe = find_reference_binary()
    if exe is None:
        raise TruthError(find_reference()[1])
    n = len(t)
    if axes is None:
        axes = np.tile(np.array([0.0, 0.0, 1.0]), (n, 1))
    work = work or Path(os.environ.get("TMPDIR", "/tmp"))
    work.mkdir(parents=True, exist_ok=True)
    traj, out = work / "truth_trajectory.csv", work / "truth_forces.csv"
    # Strictly increasing time, as the reference requires (ticks are).
    rows = np.column_stack([t, points, axes])
    np.savetxt(traj, rows, delimiter=",", header="t,x,y,z,ax,ay,az", comments="", fmt="%.9g")
    if rendering not in ("normal", "vector"):
        raise ValueError(f"rendering {rendering!r}: expected normal or vector")
    cmd = [str(exe), "--scene", str(scene), "--trajectory", str(traj), "--technique", technique,
           "--rendering", rendering, "--out", str(out)]
    if obj:
        cmd += ["--object", obj]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if r.returncode != 0:
        raise TruthError(f"{exe.name} on {scene}: {r.stderr.strip()[-400:]}")
    data = np.atleast_1d(np.genfromtxt(out, delimiter=",", names=True))
    f = np.column_stack([data["fx"], data["fy"], data["fz"]]).astype(np.float64)
    return f, data["in_contact"].astype(bool)


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.fidelity.truth",
                        description="The converged whole-mesh force along a recorded run (the emulator's "
                                    "CSV log: its measured tool point per tick).")
    ap.add_argument("log", type=Path, help="the device's CSV log (columns t, meas_x, meas_y, meas_z)")
    ap.add_argument("--scene", type=Path, required=True, help="the scene the run used")
    ap.add_argument("--technique", required=True, choices=("sticky_node", "shrink_face", "push_face"))
    ap.add_argument("--every", type=cliargs.number(1, 1e9, integer=True), default=1,
                    help="use every N-th tick (default 1)")
    ap.add_argument("--rendering", choices=("normal", "vector"), default="normal",
                    help="the normal component along the contact face's normal ([0095], default) or the whole force")
    ap.add_argument("--out", type=Path, required=True, help="CSV: t, truth fx, fy, fz, in_contact")
    a = ap.parse_args(argv)
    if a.every < 1:
        print(f"--every {a.every}: expected an integer >= 1", file=sys.stderr)
        return 2
    try:
        log = np.genfromtxt(a.log, delimiter=",", names=True)[:: a.every]
        t = log["t"].astype(np.float64)
        p = np.column_stack([log["meas_x"], log["meas_y"], log["meas_z"]]).astype(np.float64)
    except (OSError, ValueError) as e:
        print(f"{a.log}: {e}", file=sys.stderr)
        return 2
    try:
        f, c = truth_forces(a.scene, a.technique, t, p, work=a.out.parent, rendering=a.rendering)
    except TruthError as e:
        print(str(e), file=sys.stderr)
        return 1
    np.savetxt(a.out, np.column_stack([t, f, c]), delimiter=",", header="t,fx,fy,fz,in_contact", comments="",
               fmt="%.9g")
    return 0


if __name__ == "__main__":
    sys.exit(main())
