"""The fused pass (``spap.planners.fused``) at the edges of its contract: when the extreme follow-ups may
decide (no gap jumps over the unsafe band), the terminal check's ties (a plan that ends at exactly S's
speed keeps its gap), Omega when no feasible route has any probability, a clearance of exactly the
threshold, and where its speeds-only shortcut must not be taken (S that may enter now, a one-step window
of a route without weight)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spap.planners.fused import gaps_cannot_jump, pairwise_sum, repeated_sum, spap_decision
from spap.planners.spap import Evaluation, SpapEvaluator
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.state import State
from tests.test_fused import DIVERGE_M, GRID, SCENARIO, decisions
from tests.test_fused import STEPS as PLANNER_STEPS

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


def test_a_plan_ending_exactly_the_threshold_ahead_of_s_is_not_safe_after_the_horizon() -> None:
    """The same ahead of S: the ego 10 m ahead holding S's speed keeps exactly the threshold, a conflict; only
    accelerating (a = 1 m/s^2, ending faster than S and farther ahead) is safe."""
    window = (STEPS + 1, STEPS + 20)
    safe, _, _, _ = _decide(-LIMIT_M, [-1.0, 0.0], [1.0, 0.0, 0.0], [True, True, True], window)
    assert safe.tolist() == [False, False, True]


def test_omega_is_each_actions_best_q_when_no_feasible_route_has_any_probability() -> None:
    """p' on route 3 only, which is infeasible: the weight of the feasible routes is 0 and every action's
    Omega is its best plan's Q (Alg. 3 with route 1's term alone), not 0 / 0 (given over the horizon's steps)."""
    _, _, omega, plan_reward = _decide(50.0, [0.0, 1.0], [0.0, 0.0, 1.0], [True, True, False])
    assert np.array_equal(omega, plan_reward.max(axis=1) / STEPS)
    assert np.all(np.diff(omega) > 0)  # a larger action, a larger Q: three different values


def test_the_pairwise_sum_of_every_block_size_is_numpys() -> None:
    """numpy's pairwise order at every length up to three blocks, with magnitudes far apart so that any other
    order of the additions rounds differently."""
    rng = np.random.default_rng(0)
    for n in range(0, 400):
        for _ in range(3):
            values = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 9, n)
            assert pairwise_sum(values) == np.add.reduce(values), n
    # eight values: eight accumulators (4.0), not one after the other (5.0)
    eight = np.array([1e16, 1.0, -1e16, 1.0, 1.0, 1.0, 1.0, 1.0])
    assert pairwise_sum(eight) == np.add.reduce(eight) == 4.0


def test_eight_copies_are_summed_with_numpys_eight_accumulators() -> None:
    """From eight values on numpy sums with eight accumulators: eight copies of 0.1 make 0.8, where adding them
    one after the other makes 0.7999999999999999."""
    assert repeated_sum(0.1, 8) == np.full(8, 0.1).sum() == 0.8
    assert repeated_sum(0.1, 7) == np.full(7, 0.1).sum()


@settings(max_examples=200)
@given(decisions(), st.sampled_from([0.0, 0.5, 1.0, 1.5]))
def test_the_fused_pass_is_the_plain_path_at_thresholds_a_gap_can_jump(
    decision, threshold_m: float
) -> None:  # type: ignore[no-untyped-def]
    """At thresholds below half of a gap's largest change per step (about 3 m at 30 m/s), a plan may jump over
    the unsafe band, so the extreme follow-ups cannot decide: every follow-up is scanned, as the plain path
    does."""
    state, adapted, entries = decision
    evaluator = SpapEvaluator(SCENARIO, GRID, PLANNER_STEPS, threshold_m, 10)
    fused = evaluator.evaluate(state, adapted, entries, DIVERGE_M)
    plain = evaluator.evaluate_plain(state, adapted, entries, DIVERGE_M)
    np.testing.assert_array_equal(fused.safe, plain.safe)
    np.testing.assert_array_equal(fused.min_gap_m, plain.min_gap_m)
    np.testing.assert_array_equal(fused.expected_reward, plain.expected_reward)


