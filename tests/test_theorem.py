"""Theorem 3.1 in SUMO: with a conservative prediction and a safe start, SPAP (and the worst-case greedy
planner, which shares its SafetyEval) never has an unsafe step.

The theorem is Eq. 6's (lanes and gaps). One SUMO collision lies outside Eq. 6 and outside the planners' model,
which lets route 3's S leave the ego's lane as its front takes the ramp: S's body still beside the ego there. An
episode's metrics count it unsafe (``test_a_collision_at_the_ramp_is_counted_unsafe_though_eq6_holds``); with the
d_m these tests draw (from 6 m, a vehicle is 5 m) it can happen, so here it is told apart from Eq. 6."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from spap.config.planners import GreedyPlannerConfig, MpcPlannerConfig, SpapPlannerConfig
from spap.config.schema import PredictionConfig, ScenarioConfig
from spap.episode.simulate import make_context, run_episode, straddles_the_diverge
from spap.episode.worker import worker_simulator
from spap.errors import ConfigError
from spap.planners.base import build_planner
from spap.scenario.spec import EpisodeSpec
from spap.scenario.traffic import drivable, modelled_path, paths_conflict
from spap.scenario.vehicle import SurroundingSpec
from spap.sweep.runner import run_sweep
from tests.conftest import SMOKE, typed

pytestmark = pytest.mark.sumo


def _edge_or_inside(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.one_of(st.just(lo), st.just(hi), st.floats(lo, hi))


@st.composite
def probabilities(draw, route: int):  # type: ignore[no-untyped-def]
    """(p1, p2, p3) with zeros and ones allowed; the true route always has p > 0 (it was drawn from p)."""
    raw = [draw(st.sampled_from([0.0, 0.0, 0.3, 1.0]) | st.floats(0, 1)) for _ in range(3)]
    raw[route - 1] = max(raw[route - 1], draw(st.floats(0.01, 1)))
    total = sum(raw)
    return tuple(p / total for p in raw)


@st.composite
def speed_boxes(draw):  # type: ignore[no-untyped-def]
    """A box of S's gains and maximum accelerations the config accepts (its scenario keys)."""
    gains = sorted(draw(st.lists(st.floats(0.05, 10.0), min_size=2, max_size=2)))
    accels = sorted(draw(st.lists(st.floats(0.2, 4.0), min_size=2, max_size=2)))
    return {"s_speed_gain_box_per_s": gains, "s_accel_max_box_mps2": accels}


@st.composite
def theorem_cases(draw, with_speed_box: bool = False):  # type: ignore[no-untyped-def]
    gap0 = draw(st.floats(5.0, 50.0))
    box = draw(speed_boxes()) if with_speed_box else {}
    try:
        scenario = ScenarioConfig(
            **box,
            desired_speed=draw(st.floats(15.0, 30.0)),
            min_gap_m=draw(st.floats(6.0, 15.0)),
            ego_accel_min_mps2=draw(st.sampled_from([-4.0, -5.0, -6.0, -8.0])),
            ego_accel_max_mps2=draw(st.sampled_from([1.5, 2.0, 2.5, 3.0])),
            s_gap0_m=[gap0, gap0],
            lc_aggr_coeff_m=draw(st.floats(-20.0, -5.0)),
            lc_const_m=draw(st.floats(40.0, 60.0)),
            lc_noise_halfwidth_m=draw(st.floats(0.0, 15.0)),
        )
    except ConfigError:
        assume(False)
        raise
    route = draw(st.sampled_from([1, 2, 3]))
    q_a = draw(_edge_or_inside(-1.0, 1.0))
    w = scenario.lc_noise_halfwidth_m
    noise = np.array([draw(_edge_or_inside(-w, w)), draw(_edge_or_inside(-w, w))])
    gaps = scenario.lc_aggr_coeff_m * q_a + scenario.lc_const_m + noise
    s_d0 = scenario.ego_start_m + gap0
    spec = EpisodeSpec(
        seed=0,
        episode=draw(st.integers(0, 10_000)),
        route_probs=draw(probabilities(route)),
        route=route,
        q_a=q_a,
        lc_gaps_m=(float(gaps[0]), float(gaps[1])),
        lc0_m=s_d0,
        ego_d0_m=scenario.ego_start_m,
        ego_v0_mps=draw(st.floats(0.0, 30.0)),
        s_d0_m=s_d0,
        s_v0_mps=draw(st.floats(0.0, 30.0)),
        s_speed_gain_per_s=draw(_edge_or_inside(*scenario.s_speed_gain_range_per_s)),
        s_accel_max_mps2=draw(_edge_or_inside(*scenario.s_accel_max_range_mps2)),
    )
    prediction = draw(
        st.sampled_from(
            [
                PredictionConfig(),
                PredictionConfig(name="uniform"),
                PredictionConfig(name="noisy", prob_noise_sigma=0.5),
                PredictionConfig(name="shared_q"),
            ]
        )
    )
    agg = draw(st.booleans())
    kind = draw(st.sampled_from(["spap", "greedy"]))
    models = ["sampled"] if scenario.s_speed_uncertain else ["sampled", "adaptive", "recourse"]
    spap_keys = (
        {
            "reward_model": draw(st.sampled_from(models)),
            "reward_horizon_s": draw(st.sampled_from([1.0, 3.0, 8.0])),
        }
        if kind == "spap"
        else {}
    )
    return scenario, spec, prediction, agg, kind, spap_keys


