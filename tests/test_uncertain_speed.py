"""S's longitudinal parameters in a box (``scenario=uncertain_speed``): the draw, the envelope, Adapt's narrowing,
SafetyEval, MPC and ExpectedReward over the box, and the config's checks."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from spap.config.schema import ScenarioConfig
from spap.episode.simulate import simulate_episode
from spap.episode.worker import worker_simulator
from spap.errors import ConfigError
from spap.planners.base import build_planner
from spap.planners.fused import gaps_cannot_jump
from spap.planners.joint_reward import expected_reward_joint, sample_paths
from spap.planners.mpc import EgoQp
from spap.planners.rollout import action_grid, plan_path, s_envelope
from spap.planners.safety import SafetyEvaluator
from spap.planners.spap import SpapEvaluator
from spap.prediction.adapt import PredictionTracker
from spap.prediction.model import build_prediction
from spap.scenario.spec import sample_episode
from spap.scenario.speed_box import SpeedBox, SpeedNarrowing
from spap.scenario.state import State
from spap.scenario.surrounding import s_accel_mps2
from spap.sim.dynamics import ballistic_step, bounded_accel
from spap.sweep.runner import run_sweep
from tests.conftest import SMOKE, assert_no_results, assert_one_line_error, run_cli, typed
from tests.reference_spap import reference_joint_reward, s_path_by_steps
from tests.strategies import adapted_prediction

UNCERTAIN = typed(overrides=["planner=spap", "scenario=uncertain_speed"])
SCENARIO = UNCERTAIN.scenario
BOX = SpeedBox.of(SCENARIO)
GRID = action_grid(SCENARIO.ego_accel_min_mps2, SCENARIO.ego_accel_max_mps2, 0.5)
STEPS = 80
DIVERGE_M = 350.0


@st.composite
def boxes(draw) -> SpeedBox:  # type: ignore[no-untyped-def]
    """Any box the config accepts (gains up to 1 / step_s), sometimes a point."""
    k = sorted(draw(st.lists(st.floats(0.01, 1.0 / SCENARIO.step_s), min_size=2, max_size=2)))
    a = sorted(draw(st.lists(st.floats(0.05, 6.0), min_size=2, max_size=2)))
    if draw(st.booleans()):
        k, a = [k[0], k[0]], [a[0], a[0]]
    return SpeedBox(k[0], k[1], a[0], a[1])


@st.composite
def in_box(draw, box: SpeedBox) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """A parameter of the box: one of its corners or any point inside."""

    def side(lo: float, hi: float) -> float:
        return draw(st.one_of(st.just(lo), st.just(hi), st.floats(lo, hi)))

    return side(box.gain_low_per_s, box.gain_high_per_s), side(
        box.accel_max_low_mps2, box.accel_max_high_mps2
    )


def _one_step(s_v: float, gain: float, accel_max: float) -> float:
    """S's speed after one step with parameters (gain, accel_max), as the episode applies them."""
    accel = bounded_accel(s_v, s_accel_mps2(s_v, SCENARIO, gain, accel_max), SCENARIO.step_s)
    return ballistic_step(0.0, s_v, accel, SCENARIO.step_s)[1]


# ------------------------------------------------------------------------- the config and the draw
def test_the_uncertain_scenario_draws_s_parameters_from_their_own_stream() -> None:
    """Every other draw of an episode is the default scenario's; S's parameters are in the box and vary."""
    default = typed(overrides=["planner=spap"])
    drawn = [sample_episode(0, k, SCENARIO, UNCERTAIN.aggressiveness) for k in range(200)]
    for k, spec in enumerate(drawn[:50]):
        same = sample_episode(0, k, default.scenario, default.aggressiveness)
        assert (
            dataclasses.replace(
                spec,
                s_speed_gain_per_s=same.s_speed_gain_per_s,
                s_accel_max_mps2=same.s_accel_max_mps2,
            )
            == same
        )
        assert (same.s_speed_gain_per_s, same.s_accel_max_mps2) == (0.5, 2.0)
    gains = np.array([s.s_speed_gain_per_s for s in drawn])
    accels = np.array([s.s_accel_max_mps2 for s in drawn])
    assert all(BOX.contains(g, a) for g, a in zip(gains, accels))
    # spread over the box
    assert gains.min() < 0.5 < gains.max() and accels.min() < 1.0 and accels.max() > 2.5
    assert sample_episode(0, 7, SCENARIO, UNCERTAIN.aggressiveness) == drawn[7]


