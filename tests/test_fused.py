"""The compiled decision kernels against their plain numpy references, bit for bit, on random decisions.

Every fast path of the planners has a reference it must reproduce (a fast path never changes a result):
SPAP's fused SafetyEval + ExpectedReward (``spap.planners.fused``) against ``SpapEvaluator.evaluate_plain``,
numpy's pairwise sum, Adapt and its draws of the entry point against their numpy forms, Alg. 1's choice against
``safe_phi``/``last_argmax``, and MPC's QP over its bounded rows against the QP over every row (to solver
precision).
"""

from __future__ import annotations

import dataclasses

import daqp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from spap.planners.fused import best_safe_action, pairwise_sum
from spap.planners.mpc import EgoQp
from spap.planners.qp_rows import verified_plan
from spap.planners.rollout import SEnvelope, action_grid, s_trajectory
from spap.planners.safety import union_window
from spap.planners.spap import SpapEvaluator, last_argmax, safe_phi
from spap.prediction.adapt import AdaptedPrediction
from spap.prediction.gaps import GapDistribution, mean_survival_over
from spap.scenario.state import State
from tests.conftest import typed
from tests.reference_spap import reference_evaluate
from tests.strategies import adapted_prediction

CFG = typed(overrides=["planner=spap"])
SCENARIO = CFG.scenario
GRID = action_grid(
    SCENARIO.ego_accel_min_mps2, SCENARIO.ego_accel_max_mps2, CFG.planner.accel_step_mps2
)  # 18
STEPS = 80  # the planners' 8 s horizon
DIVERGE_M = 350.0


@st.composite
def decisions(draw, actions: int = len(GRID)):  # type: ignore[no-untyped-def]
    """A state, an adapted prediction and entry samples as the planner meets them (any lane, any speeds)."""
    ego_d = 100.0
    s_d = ego_d + draw(st.floats(-60, 90))
    lane = draw(st.sampled_from([0, 1, 2, 3]))
    state = State(
        step=5,
        ego_d=ego_d,
        ego_v=draw(st.floats(0, 30)),
        ego_lane=2,
        s_d=s_d,
        s_v=draw(st.floats(0, 32)),
        s_lane=lane,
        s_indicating_right=True,
    )
    low = s_d + draw(st.floats(-5, 80))
    n_samples = draw(st.sampled_from([1, 7, 50, 130]))
    shape = (actions, n_samples) if draw(st.booleans()) else (n_samples,)
    seed = draw(st.integers(0, 2**32 - 1))
    entries = low + np.random.default_rng(seed).uniform(0, draw(st.floats(0, 60)), shape)
    adapted = adapted_prediction(draw, state, low, entries)
    return state, adapted, entries


@settings(max_examples=400)
@given(decisions(), st.sampled_from([1, 10, 30, STEPS]))
def test_fused_spap_decision_is_bit_identical_to_the_numpy_path(
    decision, reward_steps: int
) -> None:  # type: ignore[no-untyped-def]
    state, adapted, entries = decision
    evaluator = SpapEvaluator(SCENARIO, GRID, STEPS, SCENARIO.min_gap_m, reward_steps)
    fused = evaluator.evaluate(state, adapted, entries, DIVERGE_M)
    plain = evaluator.evaluate_plain(state, adapted, entries, DIVERGE_M)
    np.testing.assert_array_equal(fused.safe, plain.safe)
    np.testing.assert_array_equal(fused.min_gap_m, plain.min_gap_m)
    np.testing.assert_array_equal(fused.expected_reward, plain.expected_reward)
    assert fused.window == plain.window


