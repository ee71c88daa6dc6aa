"""Perturbations of the theorem's assumptions (``stress``, docs/stress.md): off, each changes nothing; on, each
does what its definition says, from a random stream of its own, and the metrics keep using the truth."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from spap.config.schema import StressConfig
from spap.episode.observation import Observer
from spap.episode.simulate import differing_metrics, make_context, run_episode
from spap.episode.worker import worker_simulator
from spap.planners.base import Planner, build_planner
from spap.scenario.spec import sample_episode
from spap.scenario.state import State
from spap.scenario.surrounding import SurroundingDriver, brake_window, s_accel_mps2
from spap.sim.actuation import Actuator
from spap.sim.kinematic import KinematicSimulator
from tests.conftest import typed

CFG = typed(overrides=["planner=idm1"])
SCENARIO, AGGRESSIVENESS = CFG.scenario, CFG.aggressiveness
OFF = StressConfig()
# an episode whose S ends in the ego's lane (route 2), so its gaps count
ROUTE_2 = next(k for k in range(50) if sample_episode(0, k, SCENARIO, AGGRESSIVENESS).route == 2)


def stress(**keys: object) -> StressConfig:
    return StressConfig(**keys)  # type: ignore[arg-type]


class Seeing(Planner):
    """A planner that keeps every state it is given and asks for a fixed sequence of accelerations."""

    def __init__(self, accelerations: list[float] | None = None) -> None:
        super().__init__(CFG.planner, SCENARIO)
        self.seen: list[State] = []
        self._accelerations = accelerations or []

    def _plan(self, state: State) -> float:
        self.seen.append(state)
        return self._accelerations[state.step] if self._accelerations else 0.0


def episode(planner: Planner, stressed: StressConfig, k: int = ROUTE_2, simulator=None):  # type: ignore[no-untyped-def]
    spec = sample_episode(0, k, SCENARIO, AGGRESSIVENESS, stressed)
    context = make_context(spec, planner, SCENARIO, CFG.prediction)
    sim = simulator or KinematicSimulator(SCENARIO)
    return run_episode(spec, planner, sim, SCENARIO, context, True, None, stressed)


# ------------------------------------------------------------------------------ off: nothing changes
def test_no_stress_draws_the_same_episodes() -> None:
    for k in range(20):
        assert sample_episode(0, k, SCENARIO, AGGRESSIVENESS, OFF) == sample_episode(
            0, k, SCENARIO, AGGRESSIVENESS
        )


def test_no_stress_is_the_unperturbed_episode_step_for_step() -> None:
    plain = build_planner(typed(overrides=["planner=spap"]).planner, SCENARIO)
    spec = sample_episode(0, ROUTE_2, SCENARIO, AGGRESSIVENESS)
    context = make_context(spec, plain, SCENARIO, typed(overrides=["planner=spap"]).prediction)
    before = run_episode(spec, plain, KinematicSimulator(SCENARIO), SCENARIO, context, True)
    after = run_episode(
        spec, plain, KinematicSimulator(SCENARIO), SCENARIO, context, True, None, OFF
    )
    for key, values in before.trace.items():
        assert np.array_equal(values, after.trace[key]), key
    assert differing_metrics(before.metrics, after.metrics) == []
    assert not np.isnan(before.metrics["min_gap_m"])
    assert not OFF.active and Observer(spec, OFF, 120).observe(
        State(0, 0, 1, 2, 3, 4, 0, False)
    ) == (State(0, 0, 1, 2, 3, 4, 0, False))


# ------------------------------------------------------------------------------ observation noise
@pytest.mark.parametrize("law", ["uniform", "gaussian"])
def test_the_planner_sees_s_with_the_noise_and_the_metrics_use_the_truth(law: str) -> None:
    noisy = stress(observation_noise=law, s_position_noise_m=2.0, s_speed_noise_mps=0.5)
    planner = Seeing()
    result = episode(planner, noisy)
    true_d, true_v = result.trace["s_d"][:-1], result.trace["s_v"][:-1]
    seen_d = np.array([s.s_d for s in planner.seen])
    seen_v = np.array([s.s_v for s in planner.seen])
    error_d, error_v = seen_d - true_d, seen_v - true_v
    assert np.all(error_d != 0) and np.all(error_v != 0)
    if law == "uniform":
        assert np.abs(error_d).max() <= 2.0 and np.abs(error_v).max() <= 0.5
    else:  # 120 draws of N(0, sigma^2): their spread within a factor of 1.5 of sigma
        assert 2.0 / 1.5 < error_d.std() < 2.0 * 1.5 and 0.5 / 1.5 < error_v.std() < 0.5 * 1.5
    # the ego and S's lane are seen as they are
    assert [s.ego_d for s in planner.seen] == list(result.trace["ego_d"][:-1])
    assert [s.s_lane for s in planner.seen] == list(result.trace["s_lane"][:-1])
    # the same planner without noise: the same true trajectory (it ignores S), the metrics of the truth
    clean = episode(Seeing(), OFF)
    assert np.array_equal(clean.trace["s_d"], result.trace["s_d"])
    assert clean.metrics["min_gap_m"] == result.metrics["min_gap_m"]


def test_a_larger_noise_is_the_same_draws_scaled() -> None:
    spec = sample_episode(0, 4, SCENARIO, AGGRESSIVENESS)
    truth = State(7, 0.0, 25.0, 2, 150.0, 20.0, 0, True)
    small = Observer(spec, stress(s_position_noise_m=1.0), 120).observe(truth)
    large = Observer(spec, stress(s_position_noise_m=3.0), 120).observe(truth)
    assert large.s_d - 150.0 == pytest.approx(3 * (small.s_d - 150.0), rel=1e-12)
    assert small.s_v == large.s_v == 20.0  # no speed noise asked for


def test_an_observed_speed_is_never_below_zero() -> None:
    spec = sample_episode(0, 4, SCENARIO, AGGRESSIVENESS)
    observer = Observer(spec, stress(s_speed_noise_mps=5.0), 120)
    speeds = [observer.observe(State(k, 0.0, 25.0, 2, 150.0, 0.0, 0, True)).s_v for k in range(121)]
    assert min(speeds) == 0.0 < max(speeds) <= 5.0


# ------------------------------------------------------------------------------ actuation
def test_a_delay_applies_what_was_planned_n_steps_before() -> None:
    actuator = Actuator(stress(actuation_delay_steps=2), SCENARIO)
    assert [actuator.apply(a) for a in (1.0, 2.0, -1.0, 0.5)] == [0.0, 0.0, 1.0, 2.0]


def test_a_lag_is_the_first_order_response_with_its_time_constant() -> None:
    """A step of 2 m/s^2 through a lag of tau = 0.5 s: after k steps of dt = 0.1 s, 2 (1 - exp(-k dt / tau))."""
    actuator = Actuator(stress(actuation_lag_s=0.5), SCENARIO)
    applied = [actuator.apply(2.0) for _ in range(10)]
    expected = [2.0 * (1 - math.exp(-(k + 1) * 0.1 / 0.5)) for k in range(10)]
    assert applied == pytest.approx(expected, rel=1e-12)


def test_weaker_brakes_stop_at_a_min_plus_the_shortfall() -> None:
    actuator = Actuator(stress(braking_shortfall_mps2=2.0), SCENARIO)  # a_min = -6 m/s^2
    assert [actuator.apply(a) for a in (-6.0, -4.5, -3.0, 1.0)] == [-4.0, -4.0, -3.0, 1.0]


def test_the_ego_applies_the_delayed_acceleration_in_an_episode() -> None:
    planned = [(-1.0) ** k * 0.5 for k in range(120)]
    result = episode(Seeing(planned), stress(actuation_delay_steps=3))
    assert list(result.trace["ego_accel"][:120]) == [0.0, 0.0, 0.0, *planned[:117]]


# ------------------------------------------------------------------------------ S outside its model
def test_wider_lane_change_noise_stretches_the_same_draws() -> None:
    """d_n = w u with the episode's own u: with an excess e it is (w + e) u, and nothing else is drawn anew."""
    wide = stress(lc_noise_excess_m=5.0)
    eq8 = SCENARIO.lc_const_m
    for k in range(20):
        base = sample_episode(0, k, SCENARIO, AGGRESSIVENESS)
        stretched = sample_episode(0, k, SCENARIO, AGGRESSIVENESS, wide)
        centre = SCENARIO.lc_aggr_coeff_m * base.q_a + eq8
        for before, after in zip(base.lc_gaps_m, stretched.lc_gaps_m):
            assert after - centre == pytest.approx((before - centre) * 15.0 / 10.0, abs=1e-9)
        assert dataclasses.replace(stretched, lc_gaps_m=base.lc_gaps_m) == base