@pytest.mark.parametrize(
    "key, value, fragment",
    [
        ("scenario.s_speed_gain_box_per_s", "[0.5,12]", "at most 1 / step_s"),
        ("scenario.s_speed_gain_box_per_s", "[2,1]", "low <= high"),
        ("scenario.s_speed_gain_box_per_s", "[0,1]", "gains > 0"),
        ("scenario.s_accel_max_box_mps2", "[0,3]", "maximum accelerations > 0"),
        ("scenario.s_accel_max_box_mps2", "[1,2,3]", "a [low, high] pair"),
    ],
)
def test_a_box_where_the_envelope_is_not_exact_is_rejected(
    tmp_path, key: str, value: str, fragment: str
) -> None:
    run_dir = tmp_path / "run"
    result = run_cli(
        "pipelines.sweep",
        "planner=spap",
        "scenario=uncertain_speed",
        f"{key}={value}",
        SMOKE,
        f"hydra.run.dir={run_dir}",
    )
    assert_one_line_error(result, key, fragment)
    assert_no_results(run_dir)


def test_reward_models_that_assume_a_known_speed_are_rejected(tmp_path) -> None:
    run_dir = tmp_path / "run"
    result = run_cli(
        "pipelines.sweep",
        "planner=spap",
        "scenario=uncertain_speed",
        "planner.reward_model=recourse",
        SMOKE,
        f"hydra.run.dir={run_dir}",
    )
    assert_one_line_error(result, "planner.reward_model", "recourse", "sampled")
    assert_no_results(run_dir)


def test_a_prediction_that_misses_s_parameters_is_not_conservative() -> None:
    spec = sample_episode(0, 3, SCENARIO, UNCERTAIN.aggressiveness)
    prediction = build_prediction(spec, SCENARIO, UNCERTAIN.prediction)
    assert prediction.s_speed_box == BOX and prediction.covers(spec)
    narrow = SpeedBox(spec.s_speed_gain_per_s + 0.01, 2.0, 0.5, 3.0)
    assert not dataclasses.replace(prediction, s_speed_box=narrow).covers(spec)


# ------------------------------------------------------------------------------------ the envelope
@settings(max_examples=300)
@given(boxes(), st.floats(0.0, 32.0), st.data())
def test_every_parameter_of_the_box_stays_inside_the_corner_envelope(
    box: SpeedBox, s_v: float, data
) -> None:  # type: ignore[no-untyped-def]
    gain, accel_max = data.draw(in_box(box))
    envelope = s_envelope(200.0, s_v, box, SCENARIO, STEPS)
    d, v = s_path_by_steps(
        State(0, 0.0, 0.0, 2, 200.0, s_v, 0, False), SCENARIO, STEPS, gain, accel_max
    )
    slack = 1e-9
    assert np.all(envelope.d_low_m <= np.array(d) + slack) and np.all(
        np.array(d) <= envelope.d_high_m + slack
    )
    assert np.all(envelope.v_low_mps <= np.array(v) + slack) and np.all(
        np.array(v) <= envelope.v_high_mps + slack
    )
    side = np.sign(SCENARIO.desired_speed - s_v)  # S's speed never crosses v_d
    assert np.all(side * (SCENARIO.desired_speed - np.array(v)) >= -slack)


@settings(max_examples=300)
@given(boxes(), st.floats(0.0, 32.0), st.booleans(), st.data())
def test_the_adapted_envelope_at_the_next_step_lies_inside_the_current_one(
    box: SpeedBox, s_v: float, narrows: bool, data
) -> None:  # type: ignore[no-untyped-def]
    """From the next state (the truth, any parameter of the box) and the next box (narrowed from S's observed
    speed, or not), S's envelope is inside the one the planner used a step before (shifted by that step)."""
    gain, accel_max = data.draw(in_box(box))
    now = s_envelope(200.0, s_v, box, SCENARIO, STEPS + 1)
    accel = bounded_accel(s_v, s_accel_mps2(s_v, SCENARIO, gain, accel_max), SCENARIO.step_s)
    d1, v1 = ballistic_step(200.0, s_v, accel, SCENARIO.step_s)
    how = SpeedNarrowing.of(SCENARIO, 0.01)
    box_next = box.narrowed(s_v, v1, how) if narrows else box
    assert box_next.contains(gain, accel_max)  # the truth is never narrowed away
    later = s_envelope(d1, v1, box_next, SCENARIO, STEPS)
    slack = 1e-9
    assert np.all(later.d_low_m >= now.d_low_m[1:] - slack) and np.all(
        later.d_high_m <= now.d_high_m[1:] + slack
    )
    assert np.all(later.v_low_mps >= now.v_low_mps[1:] - slack)
    assert np.all(later.v_high_mps <= now.v_high_mps[1:] + slack)