@settings(max_examples=150)
@given(decisions(actions=5), st.sampled_from([4, 12]))
def test_fused_spap_decision_agrees_with_the_loop_by_loop_reference(
    decision, reward_steps: int
) -> None:  # type: ignore[no-untyped-def]
    """The same on a coarse grid against tests/reference_spap.py (written from Alg. 2-3, sharing no code)."""
    state, adapted, entries = decision
    actions = action_grid(-6.0, 2.0, 2.0)
    got = SpapEvaluator(SCENARIO, actions, 30, SCENARIO.min_gap_m, reward_steps).evaluate(
        state, adapted, entries, DIVERGE_M
    )
    safe, min_gap, reward = reference_evaluate(
        state, adapted, entries, actions, SCENARIO, 30, SCENARIO.min_gap_m, DIVERGE_M, reward_steps
    )
    np.testing.assert_array_equal(got.safe, safe)
    np.testing.assert_allclose(got.min_gap_m, min_gap, atol=1e-6)
    np.testing.assert_allclose(got.expected_reward, reward, atol=1e-6)


def test_a_grid_that_does_not_ascend_takes_the_full_scan() -> None:
    """The extreme follow-ups decide only on an ascending grid; a shuffled grid must give the same answers."""
    state = State(
        step=5,
        ego_d=100.0,
        ego_v=28.0,
        ego_lane=2,
        s_d=121.0,
        s_v=15.0,
        s_lane=1,
        s_indicating_right=True,
    )
    adapted = AdaptedPrediction(
        probs=np.array([0.2, 0.5, 0.3]),
        feasible=np.array([True, True, True]),
        in_ego_lane=False,
        entry_low_m=124.0,
        entry_high_m=161.0,
        consistent=True,
        first_change_m=None,
        previous_s_d_m=119.0,
    )
    entries = np.linspace(124.0, 161.0, 50)
    shuffled = GRID[np.random.default_rng(0).permutation(len(GRID))]
    evaluator = SpapEvaluator(SCENARIO, shuffled, STEPS, SCENARIO.min_gap_m, 10)
    fused, plain = (
        evaluator.evaluate(state, adapted, entries, DIVERGE_M),
        evaluator.evaluate_plain(state, adapted, entries, DIVERGE_M),
    )
    assert not fused.safe.all() and fused.safe.any()  # a case with both kinds of action
    np.testing.assert_array_equal(fused.min_gap_m, plain.min_gap_m)
    np.testing.assert_array_equal(fused.expected_reward, plain.expected_reward)


@settings(max_examples=300)
@given(hnp.arrays(np.float64, st.integers(0, 700), elements=st.floats(-1e6, 1e6)))
def test_pairwise_sum_is_numpys_sum(values: np.ndarray) -> None:
    assert pairwise_sum(values) == np.add.reduce(values)


@given(st.floats(-1e6, 1e6), st.integers(0, 128))
def test_the_sum_of_one_value_repeated_is_numpys_sum_of_the_copies(
    value: float, count: int
) -> None:
    """The fused pass's shortcut when every sample enters at the same step: bit for bit numpy's sum."""
    from spap.planners.fused import repeated_sum

    assert repeated_sum(value, count) == np.full(count, value).sum()


@settings(max_examples=300)
@given(
    st.lists(
        st.tuples(st.booleans(), st.sampled_from([20.0, 25.0, 25.5, 30.0]), st.floats(0, 120)),
        min_size=len(GRID),
        max_size=len(GRID),
    ),
    st.sampled_from([0.0, 0.5, 2.0]),
    st.sampled_from([None, -6.0, 0.0, 1.5]),
)
def test_compiled_choice_is_alg1_over_safe_phi(
    cases, comfort: float, previous: float | None
) -> None:  # type: ignore[no-untyped-def]
    safe = np.array([c[0] for c in cases])
    reward, gap = np.array([c[1] for c in cases]), np.array([c[2] for c in cases])
    cfg = CFG.planner
    if not safe.any():
        safe[3] = True
    phi = safe_phi(reward, gap, safe, cfg)
    if comfort > 0 and previous is not None:
        phi = phi - comfort * np.abs(GRID - previous)
    got = best_safe_action(
        reward,
        gap,
        safe,
        cfg.gap_weight_per_s,
        cfg.gap_cap_m,
        comfort,
        GRID,
        np.nan if previous is None else previous,
    )
    assert got == last_argmax(phi)


