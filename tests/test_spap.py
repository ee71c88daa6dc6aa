"""SPAP's vectorised Algorithms 2-3 against a plain reference, and its behaviour on hand-built cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spap.episode.simulate import make_context, run_episode
from spap.planners.base import build_planner
from spap.planners.rollout import EgoRolloutModel, action_grid, s_trajectory
from spap.planners.safety import ROUNDING_MARGIN_M
from spap.planners.spap import SpapEvaluator
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.spec import sample_episode
from spap.scenario.state import State
from spap.sim.kinematic import KinematicSimulator
from tests.conftest import typed
from tests.reference_spap import (
    ego_path_by_steps,
    reference_adaptive_reward,
    reference_evaluate,
    reference_recourse_reward,
    s_path_by_steps,
)
from tests.strategies import adapted_prediction

SCENARIO = typed(overrides=["scenario.ego_accel_max_mps2=2.0"]).scenario
ACTIONS = action_grid(-6.0, 2.0, 2.0)  # 5 actions keep the reference's loops short
STEPS = 30
REWARD_STEPS = 12
DIVERGE_M = 350.0


@st.composite
def decision_inputs(draw):  # type: ignore[no-untyped-def]
    ego_d = 100.0
    s_d = ego_d + draw(st.floats(-40, 60))
    lane = draw(st.sampled_from([0, 1, 2, 3]))
    state = State(
        step=5,
        ego_d=ego_d,
        ego_v=draw(st.floats(0, 30)),
        ego_lane=2,
        s_d=s_d,
        s_v=draw(st.floats(0, 30)),
        s_lane=lane,
        s_indicating_right=True,
    )
    low = s_d + draw(st.floats(-5, 60))
    # per-action samples (Alg. 3 per a_t) or shared
    shape = (len(ACTIONS), 3) if draw(st.booleans()) else (4,)
    entries = low + np.array(
        draw(st.lists(st.floats(0, 40), min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
    ).reshape(shape)
    adapted = adapted_prediction(draw, state, low, entries)
    return state, adapted, entries


def reference_decision(
    state: State, adapted: AdaptedPrediction, entries: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plain reference's (safe, MinGap, Omega) of one decision in this module's setting."""
    return reference_evaluate(
        state,
        adapted,
        entries,
        ACTIONS,
        SCENARIO,
        STEPS,
        SCENARIO.min_gap_m,
        DIVERGE_M,
        REWARD_STEPS,
    )


@settings(max_examples=150)
@given(decision_inputs())
def test_vectorised_safety_eval_and_expected_reward_equal_the_reference(inputs) -> None:  # type: ignore[no-untyped-def]
    state, adapted, entries = inputs
    evaluator = SpapEvaluator(SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, REWARD_STEPS)
    got = evaluator.evaluate(state, adapted, entries, DIVERGE_M)
    safe, min_gap, reward = reference_decision(state, adapted, entries)
    np.testing.assert_array_equal(got.safe, safe)
    np.testing.assert_allclose(got.min_gap_m, min_gap, atol=1e-6)
    np.testing.assert_allclose(got.expected_reward, reward, atol=1e-6)


@settings(max_examples=40)
@given(decision_inputs(), st.integers(0, 2**32 - 1))
def test_each_action_is_rewarded_on_its_own_samples(inputs, seed: int) -> None:  # type: ignore[no-untyped-def]
    """Alg. 1 calls Alg. 3 per action: row a of (A, N) samples drives action a's reward and nothing else."""
    state, adapted, _ = inputs
    draws = np.random.default_rng(seed).uniform(0.0, 40.0, (len(ACTIONS), 3))
    entries = adapted.entry_low_m + draws
    evaluator = SpapEvaluator(SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, REWARD_STEPS)
    per_action = evaluator.evaluate(state, adapted, entries, DIVERGE_M).expected_reward
    for a in range(len(ACTIONS)):
        alone = evaluator.evaluate(state, adapted, entries[a], DIVERGE_M).expected_reward[a]
        assert per_action[a] == pytest.approx(alone, abs=1e-12)


@pytest.mark.parametrize("per_action", [True, False])
def test_spap_draws_a_sample_set_per_action_unless_told_to_share(per_action: bool) -> None:
    cfg = typed(overrides=["planner=spap", f"planner.samples_per_action={str(per_action).lower()}"])
    planner = build_planner(cfg.planner, cfg.scenario)
    shapes = []
    evaluate = planner.evaluator.evaluate

    def spy(state, adapted, entries, *rest):  # type: ignore[no-untyped-def]
        shapes.append(entries.shape)
        return evaluate(state, adapted, entries, *rest)

    planner.evaluator.evaluate = spy  # type: ignore[method-assign]
    spec = _spec(2)
    run_episode(
        spec,
        planner,
        KinematicSimulator(cfg.scenario),
        cfg.scenario,
        make_context(spec, planner, cfg.scenario, cfg.prediction),
    )
    n, actions = cfg.planner.n_samples, len(planner.actions)
    assert set(shapes) == {(actions, n) if per_action else (n,)}