def test_a_grid_that_falls_then_rises_is_scanned_not_decided_by_its_ends() -> None:
    """Follow-ups 0, -6 and 2.5 m/s^2 in that order: the grid's ends are not its extremes, so the fused pass
    scans every follow-up as the plain path does. With S 37 m ahead in the ego's lane at 18 m/s and the ego at
    28 m/s, braking at a = -6 m/s^2 keeps 30.76 m with the hardest follow-up (the middle one), which a pass
    decided by the grid's ends would miss."""
    grid = np.array([0.0, -6.0, 2.5])
    state = State(5, 100.0, 28.0, 2, 137.0, 18.0, 2, False)
    adapted = AdaptedPrediction(
        probs=np.array([0.0, 1.0, 0.0]),
        feasible=np.array([False, True, False]),
        in_ego_lane=True,
        entry_low_m=137.0,
        entry_high_m=137.0,
        consistent=True,
        first_change_m=None,
        previous_s_d_m=135.5,
    )
    entries = np.full(7, 137.0)
    evaluator = SpapEvaluator(SCENARIO, grid, PLANNER_STEPS, SCENARIO.min_gap_m, 10)
    fused = evaluator.evaluate(state, adapted, entries, DIVERGE_M)
    plain = evaluator.evaluate_plain(state, adapted, entries, DIVERGE_M)
    np.testing.assert_array_equal(fused.safe, plain.safe)
    np.testing.assert_array_equal(fused.min_gap_m, plain.min_gap_m)
    assert plain.safe[1] and abs(plain.min_gap_m[1] - 30.76) < 1e-9


def _point_prediction(
    state: State, entry_m: float, probs: list[float], feasible: list[bool]
) -> AdaptedPrediction:
    """What Adapt hands SPAP for S beside the ego's lane with one entry point and a first change that no
    route explains (inconsistent: S may enter now)."""
    return AdaptedPrediction(
        probs=np.array(probs),
        feasible=np.array(feasible),
        in_ego_lane=False,
        entry_low_m=entry_m,
        entry_high_m=entry_m,
        consistent=False,
        first_change_m=None,
        previous_s_d_m=state.s_d - 2.5,
    )


def _fused_and_plain(
    evaluator: SpapEvaluator, state: State, adapted: AdaptedPrediction, entries_m: np.ndarray
) -> tuple[Evaluation, Evaluation]:
    """The fused pass's evaluation and the plain path's of one decision."""
    return (
        evaluator.evaluate(state, adapted, entries_m, DIVERGE_M),
        evaluator.evaluate_plain(state, adapted, entries_m, DIVERGE_M),
    )


def test_s_that_may_enter_now_counts_in_the_reward_horizon_before_its_window() -> None:
    """S stopped 25 m ahead in the next lane, route 2 sure, its prediction inconsistent with what S did (S may
    enter now: every sample's entry step is 1), while the union window starts at step 11 (S reaches its entry
    point 1 m ahead only after the 1 s reward horizon). An ego at 30 m/s comes within the 10 m threshold inside
    the reward horizon, so ExpectedReward keeps only plans that stay clear from step 1: S is within reach (25 m
    against 10 m plus 10 steps of at most 3 m), and the fused pass must not take its speeds-only shortcut for a
    window past the reward horizon (which would give every action its free best Q, about 29.9 m/s)."""
    state = State(5, 100.0, 30.0, 2, 125.0, 0.0, 0, True)
    adapted = _point_prediction(state, 126.0, [0.0, 1.0, 0.0], [False, True, False])
    evaluator = SpapEvaluator(SCENARIO, GRID, PLANNER_STEPS, SCENARIO.min_gap_m, 10)
    fused, plain = _fused_and_plain(evaluator, state, adapted, np.full((len(GRID), 50), 126.0))
    assert not adapted.entry_is_uncertain and fused.window == plain.window
    assert fused.window.start == 11  # past the reward horizon's 10 steps
    np.testing.assert_array_equal(fused.expected_reward, plain.expected_reward)
    assert plain.expected_reward.max() < 29.0  # below the free best Q's 29.9 m/s and more


def test_gaps_that_can_jump_a_half_metre_band_are_scanned_follow_up_by_follow_up() -> None:
    """Threshold 0.5 m: the ego at rest, S 29 m behind at 5 m/s two lanes over and free to enter now (route 2,
    its prediction inconsistent). S moves 0.51 to 2.09 m a step and the ego up to 3 m, so a gap can change by
    2.49 m in a step, more than the band's 1 m: a plan can pass S between two steps, the extreme follow-ups
    cannot decide, and only a = 0.5 and 2.5 m/s^2 keep a safe follow-up, which the fused pass finds as the
    plain path does."""
    state = State(5, 100.0, 0.0, 2, 71.0, 5.0, 0, True)
    adapted = _point_prediction(state, 71.0, [0.0, 1.0, 0.0], [False, True, False])
    evaluator = SpapEvaluator(SCENARIO, GRID, PLANNER_STEPS, 0.5, 10)
    s_d = evaluator.safety.conflict(state, adapted, DIVERGE_M).envelope.d_low_m
    assert not gaps_cannot_jump(s_d, s_d, SCENARIO.speed_limit_mps, SCENARIO.step_s, 0.5)
    fused, plain = _fused_and_plain(evaluator, state, adapted, np.full(1, 71.0))
    assert GRID[plain.safe].tolist() == [0.5, 2.5]
    np.testing.assert_array_equal(fused.safe, plain.safe)
    np.testing.assert_array_equal(fused.min_gap_m, plain.min_gap_m)