@given(
    st.lists(st.floats(0, 120), min_size=len(GRID), max_size=len(GRID)),
    st.sampled_from([0.0, 2.0]),
)
def test_compiled_choice_is_minus_one_without_a_safe_action(
    gaps: list[float], comfort: float
) -> None:
    """No safe action: nothing to choose (the planner falls back on the largest MinGap)."""
    cfg = CFG.planner
    gap = np.array(gaps)
    args = (cfg.gap_weight_per_s, cfg.gap_cap_m, comfort, GRID, 0.0)
    assert best_safe_action(gap, gap, np.zeros(len(GRID), bool), *args) == -1
    one_safe = np.zeros(len(GRID), bool)
    one_safe[5] = True
    assert best_safe_action(gap, gap, one_safe, *args) == 5


MPC_CFG = typed(overrides=["planner=mpc"])


def full_row_bounds(
    qp: EgoQp,
    state: State,
    s_d: np.ndarray,
    s_v: np.ndarray,
    window,  # type: ignore[no-untyped-def]
    branch: str,
):
    """Every row's bounds, built with numpy as MPC did before its rows were reduced (the reference)."""
    sc, cfg, h, nb = SCENARIO, MPC_CFG.planner, STEPS, qp.blocks.shape[1]
    v0 = state.ego_v
    s_rel = s_d[1:] - state.ego_d - np.arange(1, h + 1) * sc.step_s * v0
    lower = np.concatenate(
        [np.full(nb, sc.ego_accel_min_mps2), np.full(h, -v0), np.full(h, -np.inf)]
    )
    upper = np.concatenate(
        [
            np.full(nb, sc.ego_accel_max_mps2),
            np.full(h, sc.speed_limit_mps - v0),
            np.full(h, np.inf),
        ]
    )
    if not window.empty:
        first, last = window.horizon_steps()
        steps = np.arange(first - 1, last)
        gap = cfg.safety_threshold_m + cfg.margin_m
        if branch == "behind":
            upper[nb + h + steps] = s_rel[steps] - gap
        else:
            lower[nb + h + steps] = s_rel[steps] + gap
        if window.beyond_horizon:
            v_d = sc.desired_speed
            if branch == "behind":
                upper[nb + h - 1] = min(upper[nb + h - 1], min(s_v[-1], v_d) - v0)
            else:
                lower[nb + h - 1] = max(lower[nb + h - 1], max(s_v[-1], v_d) - v0)
    return lower, upper