def test_adapt_narrows_the_box_from_s_speed_only_when_asked() -> None:
    """Below v_d and not at a_max, one observed step pins S's gain (to the tolerance)."""
    spec = sample_episode(0, 1, SCENARIO, UNCERTAIN.aggressiveness)
    narrowing = typed(
        overrides=["planner=spap", "scenario=uncertain_speed", "prediction.adapt_s_speed=true"]
    )
    for config, narrows in ((UNCERTAIN, False), (narrowing, True)):
        tracker = PredictionTracker(build_prediction(spec, SCENARIO, config.prediction))
        s_v = 18.0
        boxes_seen = []
        for step in range(3):
            state = State(step, 100.0, 25.0, 2, 150.0 + step, s_v, 0, True)
            boxes_seen.append(tracker.update(state).s_box)
            s_v = _one_step(s_v, 0.3, 2.9)  # 0.3 x 7 = 2.1 m/s^2 < 2.9: the gain shows
        if not narrows:
            assert boxes_seen == [BOX] * 3
            continue
        assert boxes_seen[0] == BOX
        last = boxes_seen[-1]
        assert last.contains(0.3, 2.9) and last.gain_high_per_s - last.gain_low_per_s < 0.01
        assert last.accel_max_low_mps2 >= 2.0  # a_max is at least the acceleration seen


# ----------------------------------------------------------------------------- SafetyEval over the box
@st.composite
def decisions(draw):  # type: ignore[no-untyped-def]
    ego_d = 100.0
    s_d = ego_d + draw(st.floats(-60, 90))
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
    low = s_d + draw(st.floats(-5, 80))
    n_samples = draw(st.sampled_from([1, 7, 50]))
    shape = (len(GRID), n_samples) if draw(st.booleans()) else (1, n_samples)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    entries = low + rng.uniform(0, draw(st.floats(0, 60)), shape)
    box = draw(boxes())
    gains = box.gain_low_per_s + rng.uniform(0, 1, shape) * (
        box.gain_high_per_s - box.gain_low_per_s
    )
    accels = box.accel_max_low_mps2 + rng.uniform(0, 1, shape) * (
        box.accel_max_high_mps2 - box.accel_max_low_mps2
    )
    adapted = adapted_prediction(draw, state, low, entries)._replace(s_box=box)
    return state, adapted, entries, (gains, accels)


@settings(max_examples=150)
@given(decisions(), st.data())
def test_an_action_safe_against_the_envelope_is_safe_against_every_parameter(
    decision, data
) -> None:  # type: ignore[no-untyped-def]
    """SafetyEval over the box is conservative: a safe action (with its MinGap) stays safe when S's parameters
    are any one point of the box (a corner or inside), and the fused pass agrees with the numpy SafetyEval."""
    state, adapted, entries, params = decision
    evaluator = SpapEvaluator(SCENARIO, GRID, STEPS, SCENARIO.min_gap_m, 10)
    fused = evaluator.evaluate(state, adapted, entries, DIVERGE_M, params)
    plain = SafetyEvaluator(SCENARIO, GRID, STEPS, SCENARIO.min_gap_m, 10).evaluate(
        state, adapted, DIVERGE_M
    )
    np.testing.assert_array_equal(fused.safe, plain.safe)
    np.testing.assert_array_equal(fused.min_gap_m, plain.min_gap_m)
    gain, accel_max = data.draw(in_box(adapted.s_box))
    point = adapted._replace(s_box=SpeedBox(gain, gain, accel_max, accel_max))
    known = SafetyEvaluator(SCENARIO, GRID, STEPS, SCENARIO.min_gap_m, 10).evaluate(
        state, point, DIVERGE_M
    )
    assert np.all(known.safe[fused.safe])
    assert np.all(known.min_gap_m[fused.safe] >= fused.min_gap_m[fused.safe] - 1e-9)