def _run(planner_name: str, spec, *overrides: str):  # type: ignore[no-untyped-def]
    cfg = typed(overrides=[f"planner={planner_name}", *overrides])
    planner = build_planner(cfg.planner, cfg.scenario)
    ctx = make_context(spec, planner, cfg.scenario, cfg.prediction)
    return planner, run_episode(
        spec, planner, KinematicSimulator(cfg.scenario), cfg.scenario, ctx, keep_trace=True
    )


def _spec(route: int, episode: int = 0):  # type: ignore[no-untyped-def]
    probs = ",".join("1" if r == route else "0" for r in (1, 2, 3))
    cfg = typed(overrides=[f"scenario.route_probs=[{probs}]"])
    return sample_episode(0, episode, cfg.scenario, cfg.aggressiveness)


@pytest.mark.parametrize("planner", ["spap", "spap_agg"])
def test_no_entry_draw_falls_below_its_bound_nor_lies_within_a_skipped_reward_horizon(
    planner: str,
) -> None:
    """SPAP skips a step's draws when even the lowest possible entry point lies past S's last position in the
    reward horizon: over real episodes (both lanes before S's entry), every draw is at or above that bound, so
    a skipped step's samples would all have entered after the horizon."""
    cfg = typed(overrides=[f"planner={planner}"])
    spap = build_planner(cfg.planner, cfg.scenario)
    counts = {"drawn": 0, "skipped": 0, "middle lane": 0}

    def check(state: State, _accel: float, planner_) -> None:  # type: ignore[no-untyped-def]
        adapted, tracker = planner_.last_decision.adapted, planner_.tracker
        if adapted is None or not adapted.entry_is_uncertain:
            return
        full = tracker.sample_entry_points(
            adapted, np.random.default_rng(state.step).random((400, 2))
        )
        lowest = tracker.lowest_entry_m(adapted)
        assert np.all(full >= lowest)
        conflict = planner_.evaluator.safety.conflict(state, adapted, tracker.prediction.diverge_m)
        beyond = planner_.evaluator.entries_beyond_m(conflict)
        counts["skipped" if lowest > beyond else "drawn"] += 1
        counts["middle lane"] += state.s_lane == 1

    for episode in range(6):
        spec = _spec(2, episode)
        context = make_context(spec, spap, cfg.scenario, cfg.prediction)
        run_episode(
            spec, spap, KinematicSimulator(cfg.scenario), cfg.scenario, context, on_step=check
        )
    assert all(counts.values()), counts  # both kinds of step, in both lanes


def test_certain_route_1_lets_spap_accelerate_to_the_limit() -> None:
    _, result = _run("spap", _spec(1))
    assert result.metrics["safe"] and result.metrics["final_speed"] == pytest.approx(30.0)
    assert result.trace["ego_accel"][0] == pytest.approx(typed().scenario.ego_accel_max_mps2)


def test_same_episode_same_decisions() -> None:
    spec = _spec(2, episode=4)
    a = _run("spap", spec)[1].trace["ego_accel"]
    b = _run("spap", spec)[1].trace["ego_accel"]
    np.testing.assert_array_equal(a, b)


def test_spap_decision_time_is_recorded_for_every_step() -> None:
    planner, result = _run("spap", _spec(3))
    assert planner.decision_times_s.shape == (SCENARIO.n_steps,)
    assert result.metrics["plan_time_mean_s"] > 0


def test_agg_planner_requires_aggressiveness_and_plain_one_does_not_get_it() -> None:
    spec = _spec(2)
    cfg = typed(overrides=["planner=spap_agg"])
    agg = build_planner(cfg.planner, cfg.scenario)
    assert make_context(spec, agg, cfg.scenario, cfg.prediction).told_q_a == spec.q_a
    plain = build_planner(typed(overrides=["planner=spap"]).planner, cfg.scenario)
    assert make_context(spec, plain, cfg.scenario, cfg.prediction).told_q_a is None
    from spap.planners.base import EpisodeContext

    with pytest.raises(ValueError, match="aggressiveness"):
        agg.reset(EpisodeContext(seed=0, episode=0, prediction=object()))
    with pytest.raises(ValueError, match="prediction"):
        plain.reset(EpisodeContext(seed=0, episode=0))


def test_bad_action_step_is_a_config_error() -> None:
    from spap.errors import ConfigError

    with pytest.raises(ConfigError, match="accel_step_mps2"):
        action_grid(-6.0, 2.5, 0.7)