def test_q_a_beyond_its_range_comes_from_the_same_draw_and_agg_planners_are_told_it_clipped() -> (
    None
):
    beyond = stress(q_a_excess=0.5)
    drawn = [sample_episode(0, k, SCENARIO, AGGRESSIVENESS, beyond) for k in range(200)]
    for k, spec in enumerate(drawn[:20]):
        base = sample_episode(0, k, SCENARIO, AGGRESSIVENESS)
        assert (spec.q_a + 1.5) / 3.0 == pytest.approx((base.q_a + 1.0) / 2.0, abs=1e-12)
        assert dataclasses.replace(spec, q_a=base.q_a, lc_gaps_m=base.lc_gaps_m) == base
    outside = [s for s in drawn if abs(s.q_a) > 1.0]
    assert outside and max(abs(s.q_a) for s in drawn) <= 1.5
    agg = build_planner(typed(overrides=["planner=spap_agg"]).planner, SCENARIO)
    for spec in outside[:5]:
        told = make_context(spec, agg, SCENARIO, CFG.prediction).told_q_a
        assert told == math.copysign(1.0, spec.q_a)


def test_s_brakes_against_its_speed_law_once_in_its_window() -> None:
    braking = stress(s_brake_mps2=4.0, s_brake_duration_s=1.5)
    spec = sample_episode(0, 6, SCENARIO, AGGRESSIVENESS, braking)
    first, stop = brake_window(spec, SCENARIO, braking)
    assert stop - first == 15 and 0 <= first and stop <= SCENARIO.n_steps
    assert brake_window(spec, SCENARIO, braking) == (
        first,
        stop,
    )  # its own stream: the same each time
    assert brake_window(spec, SCENARIO, OFF) == (0, 0)
    driver = SurroundingDriver(spec, SCENARIO, braking)
    for step in (first - 1, first, stop - 1, stop):
        state = State(step, 0.0, 25.0, 2, 150.0, 20.0, 0, True)
        law = s_accel_mps2(20.0, SCENARIO, spec.s_speed_gain_per_s, spec.s_accel_max_mps2)
        expected = -4.0 if first <= step < stop else law
        assert driver.act(state)[0] == expected, step


