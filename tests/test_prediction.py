"""The prediction interface, its models, and Adapt (Bayesian conditioning on S's lane history)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from spap.config.schema import AggressivenessConfig, PredictionConfig
from spap.prediction.adapt import PredictionTracker
from spap.prediction.gaps import GapDistribution
from spap.prediction.model import Prediction, PredictionInput, build_prediction
from spap.scenario.spec import PREDICTION_STREAM, sample_episode
from spap.scenario.speed_box import SpeedBox, SpeedNarrowing
from spap.scenario.state import State
from spap.scenario.surrounding import SurroundingDriver
from spap.sim.dynamics import bounded_accel
from spap.sim.kinematic import KinematicSimulator
from tests.conftest import typed

SCENARIO = typed().scenario
AGG = AggressivenessConfig()


# ------------------------------------------------------------------------- gap distribution
def test_gap_cdf_matches_eq8_sampling() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, 100_000)
    noise = rng.uniform(-10, 10, 100_000)
    gaps = -15.0 * q + 50.0 + noise
    dist = GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0)
    assert stats.kstest(gaps, dist.cdf).pvalue > 1e-3
    assert (
        dist.low_m <= gaps.min() < dist.low_m + 0.3
        and dist.high_m - 0.3 < gaps.max() <= dist.high_m
    )


@settings(max_examples=100)
@given(wa=st.floats(0, 40), wb=st.floats(0, 40), u=st.floats(0, 1))
def test_ppf_inverts_cdf(wa: float, wb: float, u: float) -> None:
    dist = GapDistribution(20.0, wa, wb)
    x = float(dist.ppf(u))
    assert dist.low_m - 1e-9 <= x <= dist.high_m + 1e-9
    if wa + wb > 1e-6:
        assert float(dist.cdf(x)) == pytest.approx(u, abs=1e-7)


@settings(max_examples=100)
@given(lower=st.floats(0, 100), u=st.floats(0, 0.999999))
def test_truncated_draws_stay_above_the_bound_and_in_the_support(lower: float, u: float) -> None:
    dist = GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0)
    x = float(dist.sample_above(lower, np.array([u]))[0])
    assert x >= lower and (x <= dist.high_m + 1e-9 or lower > dist.high_m)


def test_truncated_draws_follow_the_conditional_distribution() -> None:
    dist = GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0)
    draws = dist.sample_above(55.0, np.random.default_rng(1).random(20_000))
    conditional = lambda x: (dist.cdf(x) - dist.cdf(55.0)) / (1 - dist.cdf(55.0))  # noqa: E731
    assert stats.kstest(draws, conditional).pvalue > 1e-3


# -------------------------------------------------------------------------- prediction models
def _spec(**changes):  # type: ignore[no-untyped-def]
    return dataclasses.replace(sample_episode(0, 3, SCENARIO, AGG), **changes)


def test_oracle_tells_the_true_probabilities_and_a_conservative_support() -> None:
    spec = _spec(route_probs=(0.1, 0.6, 0.3))
    p = build_prediction(spec, SCENARIO, PredictionConfig())
    assert p.probs == pytest.approx([0.1, 0.6, 0.3])
    assert (p.gap.low_m, p.gap.high_m) == pytest.approx(
        (SCENARIO.lc_gap_min_m, SCENARIO.lc_gap_max_m)
    )


def test_uniform_and_noisy_probabilities() -> None:
    spec = _spec(route_probs=(0.0, 0.8, 0.2))
    uniform = build_prediction(spec, SCENARIO, PredictionConfig(name="uniform"))
    noisy = build_prediction(spec, SCENARIO, PredictionConfig(name="noisy", prob_noise_sigma=0.5))
    assert uniform.probs == pytest.approx([1 / 3] * 3)
    assert noisy.probs.sum() == pytest.approx(1.0) and noisy.probs[0] == 0.0
    assert not np.allclose(noisy.probs, [0.0, 0.8, 0.2])
    again = build_prediction(spec, SCENARIO, PredictionConfig(name="noisy", prob_noise_sigma=0.5))
    np.testing.assert_array_equal(noisy.probs, again.probs)  # drawn from (seed, episode)


def test_told_aggressiveness_narrows_the_support_around_the_truth() -> None:
    spec = _spec()
    told = build_prediction(spec, SCENARIO, PredictionConfig(), told_q_a=spec.q_a)
    generic = build_prediction(spec, SCENARIO, PredictionConfig())
    assert told.gap.high_m - told.gap.low_m == pytest.approx(2 * SCENARIO.lc_noise_halfwidth_m)
    assert (
        generic.gap.low_m
        <= told.gap.low_m
        <= min(spec.lc_gaps_m)
        <= max(spec.lc_gaps_m)
        <= told.gap.high_m
    )


def test_overconfident_support_is_narrower_than_the_truth() -> None:
    p = build_prediction(
        _spec(), SCENARIO, PredictionConfig(name="overconfident", support_scale=0.2)
    )
    assert p.gap.high_m - p.gap.low_m == pytest.approx(
        0.2 * (SCENARIO.lc_gap_max_m - SCENARIO.lc_gap_min_m)
    )


def test_validate_rejects_bad_probabilities() -> None:
    gap = GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="sum to 1"):
        Prediction(np.array([0.5, 0.2, 0.2]), gap, 100.0, 350.0).validate()
    with pytest.raises(ValueError, match="shape"):
        Prediction(np.array([0.5, 0.5]), gap, 100.0, 350.0).validate()


SHARE = st.floats(-1e3, 1e3) | st.floats(-0.1, 1.1) | st.sampled_from([np.nan, np.inf, -np.inf])


@settings(max_examples=400)
@given(
    shares=st.lists(SHARE, min_size=3, max_size=3),
    sum_excess=st.none() | st.floats(-3e-5, 3e-5),
)
def test_validate_accepts_exactly_numpys_probability_vectors(
    shares: list[float], sum_excess: float | None
) -> None:
    """validate's checks in Python floats accept what numpy's isfinite, < 0 and isclose(sum, 1) accept;
    ``sum_excess`` rescales the shares to sum to 1 + it (across isclose's tolerance)."""
    probs = np.array(shares)
    with np.errstate(all="ignore"):
        if sum_excess is not None and np.all(np.isfinite(probs)) and probs.sum() > 0:
            probs = probs / probs.sum() * (1.0 + sum_excess)
    gap = GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0)
    with np.errstate(all="ignore"):
        numpy_accepts = bool(
            np.all(np.isfinite(probs)) and not np.any(probs < 0) and np.isclose(probs.sum(), 1.0)
        )
    try:
        Prediction(probs, gap, 100.0, 350.0).validate()
        accepted = True
    except ValueError:
        accepted = False
    assert accepted == numpy_accepts