def test_knowing_route_2_for_sure_is_worth_at_least_as_much_as_guessing() -> None:
    """Route 2 certain (oracle) vs p = 1/3 each (uniform) on the same S: both safe; the oracle is no slower."""
    speeds = {}
    for name in ("oracle", "uniform"):
        runs = [
            _run("spap", _spec(2, episode=k), f"prediction={name}")[1].metrics for k in range(6)
        ]
        assert all(m["safe"] for m in runs)
        speeds[name] = np.mean([m["average_speed"] for m in runs])
    assert speeds["oracle"] >= speeds["uniform"] - 0.05


def test_conflict_only_past_the_horizon_reports_a_capped_min_gap() -> None:
    """Found by the reference comparison: S stopped behind E, its entry point out of reach within the horizon."""
    state = State(
        step=5,
        ego_d=100.0,
        ego_v=22.0,
        ego_lane=2,
        s_d=65.0,
        s_v=0.0,
        s_lane=0,
        s_indicating_right=True,
    )
    adapted = AdaptedPrediction(
        probs=np.array([0.0, 1.0, 0.0]),
        feasible=np.array([False, True, False]),
        in_ego_lane=False,
        entry_low_m=74.0,
        entry_high_m=74.0,
        consistent=False,
        first_change_m=None,
        previous_s_d_m=62.5,
    )
    entries = np.full(4, 74.0)
    got = SpapEvaluator(SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, REWARD_STEPS).evaluate(
        state, adapted, entries, DIVERGE_M
    )
    _, min_gap, _ = reference_decision(state, adapted, entries)
    assert got.min_gap_m.max() <= 100.0
    np.testing.assert_allclose(got.min_gap_m, min_gap, atol=1e-6)


@settings(max_examples=60)
@given(st.floats(-50, 500), st.floats(0, 35), st.floats(0, 30))
def test_compiled_rollouts_follow_the_step_by_step_dynamics(
    s_d: float, s_v: float, ego_v: float
) -> None:
    """S's path is bit-identical to stepping the simulator's dynamics; the ego's closed form matches them."""
    state = State(
        step=0,
        ego_d=0.0,
        ego_v=ego_v,
        ego_lane=2,
        s_d=s_d,
        s_v=s_v,
        s_lane=1,
        s_indicating_right=False,
    )
    got_d, got_v = s_trajectory(s_d, s_v, SCENARIO, STEPS)
    want_d, want_v = s_path_by_steps(state, SCENARIO, STEPS)
    np.testing.assert_array_equal(got_d, want_d)
    np.testing.assert_array_equal(got_v, want_v)
    rollouts = EgoRolloutModel(ACTIONS, ACTIONS, SCENARIO, STEPS)(ego_v)
    for i, a in enumerate(ACTIONS):
        for j, f in enumerate(ACTIONS):
            d, v = ego_path_by_steps(state, a, f, SCENARIO, STEPS)
            np.testing.assert_allclose(rollouts.positions_m[:, i, j], d, atol=1e-9)
            np.testing.assert_allclose(rollouts.speeds_mps[:, i, j], v, atol=1e-12)
            assert rollouts.reward[i, j] == pytest.approx(sum(v), abs=1e-9)


@settings(max_examples=80)
@given(
    decision_inputs(),
    st.sampled_from([REWARD_STEPS, STEPS]),
    st.sampled_from(["adaptive", "recourse"]),
)
def test_reward_models_that_reveal_samples_equal_their_loop_by_loop_references(
    inputs,
    reward_steps: int,  # type: ignore[no-untyped-def]
    model: str,
) -> None:
    """With the full horizon as reward horizon, most reveals fall inside it (so the switches are exercised)."""
    state, adapted, entries = inputs
    evaluator = SpapEvaluator(
        SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, reward_steps, reward_model=model
    )
    got = evaluator.evaluate(state, adapted, entries, DIVERGE_M)
    reference = reference_adaptive_reward if model == "adaptive" else reference_recourse_reward
    # the planner's "safe": a gap above the threshold by 1e-9 m
    limit = SCENARIO.min_gap_m + ROUNDING_MARGIN_M
    want = reference(
        state, adapted, entries, ACTIONS, SCENARIO, STEPS, limit, DIVERGE_M, reward_steps
    )
    np.testing.assert_allclose(got.expected_reward, want, atol=1e-6)
    sampled = SpapEvaluator(SCENARIO, ACTIONS, STEPS, SCENARIO.min_gap_m, reward_steps).evaluate(
        state, adapted, entries, DIVERGE_M
    )
    # the reward model never changes SafetyEval
    np.testing.assert_array_equal(got.safe, sampled.safe)


# ------------------------------------------------------------------ the comfort term (ours, off by default)
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from spap.config.planners import SpapPlannerConfig  # noqa: E402
from spap.planners.safety import ConflictWindow  # noqa: E402
from spap.planners.spap import Evaluation, choose_action  # noqa: E402