@pytest.mark.parametrize(
    ("reward_steps", "threshold_m"),
    [(PLANNER_STEPS, 10.0), (1, 0.5)],
    ids=["in-the-reward-horizon", "past-it-scanned-step-by-step"],
)
def test_a_one_step_window_of_a_route_without_weight_is_still_judged(
    reward_steps: int, threshold_m: float
) -> None:
    """S at rest beside the ego at rest, route 3 feasible but with p' = 0 (route 1 sure), its entry 61 m ahead:
    S reaches it at the horizon's last step, a window of one step (80) that may go on after it. No route with
    weight puts S in the ego's lane, so the reward needs the speeds only, but SafetyEval still judges the
    window's step: a = -6 m/s^2 (the ego stays at rest) keeps MinGap 64 m, S's distance then. Inside a reward
    horizon of all 80 steps, or past a reward horizon of one step with a threshold a gap can jump (every
    follow-up's window scanned step by step)."""
    state = State(5, 100.0, 0.0, 2, 100.0, 0.0, 0, True)
    adapted = _point_prediction(state, 161.0, [1.0, 0.0, 0.0], [True, False, True])
    evaluator = SpapEvaluator(SCENARIO, GRID, PLANNER_STEPS, threshold_m, reward_steps)
    conflict = evaluator.safety.conflict(state, adapted, DIVERGE_M)
    assert conflict.first == conflict.last == PLANNER_STEPS
    fused, plain = _fused_and_plain(evaluator, state, adapted, np.full(1, 161.0))
    np.testing.assert_array_equal(fused.safe, plain.safe)
    np.testing.assert_array_equal(fused.min_gap_m, plain.min_gap_m)
    assert abs(fused.min_gap_m[0] - 64.0) < 1e-9


def test_a_clearance_of_exactly_the_threshold_in_the_reward_horizon_is_a_conflict() -> None:
    """S 10 m (the threshold) ahead of the ego, both at 16 m/s in steps of 0.125 s (2 m a step: every position
    exact), S entering now on route 2, sure. Holding its speed (a = 0) the ego keeps exactly 10 m at step 1
    whatever follows, a conflict (Eq. 6's <=), so no follow-up of a = 0 counts as clear of S and route 2's term
    is the worst plan's Q (braking after step 1), not the 16 m/s of the plan that holds 10 m throughout."""
    steps = 30
    s_d = 10.0 + 2.0 * np.arange(steps + 1)
    _, _, omega, plan_reward = spap_decision(
        16.0, 0.0, s_d, s_d, np.array([-1.0, 0.0, 1.0]), np.array([-1.0, 0.0]), 0.125, V_MAX_MPS,
        LIMIT_M, 1, steps, steps, steps, True, 16.0, 16.0, steps, np.full((1, 8), 1e3), False,
        np.array([0.0, 1.0, 0.0]), np.array([False, True, False]), True,
    )  # fmt: skip
    assert plan_reward[1].tolist() == [425.625, 480.0]
    assert omega[1] == 425.625 / steps


def test_s_exactly_at_the_edge_of_reach_is_judged_step_by_step() -> None:
    """S 30 m ahead at 16 m/s, the ego at its top speed 32 m/s, in steps of 0.125 s (every position exact): a gap
    shrinks by at most 2 m a step, so holding the top speed (a = 0, follow-up 0) brings it to exactly the 10 m
    threshold at the reward horizon's last step (10), a conflict. The window starts after the reward horizon,
    but S may enter now (route 2, every sample's entry step 1), so that plan is not clear of S and route 2's
    term for a = 0 is braking's Q (314.375 m/s over the 10 steps), not the 320 of holding the top speed: S is
    not out of reach by the bound's margin, and the speeds-only shortcut must not be taken."""
    steps, reward_steps = 30, 10
    s_d = 30.0 + 2.0 * np.arange(steps + 1)
    _, _, omega, plan_reward = spap_decision(
        32.0, 0.0, s_d, s_d, np.array([-1.0, 0.0]), np.array([-1.0, 0.0]), 0.125, 32.0,
        LIMIT_M, reward_steps + 1, steps, reward_steps, reward_steps, True, 16.0, 16.0, reward_steps,
        np.full((1, 8), 1e3), False, np.array([0.0, 1.0, 0.0]), np.array([False, True, False]), True,
    )  # fmt: skip
    assert plan_reward[1].tolist() == [314.375, 320.0]
    assert omega[1] == 314.375 / reward_steps
