"""The fidelity benchmark's press on the grid, every technique, on the real host, bus and emulator: the force
the hand gets is bounded against the full-mesh truth (converged whole mesh, same technique, same tool point).

The bounds have margin for a loaded 2-core machine (the emulated device then misses ticks); a board on the wrong
technique (3x for shrink face), a reference that selects another sticky node, or a 30 % median error fail them.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from hapticsim.demo.orchestrator import find_host_binary
from hapticsim.fidelity.__main__ import run_one
from hapticsim.fidelity.cases import CASES
from hapticsim.fidelity.truth import find_reference_binary
from hapticsim.vbus.server_process import find_server_binary

pytestmark = [
    pytest.mark.skipif(find_host_binary() is None, reason="hapticsim host not built"),
    pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus not built"),
    pytest.mark.skipif(find_reference_binary() is None, reason="hapticsim-contact-reference not built"),
    pytest.mark.timeout(180),
]


@pytest.mark.parametrize("technique", ["sticky_node", "shrink_face", "push_face"])
def test_press_force_against_the_truth(tmp_path: Path, technique: str) -> None:
    case = next(c for c in CASES if c.name == "press")
    r = run_one(case, technique, "emulator", tmp_path)
    f = r["fid"]
    assert f.samples > 300, f  # type: ignore[attr-defined]
    assert f.peak_n > 0.05, f  # type: ignore[attr-defined]
    # The host's held-node reference has the truth's technique and node selection: close to it.
    assert r["ref_truth"] <= 8.0, (technique, r["ref_truth"])
    assert f.rms_pct <= 15.0, (technique, f)  # type: ignore[attr-defined]
    assert f.max_pct <= 40.0, (technique, f)  # type: ignore[attr-defined]
    # A press and release returns no more energy to the hand than the hand put in.
    assert f.energy_board_j <= 1e-6, f  # type: ignore[attr-defined]
    assert Path(str(r["png"])).is_file()


# Slides on the firmware built for the host (the boards' code): bounds with margin over what the benchmark
# prints, tight enough that a truth or a reference without the scene's friction, or a board dragging the face
# after the tool or saturating on a ring edge, fails.
SLIDE_BOUNDS = {  # technique: (case, rms %, max %)
    "sticky_node": ("slow slide", 12.0, 150.0),
    "shrink_face": ("slow slide", 25.0, 150.0),
    "push_face": ("slow slide", 10.0, 60.0),
}


@pytest.mark.parametrize("technique", sorted(SLIDE_BOUNDS))
def test_slow_slide_on_the_native_board_against_the_truth(tmp_path: Path, technique: str) -> None:
    name, rms, most = SLIDE_BOUNDS[technique]
    case = next(c for c in CASES if c.name == name)
    r = run_one(case, technique, "native", tmp_path)
    f = r["fid"]
    assert f.samples > 500, f  # type: ignore[attr-defined]
    assert f.rms_pct <= rms, (technique, f)  # type: ignore[attr-defined]
    assert f.max_pct <= most, (technique, f)  # type: ignore[attr-defined]


def test_fast_slide_push_face_never_saturates(tmp_path: Path) -> None:
    case = next(c for c in CASES if c.name == "fast slide")
    r = run_one(case, "push_face", "native", tmp_path)
    f = r["fid"]
    # Fast slides vary from run to run (the hand-offs lag the tool), so the bounds are loose; a face dragged after
    # the tool or a free node pushed alone near the ring edge saturates the actuators, many times beyond them.
    assert f.rms_pct <= 60.0, f  # type: ignore[attr-defined]
    assert f.max_pct <= 1000.0, f  # type: ignore[attr-defined]
    assert float(abs(r["rec"].force).max()) < 4.0  # type: ignore[attr-defined]
