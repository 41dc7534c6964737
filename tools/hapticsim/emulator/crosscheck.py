"""Replay files for cross-checking the emulator's numpy patch loop against the C++ firmware core.

Both implementations get the same patch and tool trajectory and must agree on the rendered haptic force
vector (block 655: the normal component along the outward normal, or the whole net spring force, [0095])
within the tolerance the test states. The C++ side is a small replay program: $HAPTICSIM_CORE_REPLAY if set,
else replay/core_replay.cpp compiled on the fly against firmware/core (`build_replay`). It reads this
text format on stdin and prints one line per tick:

    nodes N                         then N lines: x y z hx hy hz mass home_ks home_kd ring(0|1)
    springs M                       then M lines: a b ks kd rest
    faces F                         then F lines: a b c            (counter-clockwise seen from outside)
    contact_face K
    technique T                     0 sticky node, 1 shrink face, 2 push face
    combine C                       0 mean (1/3), 2 barycentric b_i / sum b_j^2
    iterations I                    propagation passes per tick ([0130] first bullet)
    push_on_current P               1: push face chooses its face on the current positions, 0: on home
    rendering R                     0 the normal component along the outward normal, 1 the whole vector
    dt S                            tick period (s)
    ticks T                         then T lines: px py pz ax ay az
  output, per tick:                 fx fy fz fn in_contact face    (f: the rendered force on the tool)

SI units, whitespace separated, '#' starts a comment line. Positions are in the patch frame.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .patch import Patch
from .patch_loop import LoopConfig, PatchLoop

SOURCE = Path(__file__).resolve().parent / "replay" / "core_replay.cpp"


def repo_root() -> Path:
    return Path(__file__).resolve().parents[3]


def build_replay(out_dir: Path) -> tuple[Path | None, str]:
    """($HAPTICSIM_CORE_REPLAY or a freshly compiled replay program, "") or (None, why not)."""
    env = os.environ.get("HAPTICSIM_CORE_REPLAY")
    if env:
        return (Path(env), "") if Path(env).is_file() else (None, f"$HAPTICSIM_CORE_REPLAY={env} does not exist")
    cxx = os.environ.get("CXX") or shutil.which("g++") or shutil.which("clang++")
    if cxx is None:
        return None, "no C++ compiler (g++ or clang++) to build the replay program"
    core = repo_root() / "firmware" / "core" / "contact_technique.hpp"
    if not core.is_file():
        return None, f"{core} does not exist yet"
    exe = out_dir / "core_replay"
    r = subprocess.run([cxx, "-std=c++20", "-O2", "-I", str(repo_root() / "firmware"), str(SOURCE), "-o", str(exe)],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        return None, "the replay program does not compile against firmware/core: " + r.stderr[-800:]
    return exe, ""


def write_replay(patch: Patch, cfg: LoopConfig, points: npt.NDArray[np.float64], axes: npt.NDArray[np.float64]) -> str:
    def num(*vals: object) -> str:
        return " ".join(repr(float(v)) for v in vals)  # type: ignore[arg-type]

    out = [f"nodes {patch.node_count}"]
    for i in range(patch.node_count):
        out.append(f"{num(*patch.positions[i], *patch.homes[i], patch.masses[i], patch.home_ks[i], patch.home_kd[i])} "
                   f"{int(patch.ring[i])}")
    out.append(f"springs {len(patch.springs)}")
    for k, (a, b) in enumerate(patch.springs):
        out.append(f"{int(a)} {int(b)} {num(patch.spring_ks[k], patch.spring_kd[k], patch.spring_rest[k])}")
    out.append(f"faces {len(patch.faces)}")
    out += [f"{int(a)} {int(b)} {int(c)}" for a, b, c in patch.faces]
    out += [f"contact_face {patch.contact_face}", f"technique {int(cfg.technique)}", f"combine {int(cfg.combine)}",
            f"iterations {cfg.iterations}", f"push_on_current {int(cfg.push_on_current)}",
            f"rendering {int(cfg.rendering)}", f"dt {float(cfg.dt)!r}",
            f"ticks {len(points)}"]
    out += [num(*p, *a) for p, a in zip(points, axes)]
    return "\n".join(out) + "\n"


def run_numpy(patch: Patch, cfg: LoopConfig, points: npt.NDArray[np.float64],
              axes: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The emulator's side: rows of fx fy fz fn in_contact face, like the replay program prints."""
    loop = PatchLoop(patch.copy(), cfg)
    rows = []
    for p, a in zip(points, axes):
        o = loop.tick(p, a)
        rows.append([*o.force, o.normal_force, float(o.in_contact), float(o.face)])
    return np.array(rows)


def parse_output(text: str) -> npt.NDArray[np.float64]:
    return np.array([[float(v) for v in line.split()] for line in text.splitlines() if line.strip()
                     and not line.startswith("#")])