@settings(max_examples=150)
@given(decisions(), st.sampled_from([4, 12]))
def test_the_joint_expected_reward_agrees_with_the_loop_by_loop_reference(
    decision, reward_steps: int
) -> None:  # type: ignore[no-untyped-def]
    state, adapted, entries, (gains, accels) = decision
    actions = action_grid(-6.0, 2.0, 2.0)
    rows = len(actions) if entries.shape[0] > 1 else 1
    entries, gains, accels = entries[:rows], gains[:rows], accels[:rows]
    got = SpapEvaluator(SCENARIO, actions, 30, SCENARIO.min_gap_m, reward_steps).evaluate(
        state, adapted, entries, DIVERGE_M, (gains, accels)
    )
    if adapted.s_box.is_point:
        return  # the known-speed path (test_fused.py); the joint model is checked against it below
    want = reference_joint_reward(
        state,
        adapted,
        entries if rows > 1 else entries[0],
        gains if rows > 1 else gains[0],
        accels if rows > 1 else accels[0],
        actions,
        SCENARIO,
        30,
        SCENARIO.min_gap_m,
        DIVERGE_M,
        reward_steps,
    )
    np.testing.assert_allclose(got.expected_reward, want, atol=1e-6)
    kept = SpapEvaluator(
        SCENARIO,
        actions,
        30,
        SCENARIO.min_gap_m,
        reward_steps,
        keep_samples=True,
        # the sampling check's per-sample values
    ).evaluate(state, adapted, entries, DIVERGE_M, (gains, accels))
    np.testing.assert_array_equal(kept.expected_reward, got.expected_reward)
    np.testing.assert_allclose(kept.reward_samples.mean(axis=1), got.expected_reward, atol=1e-9)


@settings(max_examples=150)
@given(decisions(), st.sampled_from([1, 10, 30]))
def test_with_a_point_box_the_joint_reward_is_the_known_speed_reward(
    decision, reward_steps: int
) -> None:  # type: ignore[no-untyped-def]
    """Every sample then has the same S: the joint kernel must give the fused known-speed pass's Omega, bit for bit."""
    state, adapted, entries, _ = decision
    box = adapted.s_box
    point = adapted._replace(
        s_box=SpeedBox(
            box.gain_low_per_s, box.gain_low_per_s, box.accel_max_low_mps2, box.accel_max_low_mps2
        ),
    )
    evaluator = SpapEvaluator(SCENARIO, GRID, STEPS, SCENARIO.min_gap_m, reward_steps)
    known = evaluator.evaluate(state, point, entries, DIVERGE_M)
    c = evaluator.safety.conflict(state, point, DIVERGE_M)
    gains = np.full(entries.shape, box.gain_low_per_s)
    accels = np.full(entries.shape, box.accel_max_low_mps2)
    paths = sample_paths(
        state.s_d,
        state.s_v,
        gains,
        accels,
        SCENARIO.desired_speed,
        SCENARIO.s_accel_min_mps2,
        SCENARIO.step_s,
        reward_steps,
    )
    np.testing.assert_array_equal(paths[0, 0], c.envelope.d_low_m[: reward_steps + 1])
    rollouts = evaluator.safety.rollouts(state.ego_v)
    plan_reward = rollouts.speeds_mps[:reward_steps].sum(axis=0)
    reward, _ = expected_reward_joint(
        state.ego_v,
        state.ego_d,
        plan_reward,
        GRID,
        GRID,
        SCENARIO.step_s,
        SCENARIO.speed_limit_mps,
        c.limit_m,
        reward_steps,
        paths,
        entries,
        point.entry_is_uncertain,
        point.probs,
        point.feasible,
        DIVERGE_M,
        gaps_cannot_jump(
            c.envelope.d_low_m,
            c.envelope.d_high_m,
            SCENARIO.speed_limit_mps,
            SCENARIO.step_s,
            c.limit_m,
        ),
    )
    np.testing.assert_array_equal(reward / reward_steps, known.expected_reward)


@settings(max_examples=100)
@given(decisions(), st.data())
def test_mpc_plans_over_the_envelope_are_clear_of_every_parameter(decision, data) -> None:  # type: ignore[no-untyped-def]
    """A verified MPC plan keeps delta_d_s from S on the union set for any parameter of the box."""
    state, adapted, _, _ = decision
    mpc = typed(overrides=["planner=mpc", "scenario=uncertain_speed"])
    qp = EgoQp(STEPS, SCENARIO, mpc.planner)
    conflict = SafetyEvaluator(SCENARIO, GRID, STEPS, mpc.planner.safety_threshold_m).conflict(
        state, adapted, DIVERGE_M
    )
    window = conflict.window
    plans = qp.solve(state, conflict, 0.0)
    assume(plans and not window.empty)
    gain, accel_max = data.draw(in_box(adapted.s_box))
    d, _ = s_path_by_steps(state, SCENARIO, STEPS, gain, accel_max)
    first, last = window.horizon_steps()
    for plan in plans:
        path = plan_path(state.ego_d, state.ego_v, plan.accels_mps2, SCENARIO.step_s)
        gaps = np.abs(np.array(d)[first : last + 1] - path[first - 1 : last])
        assert gaps.min() >= SCENARIO.min_gap_m + mpc.planner.margin_m / 2 - 1e-6