@settings(max_examples=150)
@given(decisions(), st.floats(-6.0, 2.5))
def test_mpc_qp_over_the_bounded_rows_is_the_qp_over_every_row(decision, last_accel: float) -> None:  # type: ignore[no-untyped-def]
    """The compiled bounds are numpy's; DAQP without the rows that bound nothing (positions off the window, speeds
    inside a block, where the speed is linear in tau) finds the QP's optimum over every row, to solver precision;
    a branch judged not viable has no verifiable plan."""
    state, adapted, _ = decision
    qp = EgoQp(STEPS, SCENARIO, MPC_CFG.planner)
    s_d, s_v = s_trajectory(state.s_d, state.s_v, SCENARIO, STEPS)
    window = union_window(adapted, s_d, DIVERGE_M)
    v_d = SCENARIO.desired_speed
    steps = (1, 0) if window.empty else window.horizon_steps()
    lower, upper, viable = qp._bounds(
        state.ego_v,
        state.ego_d,
        SEnvelope(s_d, s_v, s_d, s_v),
        steps,
        window.beyond_horizon,
        (min(s_v[-1], v_d), max(s_v[-1], v_d)),
    )
    linear = qp._linear(state.ego_v, last_accel)
    speed_error = state.ego_v - SCENARIO.speed_limit_mps
    jerk = MPC_CFG.planner.jerk_weight * qp._jerk_first * last_accel
    np.testing.assert_array_equal(
        linear, (2.0 / STEPS) * (qp.speed_rows.sum(axis=0) * speed_error - jerk)
    )
    for b, branch in enumerate(("behind", "ahead")):
        full_lower, full_upper = full_row_bounds(qp, state, s_d, s_v, window, branch)
        np.testing.assert_array_equal(qp._full(lower[b], steps, -np.inf), full_lower)
        np.testing.assert_array_equal(qp._full(upper[b], steps, np.inf), full_upper)
        every = daqp.solve(qp._dense_hessian, linear, qp._dense_rows, full_upper, full_lower)
        bounded = qp._solve_branch(
            branch, linear, lower[b], upper[b], qp._window_rows(steps), steps
        )
        assert (bounded is not None) == (every[2] >= 1)
        # the same optimum: bit for bit on the real episodes, ~1e-14 apart at degenerate ones
        if bounded is not None:
            np.testing.assert_allclose(bounded[0], np.asarray(every[0]), rtol=0, atol=1e-9)
            assert bounded[1] == pytest.approx(every[1], rel=1e-9, abs=1e-9)
            blocks = np.clip(bounded[0], SCENARIO.ego_accel_min_mps2, SCENARIO.ego_accel_max_mps2)
            full_rows = np.concatenate([blocks, qp._dense_rows @ blocks])
            slack = 0.5 * MPC_CFG.planner.margin_m
            verified = bool(
                np.all(full_rows >= full_lower - slack) and np.all(full_rows <= full_upper + slack)
            )
            got, ok, bound_distance_m = verified_plan(
                bounded[0],
                qp._window_rows(steps).verified,
                lower[b],
                upper[b],
                SCENARIO.ego_accel_min_mps2,
                SCENARIO.ego_accel_max_mps2,
                slack,
                STEPS,
            )
            np.testing.assert_array_equal(got, blocks)
            assert ok == verified
            if ok:  # the distance to the nearest position bound (off the window: none)
                positions = slice(len(blocks) + STEPS, None)
                distance = np.minimum(
                    full_rows[positions] - full_lower[positions],
                    full_upper[positions] - full_rows[positions],
                )
                assert bound_distance_m == pytest.approx(distance.min(), abs=1e-9)
            if not viable[b]:
                assert not verified


@settings(max_examples=300)
@given(
    st.floats(1.0, 80.0),
    st.floats(0.0, 40.0),
    st.floats(0.0, 40.0),
    st.floats(-50.0, 400.0),
    st.floats(0.0, 300.0),
    st.floats(0.0, 60.0),
)
def test_compiled_mean_survival_is_numpys_mean_over_the_nodes(
    low: float, width_a: float, width_b: float, x: float, first_low: float, width: float
) -> None:
    """Adapt's likelihood of 'no second change yet' (averaged over the first change's interval)."""
    gap = GapDistribution(low, width_a, width_b)
    high = first_low + width
    # as Adapt computed them with numpy
    nodes = first_low + (np.arange(5) + 0.5) / 5 * (high - first_low)
    a, b = gap._widths
    assert mean_survival_over(x, gap.low_m, a, b, first_low, high, 5) == float(
        np.mean(gap.survival(x - nodes))
    )


@settings(max_examples=300)
@given(
    st.floats(1.0, 80.0),
    st.floats(0.0, 40.0),
    st.floats(0.0, 40.0),
    st.floats(0.0, 30.0),
    st.floats(-200.0, 400.0),
    st.booleans(),
    st.floats(0.0, 300.0),
    st.floats(0.0, 50.0),
    st.integers(0, 2**32 - 1),
)
def test_compiled_entry_draws_compose_two_truncated_draws(
    low: float,
    width_a: float,
    width_b: float,
    shift: float,
    x_prev: float,
    pending: bool,
    first_low: float,
    first_width: float,
    seed: int,
) -> None:
    """Adapt's draws of d_lc^2: the first change (pending: truncated above x_prev; seen: uniform over its interval),
    then the second gap truncated above x_prev - first, as two numpy ``sample_above`` calls."""
    from spap.prediction.gaps import draw_entry_points

    first_gap, second_gap = (
        GapDistribution(low, width_a, width_b),
        GapDistribution(low + shift, width_b, width_a),
    )
    u = np.random.default_rng(seed).random((37, 2))
    lc0 = 100.0
    first = (
        lc0 + first_gap.sample_above(x_prev - lc0, u[:, 0])
        if pending
        else first_low + u[:, 0] * first_width
    )
    expected = first + second_gap.sample_above(x_prev - first, u[:, 1])
    got = draw_entry_points(u, x_prev, lc0, pending, first_low, first_width, first_gap, second_gap)
    np.testing.assert_array_equal(got, expected)