@st.composite
def traffic_theorem_cases(draw):  # type: ignore[no-untyped-def]
    """A theorem case with K = 2..4 surrounding vehicles: S as ``theorem_cases`` draws it, and each further
    vehicle with its own route, probabilities, q_a and lane-change noise (the supports' edges included),
    start and speed, kept off the ramp's edge and clear of the others as the scenario keeps them."""
    scenario, spec, prediction, agg, _, _ = draw(theorem_cases())
    scenario = dataclasses.replace(scenario, vehicles=draw(st.integers(2, 4)))
    w = scenario.lc_noise_halfwidth_m
    vehicles, d0 = [], spec.s_d0_m
    for _ in range(scenario.vehicles - 1):
        route = draw(st.sampled_from([1, 2, 3]))
        q_a = draw(_edge_or_inside(-1.0, 1.0))
        noise = np.array([draw(_edge_or_inside(-w, w)), draw(_edge_or_inside(-w, w))])
        gaps = scenario.lc_aggr_coeff_m * q_a + scenario.lc_const_m + noise
        d0 += draw(st.floats(scenario.min_gap_m, 60.0))  # each ahead of the one before
        vehicles.append(
            SurroundingSpec(
                route_probs=draw(probabilities(route)),
                route=route,
                q_a=q_a,
                lc_gaps_m=(float(gaps[0]), float(gaps[1])),
                lc0_m=d0,
                d0_m=d0,
                v0_mps=draw(st.floats(0.0, 30.0)),
                speed_gain_per_s=scenario.s_speed_gain_per_s,
                accel_max_mps2=scenario.s_accel_max_mps2,
            )
        )
    spec = dataclasses.replace(spec, traffic=tuple(vehicles))
    assume(all(drivable(v, scenario) for v in spec.vehicles))
    paths = [modelled_path(v, scenario) for v in spec.vehicles]
    assume(
        not any(
            paths_conflict(a, b, scenario.min_gap_m)
            for i, a in enumerate(paths)
            for b in paths[i + 1 :]
        )
    )
    keys = {"reward_model": "sampled", "reward_horizon_s": draw(st.sampled_from([1.0, 3.0, 8.0]))}
    return scenario, spec, prediction, agg, "spap", keys


PLANNER_CONFIGS = {
    "spap": (
        SpapPlannerConfig,
        "spap.planners.spap.SpapPlanner",
        "spap.planners.spap.SpapAggPlanner",
    ),
    "greedy": (
        GreedyPlannerConfig,
        "spap.planners.greedy.GreedyPlanner",
        "spap.planners.greedy.GreedyAggPlanner",
    ),
}


# SUMO episodes are slow
@settings(max_examples=60)
@given(theorem_cases())
def test_spap_never_unsafe_with_a_conservative_prediction(case) -> None:  # type: ignore[no-untyped-def]
    _check_theorem(case)


@settings(max_examples=40)
@given(traffic_theorem_cases())
def test_spap_never_unsafe_in_traffic(case) -> None:  # type: ignore[no-untyped-def]
    """Theorem 3.1 with K = 2..4 surrounding vehicles, each inside its own prediction's support: SafetyEval
    against the union of every vehicle's union set keeps SPAP and SPAP+agg safe from every one of them."""
    _check_theorem(case)


@settings(max_examples=60)
@given(theorem_cases(with_speed_box=True))
def test_spap_never_unsafe_when_s_speed_is_uncertain(case) -> None:  # type: ignore[no-untyped-def]
    """Theorem 3.1 under ``scenario=uncertain_speed``'s model: S's gain and a_max anywhere in the predicted box,
    its corners included (SafetyEval over the envelope of the box)."""
    _check_theorem(case)