def test_a_models_stream_is_its_vehicles_prediction_stream_made_once() -> None:
    """PredictionInput.rng: S's is SeedSequence([seed, K, PREDICTION_STREAM]), vehicle j's adds j; made on
    first use and the same generator after."""
    spec = _spec()
    for vehicle, key in ((1, [0, 3, PREDICTION_STREAM]), (3, [0, 3, PREDICTION_STREAM, 3])):
        seen = PredictionInput.of(spec, SCENARIO, None, vehicle=1)
        seen = dataclasses.replace(seen, vehicle=vehicle)
        expected = np.random.default_rng(np.random.SeedSequence(key)).random(4)
        assert seen.rng is seen.rng
        assert np.array_equal(seen.rng.random(4), expected)


# ------------------------------------------------------------------------------------- Adapt
PRIOR = Prediction(
    np.array([0.5, 0.3, 0.2]), GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0), 150.0, 350.0
)


def _state(k: int, s_d: float, lane: int) -> State:
    return State(
        step=k,
        ego_d=100.0,
        ego_v=25.0,
        ego_lane=2,
        s_d=s_d,
        s_v=25.0,
        s_lane=lane,
        s_indicating_right=True,
    )


def _feed(history: list[tuple[float, int]]):  # type: ignore[no-untyped-def]
    tracker = PredictionTracker(PRIOR)
    adapted = [tracker.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)]
    return tracker, adapted


def test_lane_0_keeps_every_route_and_the_prior() -> None:
    _, adapted = _feed([(150.0 + 2.5 * k, 0) for k in range(5)])
    assert adapted[-1].feasible.all()
    np.testing.assert_allclose(adapted[-1].probs, PRIOR.probs)
    assert adapted[-1].entry_low_m == pytest.approx(150.0 + 2 * PRIOR.gap.low_m)


def test_fig3_story_route_1_drops_in_lane_2_and_route_3_alone_on_the_ramp() -> None:
    history = [(150.0 + 2.5 * k, 0) for k in range(20)] + [(200.0 + 2.5 * k, 1) for k in range(20)]
    history += [(250.0 + 2.5 * k, 2) for k in range(30)] + [(352.0 + 2.5 * k, 3) for k in range(5)]
    _, adapted = _feed(history)
    in_lane_2, on_ramp = adapted[45], adapted[-1]
    assert list(in_lane_2.feasible) == [False, True, True] and in_lane_2.in_ego_lane
    assert in_lane_2.probs == pytest.approx([0.0, 0.3 / 0.5, 0.2 / 0.5])
    assert list(on_ramp.feasible) == [False, False, True] and on_ramp.probs == pytest.approx(
        [0, 0, 1]
    )