def test_an_episode_where_s_brakes_is_not_covered_by_the_prediction() -> None:
    spap = build_planner(typed(overrides=["planner=spap"]).planner, SCENARIO)
    braking = stress(s_brake_mps2=3.0)
    spec = sample_episode(0, 2, SCENARIO, AGGRESSIVENESS, braking)
    context = make_context(spec, spap, SCENARIO, typed(overrides=["planner=spap"]).prediction)
    sim = KinematicSimulator(SCENARIO)
    braked = run_episode(spec, spap, sim, SCENARIO, context, True, None, braking)
    plain = run_episode(spec, spap, sim, SCENARIO, context, True)
    assert plain.metrics["prediction_conservative"] is True
    assert braked.metrics["prediction_conservative"] is False
    first, stop = brake_window(spec, SCENARIO, braking)
    s_accel = np.diff(braked.trace["s_v"]) / SCENARIO.step_s
    assert s_accel[first:stop] == pytest.approx(
        np.maximum(-3.0, -braked.trace["s_v"][first:stop] / SCENARIO.step_s)
    )


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "keys, key",
    [
        ({"s_position_noise_m": -0.1}, "stress.s_position_noise_m"),
        ({"s_speed_noise_mps": math.nan}, "stress.s_speed_noise_mps"),
        ({"actuation_delay_steps": -1}, "stress.actuation_delay_steps"),
        ({"actuation_lag_s": -1.0}, "stress.actuation_lag_s"),
        ({"s_brake_duration_s": 0.0}, "stress.s_brake_duration_s"),
    ],
)
def test_a_bad_stress_key_names_itself(keys: dict[str, object], key: str) -> None:
    from spap.errors import ConfigError

    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        StressConfig(**keys)  # type: ignore[arg-type]


def test_the_stress_keys_are_checked_against_the_scenario() -> None:
    from spap.errors import ConfigError

    for keys, key in (
        ({"braking_shortfall_mps2": 6.0}, "braking_shortfall_mps2"),
        ({"lc_noise_excess_m": 20.0}, "lc_noise_excess_m"),
        ({"s_brake_duration_s": 13.0}, "s_brake_duration_s"),
    ):
        with pytest.raises(ConfigError, match=key):
            stress(**keys).check_with(SCENARIO)
    stress(lc_noise_excess_m=12.0, braking_shortfall_mps2=5.0).check_with(SCENARIO)


# ------------------------------------------------------------------------------ in SUMO
@pytest.mark.sumo
def test_in_sumo_the_planner_sees_the_noisy_s_and_the_row_uses_the_true_one() -> None:
    """An episode where S enters the ego's lane (route 2): the planner's S is off by the noise, the row's
    smallest gap is the true one, and SUMO's trajectory is the kinematic model's."""
    noisy = stress(s_position_noise_m=1.5)
    planner = Seeing()
    result = episode(planner, noisy, simulator=worker_simulator("sumo", SCENARIO, 0))
    seen = np.array([s.s_d for s in planner.seen])
    error = seen - result.trace["s_d"][:-1]
    assert np.all(error != 0) and np.abs(error).max() <= 1.5
    same_lane = result.trace["s_lane"][:-1] == 2
    true_gaps = np.abs(result.trace["s_d"] - result.trace["ego_d"])[result.trace["s_lane"] == 2]
    seen_gaps = np.abs(seen - result.trace["ego_d"][:-1])[same_lane]
    assert same_lane.any() and result.metrics["min_gap_m"] == true_gaps.min() != seen_gaps.min()
    kinematic = episode(Seeing(), noisy)
    np.testing.assert_allclose(kinematic.trace["s_d"], result.trace["s_d"], atol=1e-9)