@settings(max_examples=40)
@given(theorem_cases(with_speed_box=True))
def test_mpc_never_unsafe_when_s_speed_is_uncertain(case) -> None:  # type: ignore[no-untyped-def]
    """MPC and MPC+agg against the box's envelope: no theorem in the paper, but the same premise (a feasible
    first QP) keeps them safe for any parameter of the box, its corners included."""
    _check_mpc(case)  # from a feasible first QP


@settings(max_examples=40)
@given(traffic_theorem_cases())
def test_mpc_never_unsafe_in_traffic(case) -> None:  # type: ignore[no-untyped-def]
    """MPC and MPC+agg against K = 2..4 vehicles' union sets, behind or ahead of each: from a feasible first
    QP, never unsafe."""
    _check_mpc(case)


def _check_mpc(case, simulator: str = "sumo") -> None:  # type: ignore[no-untyped-def]
    scenario, spec, prediction, agg, _, _ = case
    name = "mpc_agg" if agg else "mpc"
    planner = build_planner(
        MpcPlannerConfig(
            _target_=f"spap.planners.mpc.{'MpcAggPlanner' if agg else 'MpcPlanner'}",
            name=name,
            display_name=name,
            safety_threshold_m=scenario.min_gap_m,
        ),
        scenario,
    )
    metrics, states = _episode_from_a_safe_start(spec, planner, scenario, prediction, simulator)
    _assert_eq6_held(metrics, states, scenario)


def _check_theorem(case, simulator: str = "sumo") -> None:  # type: ignore[no-untyped-def]
    scenario, spec, prediction, agg, kind, spap_keys = case
    config_class, plain, told = PLANNER_CONFIGS[kind]
    name = f"{kind}_agg" if agg else kind
    planner = build_planner(
        config_class(
            _target_=told if agg else plain,
            name=name,
            display_name=name,
            safety_threshold_m=scenario.min_gap_m,
            **spap_keys,
        ),
        scenario,
    )
    metrics, states = _episode_from_a_safe_start(spec, planner, scenario, prediction, simulator)
    _assert_eq6_held(metrics, states, scenario)
    assert metrics["fallback_steps"] == 0  # a safe action existed at every step


def _assert_eq6_held(metrics, states, scenario) -> None:  # type: ignore[no-untyped-def]
    """No state breaks Eq. 6; an unsafe step of the metrics can only be a SUMO collision at the ramp."""
    assert not any(state.is_unsafe(scenario.min_gap_m) for state in states), metrics
    ramp = sum(straddles_the_diverge(state, scenario.vehicle_length_m) for state in states)
    assert metrics["unsafe_steps"] <= ramp, metrics


def _episode_from_a_safe_start(spec, planner, scenario, prediction, simulator="sumo"):  # type: ignore[no-untyped-def]
    """The episode's metrics and every state in ``simulator`` (SUMO unless told), if its first decision needed no
    fallback (Theorem 3.1: "there exists a safe planning decision at the initial state");
    hypothesis discards the case otherwise."""
    metrics, states, first_decision_safe = _episode(spec, planner, scenario, prediction, simulator)
    assume(first_decision_safe)
    return metrics, states


def _episode(spec, planner, scenario, prediction, simulator="sumo"):  # type: ignore[no-untyped-def]
    """(metrics, every state, whether the first decision needed no fallback) of the episode in ``simulator``."""
    first_decision_safe: list[bool] = []
    states = []

    def premise(state, accel, p):  # type: ignore[no-untyped-def]
        states.append(state)
        if not first_decision_safe:
            first_decision_safe.append(p.fallback_steps == 0)

    context = make_context(spec, planner, scenario, prediction)
    result = run_episode(
        spec, planner, worker_simulator(simulator, scenario, 0), scenario, context, on_step=premise
    )
    return result.metrics, states, first_decision_safe[0]