def test_route_3_drops_when_s_stays_in_lane_2_past_the_ramp() -> None:
    history = [(150.0 + 2.5 * k, 0) for k in range(20)] + [(200.0 + 2.5 * k, 1) for k in range(20)]
    history += [(250.0 + 2.5 * k, 2) for k in range(50)]  # reaches 372 m > 350 m in lane 2
    _, adapted = _feed(history)
    assert list(adapted[-1].feasible) == [False, True, False]


def test_lingering_in_lane_1_raises_route_1_then_rules_out_routes_2_and_3() -> None:
    history = [(150.0 + 2.5 * k, 0) for k in range(16)]  # first change seen at the 17th state
    history += [(190.0 + 2.5 * k, 1) for k in range(40)]
    _, adapted = _feed(history)
    p1 = [a.probs[0] for a in adapted[17:]]
    # monotone: no second change is evidence for route 1
    assert all(b >= a - 1e-12 for a, b in zip(p1, p1[1:]))
    last_second = adapted[17].entry_high_m
    after = next(a for a, (d, _) in zip(adapted[17:], history[16:]) if d >= last_second)
    assert list(after.feasible) == [True, False, False] and after.probs[0] == 1.0


def test_adapted_probabilities_are_bayes_posteriors() -> None:
    """Monte Carlo of the prediction's own model: P(route 1 | d_lc^1 in (a, b], no second change by x)."""
    rng = np.random.default_rng(5)
    n = 400_000
    routes = rng.choice(3, size=n, p=PRIOR.probs)
    gaps = PRIOR.gap.ppf(rng.random((n, 2)))
    first = PRIOR.lc0_m + gaps[:, 0]
    a, b, x = 195.0, 197.5, 240.0
    keep = (first > a) & (first <= b) & ((routes == 0) | (first + gaps[:, 1] > x))
    empirical = np.bincount(routes[keep], minlength=3) / keep.sum()
    tracker = PredictionTracker(PRIOR)
    tracker._first_change = (a, b)
    tracker._previous_d = [x, x - 2.5]
    tracker._previous_lane = 1
    adapted = tracker.update(_state(30, x + 2.5, 1))
    np.testing.assert_allclose(adapted.probs, empirical, atol=0.01)


def test_inconsistent_history_falls_back_to_s_entering_now() -> None:
    narrow = Prediction(np.array([0.5, 0.5, 0.0]), GapDistribution(49.0, 0.0, 2.0), 150.0, 350.0)
    tracker = PredictionTracker(narrow)
    for k in range(40):  # S stays in lane 0 far past the predicted first change (at most 201 m)
        adapted = tracker.update(_state(k, 150.0 + 2.5 * k, 0))
    assert not adapted.consistent
    assert adapted.conflict_routes.any() and adapted.entry_low_m == -np.inf


def test_route_3_stays_possible_in_lane_2_until_s_reaches_the_diverge_point() -> None:
    """Route 3 leaves lane 2 for the ramp in the step S reaches the diverge point (d_S >= diverge), so S
    seen in lane 2 exactly there is not on route 3; a hair before it, it may still be."""
    before = PredictionTracker(PRIOR).update(_state(0, np.nextafter(PRIOR.diverge_m, 0.0), 2))
    at = PredictionTracker(PRIOR).update(_state(0, PRIOR.diverge_m, 2))
    assert list(before.feasible) == [False, True, True]
    assert list(at.feasible) == [False, True, False] and at.probs == pytest.approx([0, 1, 0])


def test_the_conflict_routes_are_the_feasible_ones_of_routes_2_and_3() -> None:
    _, adapted = _feed([(150.0 + 2.5 * k, 0) for k in range(3)])
    assert list(adapted[-1].conflict_routes) == [False, True, True]
    only_route_3 = Prediction(np.array([0.0, 0.0, 1.0]), PRIOR.gap, 150.0, 350.0)
    seen = PredictionTracker(only_route_3).update(_state(0, 150.0, 0))
    assert list(seen.conflict_routes) == [False, False, True] and seen.entry_is_uncertain


