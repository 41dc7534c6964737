"""The main command's figure against the truth: the run's recorded force reports (the host's force log) compared
with the converged whole-mesh truth at the same tool points, up to the first cut (a topology change the truth does
not follow)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .metrics import fidelity
from .truth import TruthError, truth_forces


MAX_SAMPLES = 250  # the truth is a whole-mesh solve per sample: the summary compares every k-th report


def truth_summary(scene: Path, force_log: Path, technique: str, work: Path) -> str:
    """One line for the run's summary, or why there is none. At most MAX_SAMPLES reports, evenly spread, are compared
    (the fidelity benchmark compares every one)."""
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
    step = max(1, -(-end // MAX_SAMPLES))
    rows = np.arange(0, end, step)
    t = fl["t_s"][rows].astype(np.float64)
    p = np.column_stack([fl["tool_x"], fl["tool_y"], fl["tool_z"]])[rows].astype(np.float64)
    board = np.column_stack([fl["board_fx"], fl["board_fy"], fl["board_fz"]])[rows].astype(np.float64)
    try:
        truth, contact = truth_forces(scene, technique, t, p, work=work)
    except TruthError as e:
        return f"force against the truth: not computed: {e}"
    f = fidelity(board, truth, np.ones(len(rows), dtype=bool), contact, p, fl["patch_id"][rows].astype(np.int64),
                 fl["face"][rows].astype(np.int64))
    where = f"{len(rows)} samples" + (f", every {step}th report" if step > 1 else "") + \
        (f" before the first cut (of {n})" if cut.size else "")
    return (f"force against the truth (whole mesh converged, same technique and tool point, normal rendering [0095]; "
            f"{where}): rms {f.rms_pct:.1f} %, max {f.max_pct:.1f} % of the peak {f.peak_n:.4f} N; step at "
            f"{f.swaps} patch swaps max {f.swap_step_pct:.1f} %, at {f.face_changes} face changes max "
            f"{f.face_step_pct:.1f} % beyond the truth's; energy into the hand {1e3 * f.energy_board_j:+.3f} mJ "
            f"(truth {1e3 * f.energy_truth_j:+.3f} mJ)")