COMFORT_ACTIONS = np.arange(-6.0, 2.51, 0.5)


def _comfort_config(weight: float) -> SpapPlannerConfig:
    return SpapPlannerConfig(
        _target_="spap.planners.spap.SpapPlanner",
        name="spap",
        display_name="SPAP",
        safety_threshold_m=SCENARIO.min_gap_m,
        comfort_weight_s=weight,
    )


@settings(max_examples=200)
@given(
    safe=st.lists(st.booleans(), min_size=len(COMFORT_ACTIONS), max_size=len(COMFORT_ACTIONS)),
    reward=st.lists(st.floats(0, 30), min_size=len(COMFORT_ACTIONS), max_size=len(COMFORT_ACTIONS)),
    weight=st.floats(0, 10),
    previous=st.sampled_from(list(COMFORT_ACTIONS)),
)
def test_the_comfort_term_only_chooses_among_the_safe_actions(
    safe: list[bool], reward: list[float], weight: float, previous: float
) -> None:
    evaluation = Evaluation(
        COMFORT_ACTIONS,
        np.array(safe),
        np.full(len(safe), 30.0),
        np.array(reward),
        ConflictWindow.none(10),
    )
    index, fallback = choose_action(evaluation, _comfort_config(weight), previous)
    assert fallback == (not any(safe))
    if any(safe):
        assert safe[
            index
        ]  # Theorem 3.1's step: the chosen action has a union-safe follow-up, whatever the weight
    if weight == 0:
        # off: Alg. 1 as written
        assert index == choose_action(evaluation, _comfort_config(0.0), None)[0]


def test_the_comfort_term_trades_speed_for_a_smaller_change() -> None:
    reward = 25.0 + 0.1 * COMFORT_ACTIONS  # the largest action is best by 0.1 (m/s) per (m/s^2)
    evaluation = Evaluation(
        COMFORT_ACTIONS,
        np.ones(len(COMFORT_ACTIONS), bool),
        np.full(len(COMFORT_ACTIONS), 30.0),
        reward,
        ConflictWindow.none(10),
    )
    assert COMFORT_ACTIONS[choose_action(evaluation, _comfort_config(0.0), -3.0)[0]] == 2.5
    # change costs less
    assert COMFORT_ACTIONS[choose_action(evaluation, _comfort_config(0.05), -3.0)[0]] == 2.5
    # change costs more
    assert COMFORT_ACTIONS[choose_action(evaluation, _comfort_config(0.2), -3.0)[0]] == -3.0
    # first step: nothing to keep
    assert COMFORT_ACTIONS[choose_action(evaluation, _comfort_config(0.2), None)[0]] == 2.5


@pytest.mark.parametrize("name", ["spap", "greedy", "mpc"])
def test_each_decision_leaves_typed_diagnostics_of_what_it_chose(name: str) -> None:
    """Recordings and the sampling check read ``Planner.diagnostics``: a Diagnostics whose chosen candidate
    (or plan) is the acceleration the planner returned (before the simulator applies it)."""
    from spap.planners.base import Diagnostics

    cfg = typed(overrides=[f"planner={name}"])
    planner = build_planner(cfg.planner, cfg.scenario)
    spec = _spec(2)
    seen: list[tuple[float, Diagnostics]] = []
    plan = planner.plan

    def spy(state):  # type: ignore[no-untyped-def]
        accel = plan(state)
        seen.append((accel, planner.diagnostics))
        return accel

    planner.plan = spy  # type: ignore[method-assign]
    run_episode(
        spec,
        planner,
        KinematicSimulator(cfg.scenario),
        cfg.scenario,
        make_context(spec, planner, cfg.scenario, cfg.prediction),
    )
    decided = [(a, d) for a, d in seen if np.isfinite(a)]
    assert decided and all(isinstance(d, Diagnostics) and d.adapted is not None for _, d in decided)
    for accel, d in decided:
        if d.plan is not None:  # MPC: the first step of the chosen (best) plan
            assert d.plans[0] is d.plan and d.plan.accels_mps2[0] == accel
        elif not d.fallback:
            assert d.evaluation.actions[d.index] == accel and d.evaluation.safe[d.index]


def test_a_plugins_dict_of_diagnostics_is_read_as_diagnostics() -> None:
    from spap.planners.base import Diagnostics

    read = Diagnostics.of(
        {"scalars": {"trust": 1.0}, "notes": "hello", "unknown": 3, "plans": [1, 2]}
    )
    assert read == Diagnostics(scalars={"trust": 1.0}, notes="hello", plans=(1, 2))
    assert Diagnostics.of(None) == Diagnostics() and Diagnostics.of(read) is read