def test_routes_with_no_weight_left_share_the_probability_equally() -> None:
    """Routes 2 and 3 alone in the prior, S in lane 1 just short of the last possible second change: every
    midpoint of the first change's interval has its second change behind S (likelihood 0), yet both routes
    stay feasible, so their probability is shared equally (and sums to 1)."""
    two_routes = Prediction(np.array([0.0, 0.5, 0.5]), PRIOR.gap, 150.0, 350.0)
    low, high = 195.0, 197.5  # the first change's interval
    last_second = high + PRIOR.gap.high_m
    last_node = low + 0.9 * (high - low)  # the last of Adapt's five midpoints
    x_prev = 0.5 * (last_node + PRIOR.gap.high_m + last_second)  # between them
    tracker = PredictionTracker(two_routes)
    tracker._first_change = (low, high)
    tracker._previous_d = [x_prev, x_prev - 2.5]
    tracker._previous_lane = 1
    adapted = tracker.update(_state(40, x_prev + 2.5, 1))
    assert adapted.consistent and list(adapted.feasible) == [False, True, True]
    assert list(adapted.probs) == [0.0, 0.5, 0.5]


def test_adapt_narrows_s_speed_box_from_the_second_state_on() -> None:
    """prediction.adapt_s_speed: the first state has no speed before it, so the box stays the prior's; each
    later state narrows it to the parameters consistent with S's observed acceleration, truth inside."""
    scenario = SCENARIO
    prior_box = SpeedBox(0.1, 2.0, 0.5, 3.0)
    gain, accel_max = 0.5, 2.0  # the truth, inside the box
    prediction = dataclasses.replace(
        PRIOR,
        s_speed_box=prior_box,
        s_speed_narrowing=SpeedNarrowing.of(scenario, 0.01),
    )
    tracker = PredictionTracker(prediction)
    s_v, boxes = 20.0, []
    for k in range(3):
        boxes.append(tracker.update(_state(k, 150.0 + 2.5 * k, 0)._replace(s_v=s_v)).s_box)
        accel = min(
            max(gain * (scenario.desired_speed - s_v), scenario.s_accel_min_mps2), accel_max
        )
        s_v += accel * scenario.step_s
    assert boxes[0] == prior_box
    assert boxes[1] != prior_box and boxes[2] is not None
    for box in boxes[1:]:
        assert box is not None and box.contains(gain, accel_max)
        assert prior_box.gain_low_per_s <= box.gain_low_per_s <= box.gain_high_per_s <= 2.0


@pytest.mark.parametrize("told", [False, True])
def test_supports_contain_the_true_entry_point_along_real_trajectories(told: bool) -> None:
    """Conservativeness (paper Eq. 5) of oracle and +agg predictions, step by step, over many episodes."""
    sim = KinematicSimulator(SCENARIO)
    for episode in range(150):
        spec = sample_episode(11, episode, SCENARIO, AGG)
        prediction = build_prediction(
            spec, SCENARIO, PredictionConfig(), told_q_a=spec.q_a if told else None
        )
        tracker, driver = PredictionTracker(prediction), SurroundingDriver(spec, SCENARIO)
        state = sim.reset(spec)
        true_entry = spec.lane_change_points_m[1]
        for _ in range(SCENARIO.n_steps):
            adapted = tracker.update(state)
            assert adapted.consistent and adapted.feasible[spec.route - 1]
            if spec.route > 1 and state.s_lane < 2:
                assert adapted.entry_low_m <= true_entry <= adapted.entry_high_m
                draws = tracker.sample_entry_points(
                    adapted, np.random.default_rng(episode).random((20, 2))
                )
                assert np.all(
                    (draws >= adapted.entry_low_m - 1e-9) & (draws <= adapted.entry_high_m + 1e-9)
                )
            accel, lane = driver.act(state)
            state = sim.step(0.0, bounded_accel(state.s_v, accel, SCENARIO.step_s), lane)


def test_forgetting_the_first_change_widens_the_entry_support_to_the_unadapted_one() -> None:
    """prediction.adapt_first_change=false: Traj and Adapt use f_i for the first change, not where it was seen."""
    history = [(150.0 + 2.5 * k, 0) for k in range(16)] + [(190.0 + 2.5 * k, 1) for k in range(4)]
    remembering, adapted = _feed(history)
    forgetting = PredictionTracker(dataclasses.replace(PRIOR, uses_first_change=False))
    forgot = [forgetting.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)]
    seen, unseen = adapted[-1], forgot[-1]
    assert seen.first_change_m == (185.0, 187.5) and unseen.first_change_m is None
    gap = PRIOR.gap
    # the first change anywhere in f_1
    assert unseen.entry_high_m == pytest.approx(PRIOR.lc0_m + 2 * gap.high_m)
    assert (
        seen.entry_high_m == pytest.approx(187.5 + gap.high_m)
        and seen.entry_high_m < unseen.entry_high_m
    )
    uniforms = np.random.default_rng(3).random((2000, 2))
    narrow, wide = (
        remembering.sample_entry_points(seen, uniforms),
        forgetting.sample_entry_points(unseen, uniforms),
    )
    assert narrow.min() >= seen.entry_low_m - 1e-9 and narrow.max() <= seen.entry_high_m + 1e-9
    assert wide.max() > seen.entry_high_m and wide.max() <= unseen.entry_high_m + 1e-9
    assert (wide > history[-1][0] - 2.5).all()  # still beyond d_S(k-1): no second change yet