@pytest.mark.sumo
def test_a_collision_at_the_ramp_is_counted_unsafe_though_eq6_holds() -> None:
    """Where the guarantee ends (found by the traffic theorem test): d_m = 6 m, one metre above a vehicle's
    length. Route-3 S leaves the ego's lane, in the planners' model and in Eq. 6, when its front takes the ramp;
    SPAP, 6 m behind it at 30 m/s against S's 24, keeps Eq. 6 at every step, yet closes under a vehicle length
    before S's rear has left the approach, and SUMO reports the collision. The episode is not safe."""
    scenario = ScenarioConfig(
        desired_speed=24.0,
        min_gap_m=6.0,
        ego_accel_min_mps2=-4.0,
        ego_accel_max_mps2=3.0,
        s_gap0_m=[5.0, 5.0],
        lc_aggr_coeff_m=-5.0,
        lc_const_m=40.0,
        lc_noise_halfwidth_m=0.0,
        vehicles=2,
    )
    spec = EpisodeSpec(
        seed=0,
        episode=0,
        route_probs=(0.0, 0.0, 1.0),
        route=3,
        q_a=1.0,
        lc_gaps_m=(35.0, 35.0),
        lc0_m=105.0,
        ego_d0_m=100.0,
        ego_v0_mps=5.0,
        s_d0_m=105.0,
        s_v0_mps=12.0,
        s_speed_gain_per_s=0.5,
        s_accel_max_mps2=2.0,
        traffic=(
            SurroundingSpec(
                route_probs=(1.0, 0.0, 0.0),
                route=1,
                q_a=-1.0,
                lc_gaps_m=(45.0, 45.0),
                lc0_m=116.0,
                d0_m=116.0,
                v0_mps=11.0,
                speed_gain_per_s=0.5,
                accel_max_mps2=2.0,
            ),
        ),
    )
    config = SpapPlannerConfig(
        _target_="spap.planners.spap.SpapPlanner",
        name="spap",
        display_name="spap",
        safety_threshold_m=scenario.min_gap_m,
        reward_horizon_s=3.0,
    )
    planner = build_planner(config, scenario)
    metrics, states, safe_start = _episode(spec, planner, scenario, PredictionConfig())
    assert safe_start
    ramp = [s.step for s in states if straddles_the_diverge(s, scenario.vehicle_length_m)]
    assert not metrics["safe"] and metrics["unsafe_steps"] == len(ramp) == 1
    assert not any(state.is_unsafe(scenario.min_gap_m) for state in states)
    at_ramp = states[ramp[0]]
    assert at_ramp.s_lane == 3 and at_ramp.s_d - at_ramp.ego_d < scenario.vehicle_length_m


def test_overconfident_prediction_can_break_safety() -> None:
    """The assumption matters: a support narrower than the truth is not conservative."""
    episodes = run_sweep(
        typed(
            overrides=[
                "planner=spap",
                "prediction=overconfident",
                "aggressiveness=aggressive",
                SMOKE,
                "episodes=40",
            ]
        )
    )  # 3 of them unsafe
    assert not episodes["safe"].all()
    assert (episodes["fallback_steps"] > 0).any()


SETTINGS = [
    ("spap", ["prediction=uniform"]),
    ("spap", ["prediction=noisy", "aggressiveness=aggressive"]),
    ("spap_agg", ["aggressiveness=timid"]),
    ("spap_agg", ["aggressiveness=aggressive", "scenario.min_gap_m=15"]),
    ("spap", ["scenario.route_probs=[0,1,0]", "scenario.desired_speed=20"]),
    ("spap", ["scenario.route_probs=[0.4,0.4,0.2]", "scenario.lc_noise_halfwidth_m=0"]),
    # no route 2: only route 3's crossing of the ego's lane is in the union set (a missing route shows here)
    ("spap", ["scenario.route_probs=[0.5,0,0.5]", "aggressiveness=aggressive"]),
    ("spap_agg", ["scenario.route_probs=[0,0,1]", "scenario.s_gap0_m=[5,20]"]),
    ("spap", ["scenario.ego_accel_min_mps2=-4", "scenario.s_gap0_m=[5,30]"]),
    ("spap_agg", ["scenario.s_speed0_mps=[20,30]", "scenario.ego_speed0_mps=[28,30]"]),
    ("greedy", ["aggressiveness=aggressive"]),
    (
        "spap",
        [
            "planner.reward_model=recourse",
            "planner.reward_horizon_s=8",
            "aggressiveness=aggressive",
        ],
    ),
    (
        "spap_agg",
        ["planner.reward_model=adaptive", "planner.reward_horizon_s=3", "prediction=noisy"],
    ),
    ("spap", ["prediction=shared_q", "aggressiveness=aggressive"]),
    ("greedy_agg", ["prediction=noisy", "scenario.route_probs=[0.4,0.4,0.2]"]),
]


@pytest.mark.parametrize("planner, overrides", SETTINGS, ids=[" ".join(o) for _, o in SETTINGS])
def test_spap_is_safe_under_other_settings(planner: str, overrides: list[str]) -> None:
    episodes = run_sweep(typed(overrides=[SMOKE, f"planner={planner}", "episodes=25", *overrides]))
    assert episodes["safe"].all()
    assert (episodes["fallback_steps"] == 0).all()
