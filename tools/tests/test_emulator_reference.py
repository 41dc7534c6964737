"""The emulator against the host's C++ full-mesh reference (host/contact `hapticsim-contact-reference`).

The reference solves the whole mesh to static equilibrium with the sticky node on the tool at every
sample. On a mesh small enough to be the emulator's whole patch, the emulator's numpy loop converges to
the same equilibrium while the tool holds still, so the two forces must agree there; while the tool
moves they need not (the emulator is a dynamic loop, the reference quasi-static). Skipped with the reason
when the program is not built.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hapticsim.emulator.patch import grid_patch
from hapticsim.emulator.patch_loop import LoopConfig, PatchLoop, Technique
from hapticsim.emulator.reference import find_reference, mesh_json, reference_forces, trajectory_csv

UP = np.array([0.0, 0.0, 1.0])
# Stated tolerance in the hold: 0.5 % of the force + 0.1 mN (the emulator's integrator converges over the
# hold to its own tolerance; the reference's Newton to 1e-12).
REL, ABS = 5e-3, 1e-4


@pytest.fixture(scope="module")
def exe() -> Path:
    path, why = find_reference()
    if path is None:
        pytest.skip(why)
    return path


def test_inputs_carry_every_array_and_the_trajectory_header() -> None:
    p = grid_patch(rows=4, cols=4)
    d = json.loads(mesh_json(p))
    for key in ("positions", "homes", "masses", "home_ks", "home_kd", "springs", "spring_ks", "spring_kd",
                "spring_rest", "faces", "ring"):
        assert key in d, key
    assert len(d["positions"]) == p.node_count and len(d["springs"]) == len(p.springs)
    assert d["ring"] == [bool(r) for r in p.ring]
    text = trajectory_csv(np.array([0.001, 0.002]), np.zeros((2, 3)), np.tile(UP, (2, 1)))
    lines = text.splitlines()
    assert lines[0] == "t,x,y,z,ax,ay,az" and len(lines) == 3 and "np." not in text


def test_bad_trajectory_gets_a_clear_error(exe: Path) -> None:
    p = grid_patch(rows=4, cols=4)
    with pytest.raises(RuntimeError, match="exited"):
        # Time must increase strictly: the program names the line.
        reference_forces(exe, p, Technique.STICKY_NODE, np.array([0.002, 0.001]), np.zeros((2, 3)),
                         np.tile(UP, (2, 1)))


@pytest.mark.parametrize("depth", [0.002, 0.004])
def test_full_mesh_hold_agrees_with_the_host_reference(exe: Path, depth: float) -> None:
    p = grid_patch(rows=7, cols=7)
    c = p.homes[p.faces[p.contact_face]].mean(axis=0) + np.array([0.0015, 0.001, 0.0])
    ticks = 1200
    pts = np.array([c + 0.001 * UP - min(1.0, k / 300) * (0.001 + depth) * UP for k in range(ticks)])
    loop = PatchLoop(p.copy(), LoopConfig(iterations=20, capacity=(128, 512, 256)))
    ours = np.array([loop.tick(q, UP).normal_force for q in pts])
    sample = np.array([99, 199, 299, 599, 1049, 1199])  # approach, press and the hold; compared in the hold
    ref = reference_forces(exe, p, Technique.STICKY_NODE, (sample + 1) * 1e-3, pts[sample],
                           np.tile(UP, (len(sample), 1)))
    assert ref.shape == (len(sample), 10)
    assert np.allclose(ref[:, 6], np.einsum("ij,ij->i", ref[:, 1:4], ref[:, 7:10]))  # fn = F . n
    assert np.allclose(ref[:, 0], (sample + 1) * 1e-3)
    hold = sample >= 1000
    assert np.all(ref[hold, 4] == 1.0)
    f_ref = ref[hold, 3]                          # flat grid: the outward normal is +z
    assert f_ref.min() > 0.005
    diff = np.abs(ours[sample[hold]] - f_ref).max()
    assert diff <= REL * f_ref.max() + ABS, f"hold: emulator {ours[sample[hold]]} N, reference {f_ref} N"


def test_the_optimised_build_is_preferred_to_a_newer_sanitizer_build(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import os
    import time

    from hapticsim.emulator import reference
    monkeypatch.delenv("HAPTICSIM_CONTACT_REFERENCE", raising=False)
    monkeypatch.setattr(reference, "repo_root", lambda: tmp_path)
    made = []
    for d in ("host", "host-debug"):
        p = tmp_path / "build" / d / "host" / "contact" / reference.NAME
        p.parent.mkdir(parents=True)
        p.write_text("")
        made.append(p)
    t = time.time()
    os.utime(made[0], (t - 100, t - 100))  # the sanitizer build is the newer one
    assert find_reference()[0] == made[0]
    made[0].unlink()
    assert find_reference()[0] == made[1]