def test_only_remembering_the_first_change_keeps_the_entry_support_nested_step_to_step() -> None:
    """Theorem 3.1's step-to-step argument needs each step's union inside the last one. Remembered, the first
    change narrows the entry support; forgotten, its low end falls back below the last step's when S is seen
    in lane 1 (why the default remembers, and why the literal reading can leave SPAP without a safe action)."""
    history = [(150.0 + 2.5 * k, 0) for k in range(16)] + [(190.0 + 2.5 * k, 1) for k in range(4)]
    _, adapted = _feed(history)
    forgetting = PredictionTracker(dataclasses.replace(PRIOR, uses_first_change=False))
    forgot = [forgetting.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)]
    for steps in (adapted, forgot):
        assert steps[15].entry_low_m == adapted[15].entry_low_m  # the same before the change
    assert (
        adapted[16].entry_low_m >= adapted[15].entry_low_m
        and adapted[16].entry_high_m <= adapted[15].entry_high_m
    )
    assert forgot[16].entry_low_m < forgot[15].entry_low_m


@pytest.mark.sumo
@pytest.mark.parametrize("planner", ["spap", "mpc"])
def test_forgetting_the_first_change_changes_the_planners_decisions(planner: str) -> None:
    from spap.sweep.runner import run_sweep
    from tests.conftest import SMOKE, typed

    runs = [
        run_sweep(
            typed(
                overrides=[
                    SMOKE,
                    f"planner={planner}",
                    "episodes=16",
                    "aggressiveness=aggressive",
                    f"prediction.adapt_first_change={flag}",
                ]
            )
        )
        for flag in ("true", "false")
    ]
    assert list(runs[0]["episode"]) == list(runs[1]["episode"]) == list(range(16))
    assert (runs[0]["average_speed"] != runs[1]["average_speed"]).any()
    assert (
        runs[0]["fallback_steps"] == 0
    ).all()  # remembered: a safe action at every step (Theorem 3.1)


@settings(max_examples=200)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(0, 5))
def test_shared_q_narrows_the_second_gap_and_keeps_the_truth_inside(
    q_a: float, u1: float, u2: float, seen_width_m: float
) -> None:
    """prediction=shared_q: once the first gap is seen (within an interval, as Adapt sees it), the second gap's
    support is Eq. 8 over the q_a that gap allows: inside the independent support, and holding the truth."""
    d_a, d_c, w = -15.0, 50.0, 10.0
    first, second = d_a * q_a + d_c + w * u1, d_a * q_a + d_c + w * u2
    shared = dataclasses.replace(PRIOR, shared_q_eq8=(d_a, d_c, w, -1.0, 1.0))
    narrowed = shared.second_gap(first - seen_width_m, first)
    assert narrowed.low_m - 1e-9 <= second <= narrowed.high_m + 1e-9
    assert PRIOR.gap.low_m - 1e-9 <= narrowed.low_m and narrowed.high_m <= PRIOR.gap.high_m + 1e-9
    # at most what the first gap leaves open
    assert narrowed.high_m - narrowed.low_m <= seen_width_m + 4 * w + 1e-9
    # independent gaps: nothing narrows
    assert PRIOR.second_gap(first - seen_width_m, first) == PRIOR.gap


def test_shared_q_prediction_tells_adapt_a_narrower_entry_once_the_first_change_is_seen() -> None:
    history = [(150.0 + 2.5 * k, 0) for k in range(16)] + [(190.0 + 2.5 * k, 1) for k in range(4)]
    _, independent = _feed(history)
    gap = PRIOR.gap
    tracker = PredictionTracker(
        dataclasses.replace(PRIOR, shared_q_eq8=(-15.0, 50.0, 10.0, -1.0, 1.0))
    )
    shared = [tracker.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)]
    assert shared[15].entry_high_m == independent[15].entry_high_m  # lane 0: the same
    assert (
        shared[-1].entry_high_m < independent[-1].entry_high_m == pytest.approx(187.5 + gap.high_m)
    )
