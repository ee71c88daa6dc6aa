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


def _reveal(s_ahead_m: np.ndarray | float, reveal_step: int = 2, conflict_stop: int = 6) -> float:
    """Q [m/s summed] of holding 25 m/s until S is revealed at ``reveal_step``, then the best follow-up, with S
    ``s_ahead_m`` ahead (one value, or one per step) and in the ego's lane throughout (conflict_stop past
    the horizon, unless ``conflict_stop`` says S leaves it earlier)."""
    steps = 5
    followups = np.array([0.0, 1.0])  # [m/s^2] the grid's follow-ups, one plan each (F = 2)
    speeds = np.full((steps, 1, 2), 25.0)  # entry [0, 0]: the plan that holds 25 m/s (f = 0)
    positions = np.repeat((STEP_S * 25.0 * np.arange(1, steps + 1)).reshape(steps, 1, 1), 2, axis=2)
    table = reward_after_reveal(
        speeds, positions, followups, np.broadcast_to(s_ahead_m, steps).astype(float), STEP_S,
        V_MAX_MPS, 10.0, steps, np.array([reveal_step]), conflict_stop,
    )  # fmt: skip
    return float(table[0, 0, 0])


def test_a_plan_clear_of_s_after_the_reveal_takes_the_best_follow_up() -> None:
    """S far ahead: from step 2 on the ego accelerates (the largest follow-up, 1 m/s^2): 2 x 25 m/s, then
    25.1, 25.2, 25.3. S within the threshold at the reveal: no follow-up is clear."""
    assert abs(_reveal(1e3) - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9
    assert _reveal(5.0) == -np.inf


def test_a_follow_up_that_would_close_in_on_s_is_passed_over_for_one_that_stays_clear() -> None:
    """S 22.52 m ahead of the start at the last step only: holding 25 m/s the ego is at 12.5 m there (gap
    10.02 m, clear), accelerating at 1 m/s^2 from the reveal at step 2 it is at 12.545 m (the trapezoid of
    its speeds; gap 9.975 m, a conflict), so the hold is the best follow-up: 5 x 25 m/s."""
    s_ahead = np.array([1e3, 1e3, 1e3, 1e3, 22.52])
    assert abs(_reveal(s_ahead) - 125.0) <= 1e-9


def test_a_reveal_at_the_horizons_last_step_still_needs_that_step_clear() -> None:
    """Revealed at step R = 5 itself: no follow-up is left to choose, but the plan must be clear at step 5
    (Q of the 5 steps at 25 m/s), and with S within the threshold there it has none."""
    assert _reveal(1e3, reveal_step=5) == 125.0
    assert _reveal(5.0, reveal_step=5) == -np.inf
    assert _reveal(1e3, reveal_step=6) == 125.0  # past the horizon: no constraint within it


def test_a_conflict_that_ends_at_the_reveal_constrains_nothing() -> None:
    """S within the threshold throughout but out of the ego's lane from the reveal step on (conflict_stop =
    rho = 2): the plan is clear and takes the largest follow-up; one step later (conflict_stop = 3) the
    reveal step itself conflicts."""
    assert abs(_reveal(5.0, conflict_stop=2) - (50.0 + 25.1 + 25.2 + 25.3)) <= 1e-9
    assert _reveal(5.0, conflict_stop=3) == -np.inf