# ------------------------------------------------------------------------------------- in SUMO
@pytest.mark.sumo
@pytest.mark.parametrize("planner", ["spap", "spap_agg", "mpc", "mpc_agg", "greedy"])
def test_planners_are_safe_with_an_uncertain_s_speed_in_sumo(planner: str) -> None:
    episodes = run_sweep(
        typed(overrides=[SMOKE, f"planner={planner}", "scenario=uncertain_speed", "episodes=30"])
    )
    assert episodes["safe"].all()
    assert (episodes["fallback_steps"] == 0).all()
    assert episodes["s_speed_gain_per_s"].nunique() == 30  # each episode its own S


@pytest.mark.sumo
def test_spap_with_a_narrowing_adapt_is_safe_and_differs() -> None:
    base = [SMOKE, "planner=spap", "scenario=uncertain_speed", "episodes=20"]
    plain = run_sweep(typed(overrides=base))
    narrowed = run_sweep(typed(overrides=base + ["prediction.adapt_s_speed=true"]))
    assert plain["safe"].all() and narrowed["safe"].all()
    assert (plain["average_speed"] != narrowed["average_speed"]).any()


@pytest.mark.sumo
def test_the_box_adapt_narrows_in_sumo_always_holds_s_true_parameters() -> None:
    """SUMO applies S's acceleration exactly, so the observed step is S's: the narrowed box keeps the truth and
    shrinks over the episode."""
    config = typed(
        overrides=["planner=spap", "scenario=uncertain_speed", "prediction.adapt_s_speed=true"]
    )
    planner = build_planner(config.planner, config.scenario)
    simulator = worker_simulator("sumo", config.scenario, config.seed)
    for episode in range(6):
        spec = sample_episode(config.seed, episode, config.scenario, config.aggressiveness)
        seen: list[SpeedBox] = []
        simulate_episode(
            config,
            episode,
            planner,
            simulator,
            on_step=lambda state, accel, p, seen=seen: seen.append(p.diagnostics.adapted.s_box),
        )
        assert all(box.contains(spec.s_speed_gain_per_s, spec.s_accel_max_mps2) for box in seen)
        assert (
            seen[-1].gain_high_per_s - seen[-1].gain_low_per_s
            < BOX.gain_high_per_s - BOX.gain_low_per_s
        )


def test_scenario_config_keeps_the_default_s_parameters_fixed() -> None:
    scenario = ScenarioConfig()
    assert not scenario.s_speed_uncertain
    assert SpeedBox.of(scenario).is_point
    with pytest.raises(ConfigError, match="s_speed_gain_per_s"):
        ScenarioConfig(s_speed_gain_per_s=11.0)


@pytest.mark.sumo
def test_an_uncertain_speed_episode_records_and_replays_identically(tmp_path) -> None:
    """The recording draws the union set over S's envelope; the replay reproduces the row (S's own parameters)."""
    run_dir, out = tmp_path / "run", tmp_path / "replay"
    for args in (
        (
            "pipelines.sweep",
            "planner=spap",
            "scenario=uncertain_speed",
            SMOKE,
            "episodes=3",
            "record=[1]",
            f"hydra.run.dir={run_dir}",
        ),
        ("pipelines.replay", f"run={run_dir}", "episode=1", f"hydra.run.dir={out}"),
    ):
        result = run_cli(*args)
        assert result.returncode == 0, result.stderr[-2000:]
    assert (run_dir / "recordings").is_dir() and any((run_dir / "recordings").iterdir())
    assert "identical to the run's row" in result.stdout + result.stderr
    replayed = json.loads((out / "episode.json").read_text())
    assert BOX.contains(replayed["s_speed_gain_per_s"], replayed["s_accel_max_mps2"])


@settings(max_examples=300)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(1, 40))
def test_the_bisection_over_follow_ups_finds_the_full_scans_plan(
    seed: int, first: int, length: int
) -> None:
    """With no gap able to jump over [-delta, delta] in one step, the largest clear plan found by bisection over
    the plans behind S is the one trying every plan from the top finds."""
    from spap.planners.joint_reward import _largest_clear

    rng = np.random.default_rng(seed)
    steps, n_f, limit = 40, 18, 10.0
    # S ahead of 0
    s_path = rng.uniform(-15, 40) + np.concatenate([[0.0], np.cumsum(rng.uniform(1.5, 2.5, steps))])
    # per step at most v_max dt; ascending in f
    ego_steps = np.sort(rng.uniform(1.0, 3.0, (n_f, steps)), axis=0)
    positions = np.cumsum(ego_steps, axis=1)
    last = min(first + length - 1, steps)
    args = (s_path, positions, 0.0, first, last, limit)
    assert _largest_clear(*args, True) == _largest_clear(*args, False)
