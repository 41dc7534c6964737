"""The fidelity figures on constructed runs whose answers are known."""
from __future__ import annotations

import numpy as np

from hapticsim.fidelity.metrics import fidelity


def run(n: int = 200) -> tuple[np.ndarray, ...]:
    z = np.concatenate([np.linspace(0.0, -0.004, n // 2), np.linspace(-0.004, 0.0, n - n // 2)])
    points = np.column_stack([np.zeros(n), np.zeros(n), z])
    truth = np.column_stack([np.zeros(n), np.zeros(n), -50.0 * z])  # a 50 N/m spring, 0.2 N peak
    contact = z < 0.0
    return points, truth, contact


def test_exact_rendering_has_no_error_and_no_energy_gain() -> None:
    points, truth, contact = run()
    ids = np.ones(len(points), dtype=np.int64)
    r = fidelity(truth.copy(), truth, contact, contact, points, ids, ids)
    assert r.peak_n > 0.19
    assert r.rms_pct == 0.0 and r.max_pct == 0.0
    assert abs(r.energy_board_j) < 1e-5 and abs(r.energy_truth_j) < 1e-5


def test_a_scaled_force_and_a_lagging_force() -> None:
    points, truth, contact = run()
    ids = np.ones(len(points), dtype=np.int64)
    r = fidelity(0.9 * truth, truth, contact, contact, points, ids, ids)
    assert abs(r.max_pct - 10.0) < 0.2
    # A force that lags the motion (what it was one sample ago on the way in, the same on the way out) renders
    # more on the way out than in: energy flows into the hand.
    lag = np.roll(truth, 8, axis=0)
    lag[:8] = 0.0
    r2 = fidelity(lag, truth, contact, contact, points, ids, ids)
    assert r2.energy_board_j > 1e-6 > r2.energy_truth_j - 1e-6


def test_a_step_at_a_patch_swap_beyond_the_truth() -> None:
    points, truth, contact = run()
    board = truth.copy()
    pid = np.ones(len(points), dtype=np.int64)
    pid[60:] = 2
    board[60:, 2] += 0.02  # a 20 mN step at the swap, 10 % of the peak
    face = np.zeros(len(points), dtype=np.int64)
    r = fidelity(board, truth, contact, contact, points, pid, face)
    assert r.swaps == 1
    assert abs(r.swap_step_pct - 10.0) < 0.5
    assert r.face_changes == 0
