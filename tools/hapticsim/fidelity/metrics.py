"""Fidelity figures of one run: the board's rendered force against the truth at the same ticks.

All errors are vectors (the force on the hand) in % of the run's peak truth force:
  * rms and max over the ticks where the board or the truth is in contact;
  * the step at each patch swap (download, hand-off) and each face change: the board's force change over that
    tick beyond the truth's own change there;
  * the energy the rendered force puts into the hand, W = sum F . dx over the run's closed path (J): a passive
    rendering gives W <= 0 (what the hand pushes in, at most, comes back), the truth's own W beside it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass
class Fidelity:
    samples: int = 0
    peak_n: float = 0.0
    rms_pct: float = 0.0
    max_pct: float = 0.0
    magnitude_rms_pct: float = 0.0
    swaps: int = 0
    swap_step_pct: float = 0.0     # largest excess step at a patch swap
    face_changes: int = 0
    face_step_pct: float = 0.0     # largest excess step at a face change
    energy_board_j: float = 0.0
    energy_truth_j: float = 0.0
    notes: list[str] = field(default_factory=list)


def fidelity(board: FloatArray, truth: FloatArray, board_contact: npt.NDArray[np.bool_],
             truth_contact: npt.NDArray[np.bool_], points: FloatArray, patch_id: npt.NDArray[np.int64],
             face: npt.NDArray[np.int64]) -> Fidelity:
    """`board`, `truth`: forces on the hand (N, one row per tick); `points`: the tool point per tick (m)."""
    r = Fidelity()
    live = board_contact | truth_contact
    r.samples = int(live.sum())
    if r.samples == 0:
        r.notes.append("no contact")
        return r
    tn = np.linalg.norm(truth, axis=1)
    r.peak_n = float(tn[live].max())
    if r.peak_n <= 0.0:
        r.notes.append("zero truth force")
        return r
    err = np.linalg.norm(board - truth, axis=1)[live]
    r.rms_pct = 100.0 * float(np.sqrt(np.mean(err * err))) / r.peak_n
    r.max_pct = 100.0 * float(err.max()) / r.peak_n
    # The magnitudes alone: what the force bar of [0027] shows.
    mag = (np.linalg.norm(board, axis=1) - tn)[live]
    r.magnitude_rms_pct = 100.0 * float(np.sqrt(np.mean(mag * mag))) / r.peak_n

    def steps(changed: npt.NDArray[np.bool_]) -> tuple[int, float]:
        idx = np.nonzero(changed)[0]
        idx = idx[(idx > 0) & live[idx] & live[idx - 1]]
        if idx.size == 0:
            return 0, 0.0
        db = np.linalg.norm(board[idx] - board[idx - 1], axis=1)
        dt = np.linalg.norm(truth[idx] - truth[idx - 1], axis=1)
        return int(idx.size), 100.0 * float(np.max(np.maximum(db - dt, 0.0))) / r.peak_n

    swap = np.zeros(len(patch_id), dtype=bool)
    swap[1:] = (patch_id[1:] != patch_id[:-1]) & (patch_id[:-1] > 0)
    r.swaps, r.swap_step_pct = steps(swap)
    fc = np.zeros(len(face), dtype=bool)
    fc[1:] = (face[1:] != face[:-1]) & (face[1:] >= 0) & (face[:-1] >= 0)
    r.face_changes, r.face_step_pct = steps(fc & ~swap)
    dx = np.diff(points, axis=0)
    r.energy_board_j = float(np.sum(np.einsum("ij,ij->i", board[1:], dx)))
    r.energy_truth_j = float(np.sum(np.einsum("ij,ij->i", truth[1:], dx)))
    return r
