"""The fused pass (``spap.planners.fused``) at the edges of its contract: when the extreme follow-ups may
decide (no gap jumps over the unsafe band), the terminal check's ties (a plan that ends at exactly S's
speed keeps its gap), and Omega when no feasible route has any probability."""

from __future__ import annotations

import numpy as np

from spap.planners.fused import gaps_cannot_jump, spap_decision

STEP_S, V_MAX_MPS, LIMIT_M = 0.1, 30.0, 10.0  # [s], [m/s], [m]
STEPS = 30  # the horizon H [steps]


def test_no_gap_jumps_over_the_band_when_its_largest_change_per_step_is_below_its_width() -> None:
    """The ego moves at most v_max dt = 5 m a step, S at least 1 m and at most 3 m: a gap changes by at most
    4 m a step, so it cannot jump a band of width 2 x 2.5 m and can jump one of 2 x 2 m. S's high side
    moving 6 m in a step makes the change 6 m."""
    s_low = np.array([0.0, 1.0, 3.0, 6.0])  # steps of 1, 2 and 3 m
    assert gaps_cannot_jump(s_low, s_low, 10.0, 0.5, 2.5)
    assert not gaps_cannot_jump(s_low, s_low, 10.0, 0.5, 2.0)
    s_high = np.array([0.0, 1.0, 3.0, 9.0])
    assert not gaps_cannot_jump(s_low, s_high, 10.0, 0.5, 2.5)
    assert gaps_cannot_jump(s_low, s_high, 10.0, 0.5, 3.5)


def _decide(
    s_gap_m: float,
    followups: list[float],
    probs: list[float],
    feasible: list[bool],
    window: tuple[int, int] = (1, STEPS),
) -> tuple[np.ndarray, ...]:
    """spap_decision for an ego at 20 m/s with S ``s_gap_m`` ahead (negative: behind) in its lane at 20 m/s
    (S's motion known), actions -1, 0 and 1 m/s^2; the conflict window's 1-based steps ``window`` and
    beyond the horizon (the terminal check)."""
    s_d = s_gap_m + 20.0 * STEP_S * np.arange(STEPS + 1)
    first, last = window
    return spap_decision(
        20.0, 0.0, s_d, s_d, np.array([-1.0, 0.0, 1.0]), np.array(followups), STEP_S, V_MAX_MPS,
        LIMIT_M, first, last, STEPS, STEPS, True, 20.0, 20.0, STEPS, np.full((1, 8), 1e3), False,
        np.array(probs), np.array(feasible), True,
    )  # fmt: skip


def test_a_plan_behind_s_holding_s_speed_is_safe_after_the_horizon() -> None:
    """Ego 50 m behind S, both at 20 m/s: holding its speed (a = 0, follow-up 0) the ego ends at exactly S's
    speed, so the gap cannot shrink after the horizon; accelerating it ends faster than S. The follow-ups
    are 0 and 1 m/s^2, so follow-up 0 alone can keep a = 0 safe."""
    safe, min_gap, _, _ = _decide(50.0, [0.0, 1.0], [1.0, 0.0, 0.0], [True, True, True])
    assert safe.tolist() == [True, True, False]
    assert min_gap[1] == 50.0


def test_a_plan_ahead_of_s_holding_s_speed_is_safe_after_the_horizon() -> None:
    """Ego 50 m ahead of S, both at 20 m/s, follow-ups -1 and 0 m/s^2: holding its speed it ends at exactly
    S's speed, so S cannot close in after the horizon; braking it ends slower than S."""
    safe, min_gap, _, _ = _decide(-50.0, [-1.0, 0.0], [1.0, 0.0, 0.0], [True, True, True])
    assert safe.tolist() == [False, True, True]
    assert min_gap[1] == 50.0


def test_a_plan_ending_exactly_the_threshold_behind_s_is_not_safe_after_the_horizon() -> None:
    """S enters the ego's lane after the horizon (the window starts at H + 1) 10 m = the threshold ahead of an
    ego holding S's speed: the gap cannot grow, and a clearance exactly at the threshold is a conflict, so
    only braking (a = -1 m/s^2, ending slower than S and farther behind) is safe."""
    safe, _, _, _ = _decide(
        LIMIT_M, [0.0, 1.0], [1.0, 0.0, 0.0], [True, True, True], (STEPS + 1, STEPS + 20)
    )
    assert safe.tolist() == [True, False, False]
    assert 20.0 * STEP_S * STEPS == 60.0  # the ego's position at H: S's lead stays exactly 10 m


def test_omega_is_each_actions_best_q_when_no_feasible_route_has_any_probability() -> None:
    """p' on route 3 only, which is infeasible: the weight of the feasible routes is 0 and every action's
    Omega is its best plan's Q (Alg. 3 with route 1's term alone), not 0 / 0."""
    _, _, omega, plan_reward = _decide(50.0, [0.0, 1.0], [0.0, 0.0, 1.0], [True, True, False])
    assert np.array_equal(omega, plan_reward.max(axis=1))
    assert np.all(np.diff(omega) > 0)  # a larger action, a larger Q: three different values
