"""The compiled kernels (``spap.planners.kernels``) at the edges of their contracts: a clearance exactly
at the threshold counts as a conflict, and a revealed plan clear of S keeps its reward."""

from __future__ import annotations

import numpy as np

from spap.planners.kernels import gap_profile, reward_after_reveal

STEP_S, V_MAX_MPS = 0.1, 30.0  # [s], [m/s]


def test_a_clearance_exactly_at_the_threshold_is_a_conflict_step() -> None:
    """S 5, 10 and 20 m ahead of an ego standing still, threshold 10 m: step 2's clearance is exactly the
    threshold, so it is the last conflicting step (step 3's is clear)."""
    positions = np.zeros((3, 1, 1))
    s_ahead = np.array([5.0, 10.0, 20.0])
    window_min, _, _, last_bad_a, last_bad_b = gap_profile(
        positions, s_ahead, s_ahead, 10.0, 1, 3, 3, 1
    )
    assert last_bad_a[0, 0] == 2 and last_bad_b[0, 0] == 1  # rows_b = 1: only step 1 is looked at
    assert window_min[0, 0] == 5.0


def _reveal(s_ahead_m: float) -> float:
    """Q [m/s summed] of holding 25 m/s until S is revealed at step 2, then the best follow-up, with S
    ``s_ahead_m`` ahead at every step and in the ego's lane throughout (conflict_stop past the horizon)."""
    steps = 5
    followups = np.array([0.0, 1.0])  # [m/s^2] the grid's follow-ups, one plan each (F = 2)
    speeds = np.full((steps, 1, 2), 25.0)  # entry [0, 0]: the plan that holds 25 m/s (f = 0)
    positions = np.repeat((STEP_S * 25.0 * np.arange(1, steps + 1)).reshape(steps, 1, 1), 2, axis=2)
    table = reward_after_reveal(
        speeds, positions, followups, np.full(steps, s_ahead_m), STEP_S, V_MAX_MPS, 10.0, steps,
        np.array([2]), steps + 1,
    )  # fmt: skip
    return float(table[0, 0, 0])


def test_a_plan_clear_of_s_after_the_reveal_takes_the_best_follow_up() -> None:
    """S far ahead: from step 2 on the ego accelerates (the largest follow-up, 1 m/s^2): 2 x 25 m/s, then
    25.1, 25.2, 25.3. S within the threshold at the reveal: no follow-up is clear."""
    assert abs(_reveal(1e3) - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9
    assert _reveal(5.0) == -np.inf
