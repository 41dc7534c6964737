"""The main command's figure against the truth: the run's recorded force reports (the host's force log) compared
with the converged whole-mesh truth at the same tool points, up to the first cut (a topology change the truth does
not follow)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .metrics import fidelity
from .truth import TruthError, truth_forces


def truth_summary(scene: Path, force_log: Path, technique: str, work: Path) -> str:
    """One line for the run's summary, or why there is none."""
    if not technique:
        return "force against the truth: no tool, nothing to compare"
    if not force_log.is_file() or force_log.stat().st_size == 0:
        return "force against the truth: no force log"
    fl = np.atleast_1d(np.genfromtxt(force_log, delimiter=",", names=True, dtype=None, encoding="utf-8"))
    if fl.size < 3 or "tool_x" not in (fl.dtype.names or ()):
        return f"force against the truth: {fl.size} samples, too few to compare"
    n = len(fl)
    cut = np.nonzero(fl["event"] == "cut")[0]
    end = int(cut[0]) if cut.size else n
    if end < 3:
        return "force against the truth: the first cut came before any sample to compare"
    t = fl["t_s"][:end].astype(np.float64)
    p = np.column_stack([fl["tool_x"], fl["tool_y"], fl["tool_z"]])[:end].astype(np.float64)
    board = np.column_stack([fl["board_fx"], fl["board_fy"], fl["board_fz"]])[:end].astype(np.float64)
    try:
        truth, contact = truth_forces(scene, technique, t, p, work=work)
    except TruthError as e:
        return f"force against the truth: not computed: {e}"
    f = fidelity(board, truth, np.ones(end, dtype=bool), contact, p, fl["patch_id"][:end].astype(np.int64),
                 fl["face"][:end].astype(np.int64))
    where = f"{end} samples" + (f" before the first cut (of {n})" if cut.size else "")
    return (f"force against the truth (whole mesh converged, same technique and tool point, normal rendering [0095]; "
            f"{where}): rms {f.rms_pct:.1f} %, max {f.max_pct:.1f} % of the peak {f.peak_n:.4f} N; step at "
            f"{f.swaps} patch swaps max {f.swap_step_pct:.1f} %, at {f.face_changes} face changes max "
            f"{f.face_step_pct:.1f} % beyond the truth's; energy into the hand {1e3 * f.energy_board_j:+.3f} mJ "
            f"(truth {1e3 * f.energy_truth_j:+.3f} mJ)")