@settings(max_examples=300)
@given(
    st.floats(1.0, 80.0),
    st.floats(0.0, 40.0),
    st.floats(0.0, 40.0),
    st.floats(-200.0, 400.0),
    st.booleans(),
    st.floats(0.0, 300.0),
    st.floats(0.0, 50.0),
    st.floats(0.0, 700.0),
    st.integers(0, 2**32 - 1),
)
def test_entry_draws_sure_to_lie_beyond_a_point_are_inf_and_the_rest_exact(
    low: float,
    width_a: float,
    width_b: float,
    x_prev: float,
    pending: bool,
    first_low: float,
    first_width: float,
    beyond: float,
    seed: int,
) -> None:
    """With ``beyond_m``, each draw is the full draw, or +inf where the full draw lies beyond that point: so the
    entry steps of SPAP's reward horizon (the last S position of which is ``beyond_m``) are the same."""
    from spap.prediction.gaps import draw_entry_points

    gaps = GapDistribution(low, width_a, width_b), GapDistribution(low + 5.0, width_b, width_a)
    u = np.random.default_rng(seed).random((64, 2))
    args = (u, x_prev, 100.0, pending, first_low, first_width, *gaps)
    full = draw_entry_points(*args)
    cut = draw_entry_points(*args, beyond)
    exact = cut == full
    assert np.all(exact | ((cut == np.inf) & (full > beyond)))
    within = np.linspace(beyond - 30.0, beyond, 10)  # S's positions over a reward horizon
    np.testing.assert_array_equal(
        np.searchsorted(within, cut, side="left"), np.searchsorted(within, full, side="left")
    )
    lowest = (100.0 + low if pending else first_low) + gaps[1].low_m  # the lowest any draw can be
    if lowest > beyond:
        assert np.all(cut == np.inf)


@given(
    st.integers(0, 2**32 - 1),
    st.integers(0, 5000),
    st.sampled_from([np.random.PCG64, np.random.MT19937, np.random.Philox]),
)
def test_skipping_uniforms_moves_the_stream_as_drawing_them(
    seed: int, count: int, bit_generator: type
) -> None:
    """SPAP skips the step's draws it does not use; the next draws are those after drawing them (PCG64, the
    planners' generator, jumps; any other draws)."""
    from spap.planners.spap import skip_uniforms

    drawn, skipped = (np.random.Generator(bit_generator(seed)) for _ in range(2))
    drawn.random(count)
    skip_uniforms(skipped, count)
    np.testing.assert_array_equal(skipped.random(7), drawn.random(7))


@settings(max_examples=300)
@given(
    st.sampled_from(["oracle", "uniform", "shared_q", "overconfident"]),
    st.integers(0, 200),
    st.sampled_from([0, 1, 2, 3]),
    st.floats(-50.0, 450.0),
    st.floats(0.0, 6.0),
    st.booleans(),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
    st.booleans(),
)
def test_compiled_adapt_is_the_numpy_adapt(
    model: str,
    episode: int,
    lane: int,
    s_d: float,
    step_m: float,
    seen_first: bool,
    first_at: float,
    width: float,
    zero_prior: bool,
) -> None:
    """Adapt on any lane, history and prediction model (a prior with a zero, a first change seen or not) against
    its numpy reference, field by field, bit for bit."""
    from spap.prediction.adapt import PredictionTracker
    from spap.prediction.model import build_prediction
    from spap.scenario.spec import sample_episode
    from tests.reference_adapt import reference_adapt

    cfg = typed(overrides=[f"prediction={model}"])
    spec = sample_episode(0, episode, cfg.scenario, cfg.aggressiveness)
    prediction = build_prediction(spec, cfg.scenario, cfg.prediction)
    if zero_prior:
        prediction = dataclasses.replace(prediction, probs=np.array([0.0, 0.6, 0.4]))
    tracker = PredictionTracker(prediction)
    if seen_first:  # a first change seen somewhere in (or around) the support
        support_m = prediction.gap.high_m - prediction.gap.low_m
        low = prediction.lc0_m + prediction.gap.low_m - 5.0 + first_at * (support_m + 10.0)
        tracker._first_change = (low, low + 2.5 * width)
    state = State(
        step=7,
        ego_d=100.0,
        ego_v=25.0,
        ego_lane=2,
        s_d=s_d,
        s_v=20.0,
        s_lane=lane,
        s_indicating_right=True,
    )
    x_prev = s_d - step_m
    got = tracker._adapt(state, x_prev)
    probs, feasible, entry_low, entry_high, consistent = reference_adapt(tracker, state, x_prev)
    np.testing.assert_array_equal(got.probs, probs)
    np.testing.assert_array_equal(got.feasible, feasible)
    # NaN == NaN here
    np.testing.assert_array_equal([got.entry_low_m, got.entry_high_m], [entry_low, entry_high])
    assert (
        got.consistent == consistent
        and got.in_ego_lane == (lane == 2)
        and got.previous_s_d_m == x_prev
    )


