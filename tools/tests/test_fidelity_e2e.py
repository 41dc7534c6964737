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
