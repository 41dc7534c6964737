"""The host's C++ full-mesh reference force (host/contact `hapticsim-contact-reference`) along a trajectory.

The reference holds the technique's constrained node(s) on the tool and solves the WHOLE mesh to static
equilibrium (Newton) at every sample, so it is the converged force the board's local patch approximates
(host/contact/README.md documents the program). This module writes its inputs (a JSON mesh with the
arrays of `Patch`, a trajectory CSV t,x,y,z,ax,ay,az), runs it and reads its CSV
t,fx,fy,fz,in_contact,face,fn,nx,ny,nz.

The program is found at $HAPTICSIM_CONTACT_REFERENCE, else in the build directories the project's presets
use (`find_reference`); build it with
    cmake --preset host -B build/s2emu -DHAPTICSIM_COMPONENTS="firmware;host/mesh;host/physics;host/contact"
    cmake --build build/s2emu -j2 --target hapticsim-contact-reference
"""
from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .patch import Patch
from .patch_loop import Technique

NAME = "hapticsim-contact-reference"
_TECHNIQUE = {Technique.STICKY_NODE: "sticky_node", Technique.SHRINK_FACE: "shrink_face",
              Technique.PUSH_FACE: "push_face"}


def repo_root() -> Path:
    return Path(__file__).resolve().parents[3]


def find_reference() -> tuple[Path | None, str]:
    """(the program, "") or (None, why it is not there)."""
    env = os.environ.get("HAPTICSIM_CONTACT_REFERENCE")
    if env:
        return (Path(env), "") if Path(env).is_file() else (None, f"$HAPTICSIM_CONTACT_REFERENCE={env} does not exist")
    build = repo_root() / "build"
    # The optimised build first: the sanitizer build's whole-mesh solves are tens of times slower (a demo's truth
    # line would outlast its caller's timeout); among the rest, the newest.
    found = sorted(build.glob(f"*/host/contact/{NAME}"),
                   key=lambda p: ("debug" in p.parts[-4], -p.stat().st_mtime)) if build.is_dir() else []
    if found:
        return found[0], ""
    return None, (f"{NAME} is not built (cmake --build <dir> --target {NAME} with HAPTICSIM_COMPONENTS "
                  "\"firmware;host/mesh;host/physics;host/contact\"), nor named by $HAPTICSIM_CONTACT_REFERENCE")


def mesh_json(patch: Patch) -> str:
    """The mesh as the program's --patch JSON: the Patch arrays under their own names; `ring` nodes are
    pinned (held where they are, as the board holds the level-two ring)."""
    d = {"positions": patch.positions.tolist(), "homes": patch.homes.tolist(), "masses": patch.masses.tolist(),
         "home_ks": patch.home_ks.tolist(), "home_kd": patch.home_kd.tolist(), "springs": patch.springs.tolist(),
         "spring_ks": patch.spring_ks.tolist(), "spring_kd": patch.spring_kd.tolist(),
         "spring_rest": patch.spring_rest.tolist(), "faces": patch.faces.tolist(),
         "ring": [bool(r) for r in patch.ring]}
    if patch.friction.size:
        d["friction"] = patch.friction.tolist()
    return json.dumps(d)


def trajectory_csv(t: npt.NDArray[np.float64], points: npt.NDArray[np.float64], axes: npt.NDArray[np.float64]) -> str:
    rows = ["t,x,y,z,ax,ay,az"]
    rows += [",".join(repr(float(v)) for v in (tt, *p, *a)) for tt, p, a in zip(t, points, axes)]
    return "\n".join(rows) + "\n"


def reference_forces(exe: Path, patch: Patch, technique: Technique, t: npt.NDArray[np.float64],
                     points: npt.NDArray[np.float64], axes: npt.NDArray[np.float64],
                     timeout: float = 1800.0) -> npt.NDArray[np.float64]:
    """Rows t, fx, fy, fz, in_contact, face, fn, nx, ny, nz, one per sample (fn: the force's component along the
    contact face's outward normal n). Raises RuntimeError with the program's
    message when it refuses the input."""
    with tempfile.TemporaryDirectory(prefix="hapticsim-ref-") as tmp:
        mesh, traj = Path(tmp) / "mesh.json", Path(tmp) / "trajectory.csv"
        mesh.write_text(mesh_json(patch), encoding="utf-8")
        traj.write_text(trajectory_csv(t, points, axes), encoding="utf-8")
        r = subprocess.run([str(exe), "--patch", str(mesh), "--trajectory", str(traj), "--technique",
                            _TECHNIQUE[technique]], capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"{exe.name} exited {r.returncode}: {r.stderr.strip()[-600:]}")
    lines = [ln for ln in r.stdout.splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines or not lines[0].startswith("t,"):
        raise RuntimeError(f"{exe.name}: expected a CSV header t,fx,fy,fz,in_contact,face,..., got {lines[:1]}")
    return np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