@settings(max_examples=200)
@given(decisions(), st.booleans(), st.floats(0.1, 1.0), st.floats(0.5, 3.0))
def test_a_known_s_conflict_is_its_path_and_union_window(
    decision, point_box: bool, gain: float, accel_max: float
) -> None:  # type: ignore[no-untyped-def]
    """With S's motion known (no box, or a point box), the conflict's path and window, built in one compiled
    call, are ``s_envelope``'s and ``union_window``'s, and its ramp step the first step past the diverge point."""
    from spap.planners.rollout import s_envelope
    from spap.planners.safety import SafetyEvaluator
    from spap.scenario.speed_box import SpeedBox

    state, adapted, _ = decision
    if point_box:
        adapted = adapted._replace(s_box=SpeedBox(gain, gain, accel_max, accel_max))
    evaluator = SafetyEvaluator(SCENARIO, GRID, STEPS, SCENARIO.min_gap_m, 10)
    conflict = evaluator.conflict(state, adapted, DIVERGE_M)
    envelope = s_envelope(state.s_d, state.s_v, adapted.s_box, SCENARIO, STEPS)
    assert conflict.envelope.is_path
    np.testing.assert_array_equal(conflict.envelope.d_low_m, envelope.d_low_m)
    np.testing.assert_array_equal(conflict.envelope.v_low_mps, envelope.v_low_mps)
    assert conflict.window == union_window(adapted, envelope.d_high_m, DIVERGE_M)
    exit_at = int(min(np.searchsorted(envelope.d_low_m, DIVERGE_M, side="left"), STEPS + 1))
    assert conflict.exit_at == exit_at


@settings(max_examples=300)
@given(
    hnp.arrays(np.float64, st.integers(1, 90), elements=st.floats(-100.0, 500.0)),
    st.one_of(st.floats(-200.0, 700.0), st.sampled_from([np.nan, np.inf, -np.inf])),
    st.booleans(),
    st.booleans(),
    st.booleans(),
    st.floats(-100.0, 600.0),
)
def test_compiled_union_window_is_numpys_searchsorted(
    steps_m: np.ndarray, entry_low: float, in_lane: bool, stays: bool, exits: bool, diverge_m: float
) -> None:
    """The union window and the ramp step from S's ascending positions, as np.searchsorted gives them."""
    from spap.planners.kernels import union_steps

    s_d = np.sort(steps_m)
    horizon = len(s_d) - 1
    start, stop, exit_at = union_steps(s_d, s_d, entry_low, in_lane, stays, exits, diverge_m)
    want_exit = int(min(np.searchsorted(s_d, diverge_m, side="left"), horizon + 1))
    assert exit_at == want_exit
    if not (stays or exits):
        assert (start, stop) == (0, 0)
        return
    want_start = (
        1 if in_lane else int(min(1 + np.searchsorted(s_d, np.array([entry_low]))[0], horizon + 1))
    )
    assert (start, stop) == (want_start, horizon + 1 if stays else want_exit)