def test_a_run_saved_before_stress_existed_resumes_as_an_unperturbed_one() -> None:
    """What defines a run's results ignores a stress group that perturbs nothing, so a run saved without
    one and the same run saved with the defaults are the same run; any perturbation makes another."""
    import json

    from spap.config.typed import plain
    from spap.sweep.chunks import results_defining
    from tests.conftest import compose_config

    saved = json.loads(json.dumps(plain(compose_config("sweep", ["planner=idm1"])), default=str))
    older = {k: v for k, v in saved.items() if k != "stress"}
    assert results_defining(saved) == results_defining(older)
    bent = {**saved, "stress": {**saved["stress"], "actuation_delay_steps": 1}}
    assert results_defining(bent) != results_defining(older)


@pytest.mark.sumo
@pytest.mark.parametrize(
    "keys",
    [
        {"s_brake_mps2": 4.0},
        {"actuation_lag_s": 0.3, "braking_shortfall_mps2": 2.0},
        {"lc_noise_excess_m": 12.0},
    ],
    ids=["s_brakes", "lag_and_weak_brakes", "wide_lane_changes"],
)
def test_in_sumo_each_perturbed_episode_is_the_kinematic_models(keys: dict[str, float]) -> None:
    """SUMO applies S's brake, the lagged and weakened accelerations and the stretched lane changes as the
    kinematic model does, and each differs from the unperturbed episode."""
    stressed = stress(**keys)
    spap = build_planner(typed(overrides=["planner=spap"]).planner, SCENARIO)
    sumo = episode(spap, stressed, simulator=worker_simulator("sumo", SCENARIO, 0))
    kinematic = episode(spap, stressed)
    plain = episode(spap, OFF)
    for key in ("ego_d", "ego_v", "ego_accel", "s_d", "s_v", "s_lane"):
        np.testing.assert_allclose(sumo.trace[key], kinematic.trace[key], atol=1e-9, err_msg=key)
    assert any(
        not np.array_equal(sumo.trace[k], plain.trace[k]) for k in ("ego_accel", "s_v", "s_lane")
    )


def _at_the_diverge(**kw: float) -> State:
    base: dict[str, object] = dict(
        step=89,
        ego_d=349.45,
        ego_v=19.9,
        ego_lane=2,
        s_d=354.34,
        s_v=18.5,
        s_lane=3,
        s_indicating_right=False,
        collision=True,
    )
    base.update(kw)
    return State(**base)  # type: ignore[arg-type]


def test_only_a_vehicle_straddling_the_diverge_makes_a_collision_eq6_does_not_see() -> None:
    """S's front on the ramp with its rear still beside the ego's lane, the ego within a car length behind:
    SUMO's collision, with lane ids that say S has left the lane. Anywhere else such a report is a bug."""
    from spap.episode.simulate import _unsafe, straddles_the_diverge

    assert straddles_the_diverge(_at_the_diverge(), 5.0)
    assert not straddles_the_diverge(_at_the_diverge(s_d=356.0, ego_d=352.0), 5.0)  # rear past it
    assert not straddles_the_diverge(_at_the_diverge(ego_d=344.0), 5.0)  # a car length behind
    assert not straddles_the_diverge(_at_the_diverge(s_lane=2, s_d=354.34), 5.0)
    assert _unsafe(_at_the_diverge(), SCENARIO)  # S's lane id says ramp; SUMO's collision counts
    with pytest.raises(RuntimeError, match=r"Eq\. 6 calls safe"):
        _unsafe(_at_the_diverge(s_lane=1, s_d=354.34, ego_d=350.0), SCENARIO)


@pytest.mark.sumo
def test_s_braking_onto_the_ramp_with_the_ego_on_its_tail_is_an_unsafe_episode_in_sumo() -> None:
    """The episode the full stress run met (S braking at 4 m/s^2, SPAP, episode 1051): SUMO's collision at
    the diverge point is counted, not raised."""
    cfg = typed(overrides=["planner=spap", "stress.s_brake_mps2=4"])
    planner = build_planner(cfg.planner, cfg.scenario)
    spec = sample_episode(0, 1051, cfg.scenario, cfg.aggressiveness, cfg.stress)
    context = make_context(spec, planner, cfg.scenario, cfg.prediction)
    sumo = worker_simulator("sumo", cfg.scenario, 0)
    metrics = run_episode(spec, planner, sumo, cfg.scenario, context, stress=cfg.stress).metrics
    assert not metrics["safe"] and metrics["collision_steps"] >= 1
