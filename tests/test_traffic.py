"""Traffic: K surrounding vehicles (``scenario.vehicles`` > 1): their draws, their placement, the simulators,
Eq. 6 against every vehicle, the IDM rules, the row's columns and the recordings."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spap.config.planners import LeaderRule
from spap.episode.simulate import make_context, run_episode
from spap.episode.traffic import traffic_metrics
from spap.episode.worker import worker_simulator
from spap.errors import ConfigError
from spap.network import diverge_position_m
from spap.planners.base import build_planner
from spap.planners.idm import leader
from spap.planners.spap import SpapPlanner
from spap.scenario.lanes import EGO_LANE, RAMP_LANE
from spap.scenario.spec import TRAFFIC_STREAM, sample_episode
from spap.scenario.state import State, VehicleState
from spap.scenario.traffic import conflict_steps, modelled_path
from spap.sim.kinematic import KinematicSimulator
from spap.sweep.chunks import results_defining
from tests.conftest import ROOT, SMOKE, compose_config, run_cli, typed

BASE = typed()
TRAFFIC = typed(overrides=["scenario=traffic"])
AGGR = BASE.aggressiveness


def _scenario(vehicles: int, **changes: object):  # type: ignore[no-untyped-def]
    return replace(TRAFFIC.scenario, vehicles=vehicles, **changes)


seeds = st.integers(0, 2**31 - 1)
episodes = st.integers(0, 10**6)


@settings(max_examples=40)
@given(seed=seeds, episode=episodes, vehicles=st.integers(2, 4))
def test_vehicle_1_is_the_default_scenarios_s(seed: int, episode: int, vehicles: int) -> None:
    """Vehicle 1 and the ego of a traffic episode are the default episode's, draw for draw."""
    alone = sample_episode(seed, episode, BASE.scenario, AGGR)
    traffic = sample_episode(seed, episode, _scenario(vehicles), AGGR)
    assert alone.traffic == () and len(traffic.traffic) == vehicles - 1
    assert replace(traffic, traffic=()) == alone


@settings(max_examples=40)
@given(seed=seeds, episode=episodes)
def test_adding_a_vehicle_never_changes_the_others(seed: int, episode: int) -> None:
    specs = [sample_episode(seed, episode, _scenario(k), AGGR) for k in (2, 3, 4)]
    for fewer, more in zip(specs, specs[1:]):
        assert more.vehicles[: len(fewer.vehicles)] == fewer.vehicles


def test_each_vehicle_draws_from_a_stream_of_its_own() -> None:
    """Vehicle j's route probabilities, q_a and lane-change gaps are the first draws of
    SeedSequence([seed, episode, TRAFFIC_STREAM, j]), as S's are of its episode stream (Eq. 8); each
    indicates from its start plus the scenario's offset."""
    sc = _scenario(3, lc0_offset_m=7.5)
    for episode in range(20):
        spec = sample_episode(7, episode, sc, AGGR)
        for number, vehicle in enumerate(spec.vehicles[1:], start=2):
            rng = np.random.default_rng(
                np.random.SeedSequence([7, episode, TRAFFIC_STREAM, number])
            )
            probs = rng.dirichlet([1.0, 1.0, 1.0])
            route_u = rng.random()
            q_a = rng.uniform(-1.0, 1.0)
            noise = rng.uniform(-1.0, 1.0, size=2) * sc.lc_noise_halfwidth_m
            assert vehicle.route_probs == pytest.approx(tuple(probs / probs.sum()), abs=1e-15)
            assert vehicle.route == 1 + int(np.searchsorted(np.cumsum(probs), route_u))
            assert vehicle.q_a == q_a
            gaps = sc.lc_aggr_coeff_m * q_a + sc.lc_const_m + noise
            assert vehicle.lc_gaps_m == (gaps[0], gaps[1])
            assert sc.traffic_gap0_m[0] <= vehicle.d0_m - sc.ego_start_m <= sc.traffic_gap0_m[1]
            assert sc.s_speed0_mps[0] <= vehicle.v0_mps <= sc.s_speed0_mps[1]
            assert vehicle.lc0_m == vehicle.d0_m + sc.lc0_offset_m


def test_placement_keeps_each_vehicles_route_frequencies() -> None:
    """Only the start is drawn again until a vehicle fits: the route of vehicles 2..K still follows its
    probabilities (here fixed, so the frequencies can be checked)."""
    probs = (0.2, 0.5, 0.3)
    sc = _scenario(4, route_probs=list(probs))
    routes = np.array(
        [[v.route for v in sample_episode(0, k, sc, AGGR).vehicles[1:]] for k in range(1500)]
    ).ravel()
    for route, p in enumerate(probs, start=1):
        share, sd = (routes == route).mean(), np.sqrt(p * (1 - p) / routes.size)
        assert abs(share - p) < 4 * sd, (route, share, p)


@settings(max_examples=60)
@given(seed=seeds, episode=episodes)
def test_placed_vehicles_keep_apart_and_route_3_reaches_the_ramp(seed: int, episode: int) -> None:
    sc = _scenario(4)
    paths = [modelled_path(v, sc) for v in sample_episode(seed, episode, sc, AGGR).vehicles]
    d = np.column_stack([p.d_m for p in paths])
    lanes = np.column_stack([p.lane for p in paths])
    assert not conflict_steps(d, lanes, sc.min_gap_m + sc.traffic_clearance_m).any()
    for path in paths:
        on_ramp = path.lane == RAMP_LANE
        if on_ramp.any():  # lane 2 before the diverge point, then the ramp past it
            first = int(np.argmax(on_ramp))
            assert path.lane[first - 1] == EGO_LANE and path.d_m[first - 1] < diverge_position_m()


def test_a_scenario_too_dense_for_its_vehicles_is_one_config_error() -> None:
    with pytest.raises(ConfigError, match=r"scenario.traffic_gap0_m=.*room for 8 vehicles"):
        for episode in range(50):
            sample_episode(0, episode, _scenario(8), AGGR)


def _traced(simulator, scenario, episode: int, planner: str = "idm1"):  # type: ignore[no-untyped-def]
    cfg = typed(overrides=[f"planner={planner}", "scenario=traffic"])
    plan = build_planner(cfg.planner, scenario)
    spec = sample_episode(0, episode, scenario, AGGR)
    context = make_context(spec, plan, scenario, cfg.prediction)
    return spec, run_episode(spec, plan, simulator, scenario, context, keep_trace=True)


def test_the_kinematic_simulator_moves_every_vehicle_along_its_modelled_path() -> None:
    sc = _scenario(4)
    kin = KinematicSimulator(sc)
    kin.start()
    for episode in range(30):
        spec, result = _traced(kin, sc, episode)
        paths = [modelled_path(v, sc) for v in spec.vehicles]
        np.testing.assert_array_equal(result.trace["s_d"], paths[0].d_m)
        np.testing.assert_array_equal(result.trace["s_lane"], paths[0].lane)
        for j, path in enumerate(paths[1:]):
            np.testing.assert_array_equal(result.trace["others_d"][:, j], path.d_m)
            np.testing.assert_array_equal(result.trace["others_lane"][:, j], path.lane)
        assert result.metrics["s_conflict_steps"] == 0


@pytest.mark.sumo
def test_sumo_moves_every_vehicle_as_the_model_and_no_two_ever_conflict() -> None:
    """A few hundred K = 4 episodes in SUMO: every surrounding vehicle where its modelled path puts it, every
    lane as modelled, the ego as in the kinematic simulator, no two surrounding vehicles within d_m."""
    sc = _scenario(4)
    sumo, kin = worker_simulator("sumo", sc, 0), KinematicSimulator(sc)
    kin.start()
    for episode in range(300):
        spec, result = _traced(sumo, sc, episode)
        trace = result.trace
        assert result.metrics["s_conflict_steps"] == 0, episode
        paths = [modelled_path(v, sc) for v in spec.vehicles]
        d = np.column_stack([trace["s_d"], trace["others_d"]])
        lanes = np.column_stack([trace["s_lane"], trace["others_lane"]])
        np.testing.assert_allclose(d, np.column_stack([p.d_m for p in paths]), atol=1e-9)
        np.testing.assert_array_equal(lanes, np.column_stack([p.lane for p in paths]))
        if episode < 20:
            kinematic = _traced(kin, sc, episode)[1].trace
            for key in ("ego_d", "ego_v", "unsafe", "others_v"):
                np.testing.assert_allclose(trace[key], kinematic[key], atol=1e-9, err_msg=key)


def _state(others: tuple[VehicleState, ...], **kw: object) -> State:
    base: dict[str, object] = dict(
        step=0,
        ego_d=200.0,
        ego_v=25.0,
        ego_lane=EGO_LANE,
        s_d=400.0,
        s_v=25.0,
        s_lane=0,
        s_indicating_right=True,
        others=others,
    )
    base.update(kw)
    return State(**base)  # type: ignore[arg-type]


def test_the_traces_eq6_over_arrays_is_each_states_eq6() -> None:
    """The trace's unsafe column (Eq. 6 over the episode's arrays, every vehicle) is State.is_unsafe of each
    step's state, in traffic episodes of IDM1 that are unsafe at some steps."""
    sc = _scenario(3)
    kin = KinematicSimulator(sc)
    kin.start()
    cfg = typed(overrides=["planner=idm1", "scenario=traffic"])
    plan = build_planner(cfg.planner, sc)
    unsafe_steps = 0
    for episode in range(40):
        spec = sample_episode(0, episode, sc, AGGR)
        states: list[State] = []
        result = run_episode(
            spec,
            plan,
            kin,
            sc,
            make_context(spec, plan, sc, cfg.prediction),
            keep_trace=True,
            on_step=lambda state, _accel, _planner, seen=states: seen.append(state),
        )
        expected = [float(state.is_unsafe(sc.min_gap_m)) for state in states]
        np.testing.assert_array_equal(result.trace["unsafe"], expected)
        unsafe_steps += int(sum(expected))
    assert unsafe_steps > 0  # the comparison saw unsafe steps, not only safe ones


def test_eq6_is_against_every_vehicle() -> None:
    near = VehicleState(207.0, 25.0, EGO_LANE, False)  # 7 m ahead in the ego's lane
    assert _state((near,)).is_unsafe(10.0)
    assert not _state((near._replace(lane=1),)).is_unsafe(10.0)
    assert not _state((near._replace(d_m=211.0),)).is_unsafe(10.0)
    assert _state((near._replace(d_m=191.0),)).is_unsafe(10.0)  # behind counts too
    assert _state((), s_d=205.0, s_lane=EGO_LANE).is_unsafe(10.0)


def test_idm_follows_the_nearest_vehicle_its_rule_picks() -> None:
    in_lane = VehicleState(260.0, 20.0, EGO_LANE, False)
    adjacent = VehicleState(230.0, 18.0, 1, True)
    far_left = VehicleState(215.0, 15.0, 0, True)
    behind = VehicleState(190.0, 30.0, EGO_LANE, False)
    state = _state((in_lane, adjacent, far_left, behind), s_d=300.0, s_lane=EGO_LANE)
    assert leader(LeaderRule.same_lane, state) == (260.0, 20.0)
    assert leader(LeaderRule.adjacent_indicating, state) == (230.0, 18.0)
    assert leader(LeaderRule.any_lane, state) == (215.0, 15.0)
    assert (
        leader(LeaderRule.adjacent_indicating, _state((adjacent._replace(indicating_right=False),)))
        is None
    )
    assert leader(LeaderRule.same_lane, _state((), s_d=250.0, s_lane=EGO_LANE)) == (250.0, 25.0)


def test_the_rows_traffic_columns_name_the_vehicle() -> None:
    """min_gap_m and the vehicle that set it, the first unsafe vehicle and S-S conflicts, on a built trace."""
    spec = sample_episode(0, 0, _scenario(3), AGGR)
    n = 5
    trace = {
        "ego_d": np.full(n, 100.0),
        "s_d": np.array([150.0, 140.0, 130.0, 120.0, 112.0]),
        "s_lane": np.array([1, 2, 2, 2, 2.0]),
        "others_d": np.array([[200.0, 106.0]] * n),
        "others_lane": np.array([[2.0, 1], [2, 1], [2, 2], [2, 2], [2, 2]]),
        "unsafe": np.array([0, 0, 1, 1, 0.0]),
    }
    got = traffic_metrics(spec, trace, 10.0)
    assert got["min_gap_m"] == 6.0 and got["min_gap_vehicle"] == 3
    assert got["first_unsafe_vehicle"] == 3
    assert got["vehicles"] == 3
    assert got["routes"] == " ".join(str(v.route) for v in spec.vehicles)
    # vehicles 1 and 3 within 10 m in lane 2 at steps 3 and 4 (14 m, then 6 m), 1 and 2 never
    assert got["s_conflict_steps"] == 1
    none_in_lane = {**trace, "s_lane": np.zeros(n), "others_lane": np.zeros((n, 2))}
    none_in_lane["others_d"] = np.array([[300.0, 400.0]] * n)
    quiet = traffic_metrics(spec, none_in_lane, 10.0)
    assert np.isnan(quiet["min_gap_m"]) and quiet["min_gap_vehicle"] == 0


def test_a_planner_with_a_prediction_of_one_vehicle_refuses_traffic() -> None:
    """A planner with a prediction plans in traffic only if it says so (``plans_in_traffic``): a plugin
    written for one vehicle stops with one line instead of ignoring vehicles 2..K."""

    class OneVehicle(SpapPlanner):
        plans_in_traffic = False

    cfg = typed(overrides=["planner=spap", "scenario=traffic"])
    with pytest.raises(ConfigError, match=r"scenario\.vehicles=3.*1 for planner spap"):
        OneVehicle(cfg.planner, cfg.scenario)
    for name in ("spap", "spap_agg", "mpc", "mpc_agg", "greedy", "greedy_agg"):
        cfg = typed(overrides=[f"planner={name}", "scenario=traffic"])
        assert build_planner(cfg.planner, cfg.scenario).plans_in_traffic


def test_one_vehicle_runs_keep_their_fingerprint() -> None:
    """The traffic keys act on nothing with one vehicle: a run saved before they existed resumes."""
    config = {"scenario": {"min_gap_m": 10.0, "vehicles": 1, "traffic_gap0_m": [20.0, 120.0]}}
    saved = {"scenario": {"min_gap_m": 10.0}}
    assert results_defining(config) == results_defining(saved)
    assert results_defining({"scenario": {"vehicles": 3}}) != results_defining(saved)


@pytest.mark.sumo
def test_a_spap_sweep_in_traffic_writes_its_columns_and_records_every_vehicle(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipelines.sweep",
            "planner=spap",
            "scenario=traffic",
            "episodes=40",
            "n_jobs=2",
            "record=[5]",
            "tracking=none",
            "progress=false",
            f"hydra.run.dir={out}",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    rows = pd.read_parquet(out / "episodes.parquet")
    assert (rows["vehicles"] == 3).all() and (rows["s_conflict_steps"] == 0).all()
    assert rows["routes"].str.split().map(len).eq(3).all()
    assert set(rows["min_gap_vehicle"]) <= {0, 1, 2, 3}
    from rerun.chunk import RrdReader

    (recording,) = (out / "recordings").glob("*.rrd")
    entities = {chunk.entity_path for chunk in RrdReader(str(recording)).stream()}
    # every vehicle on the road with its speed, route probabilities and union set
    assert {"/road/s", "/road/s2", "/road/s3", "/speed/s2", "/speed/s3"} <= entities
    assert {f"/prediction/s{j}/p{r}" for j in (2, 3) for r in (1, 2, 3)} <= entities
    assert {"/road/union", "/road/union_s2", "/road/union_s3"} <= entities


def test_the_traffic_config_composes_with_its_documented_keys() -> None:
    cfg = compose_config(overrides=["scenario=traffic", "scenario.vehicles=2"])
    assert cfg.scenario.vehicles == 2 and list(cfg.scenario.traffic_gap0_m) == [20.0, 120.0]


@settings(max_examples=60)
@given(seed=seeds, episode=episodes)
def test_the_placements_path_is_the_planners_model_of_s(seed: int, episode: int) -> None:
    """The placement's compiled path and the planners' ``kernels.s_path`` are the same arithmetic."""
    from spap.planners.kernels import s_path

    sc = _scenario(3)
    for vehicle in sample_episode(seed, episode, sc, AGGR).vehicles:
        d, _ = s_path(
            vehicle.d0_m,
            vehicle.v0_mps,
            vehicle.speed_gain_per_s,
            sc.desired_speed,
            sc.s_accel_min_mps2,
            vehicle.accel_max_mps2,
            sc.step_s,
            sc.n_steps,
        )
        np.testing.assert_array_equal(modelled_path(vehicle, sc).d_m, d)


@pytest.mark.sumo
def test_a_users_traffic_config_on_the_search_path_runs_table1(tmp_path: Path) -> None:
    """A user's own traffic scenario (a file on the search path built on scenario=traffic) runs Table I
    and prints its claims, as the built-in one does."""
    conf = tmp_path / "myconf" / "scenario"
    conf.mkdir(parents=True)
    (conf / "dense.yaml").write_text(
        "defaults:\n  - traffic\n  - _self_\n\nvehicles: 2\ntraffic_gap0_m: [20.0, 80.0]\n"
    )
    out = tmp_path / "run"
    result = run_cli(
        "pipelines.table1",
        SMOKE,
        "planners=[idm3,spap,mpc]",
        "scenario=dense",
        f"hydra.searchpath=[file://{tmp_path / 'myconf'}]",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == 0, result.stderr
    rows = pd.read_parquet(out / "episodes.parquet")
    assert (rows["vehicles"] == 2).all()
    assert (
        "exactly 100% safe (zero unsafe episodes): IDM3, MPC, SPAP" in result.stdout + result.stderr
    )
    # the paper's numbers are another scenario's: neither checked nor shown beside ours
    assert "(aim)" not in (out / "claims.md").read_text()
    header = (out / "table1.md").read_text().splitlines()[0]
    assert header.startswith("| planner | episodes | safety rate") and "paper" not in header


def test_every_vehicle_draws_its_speed_law_from_the_scenarios_box() -> None:
    """With S's speed law in a box, each vehicle's gain and maximum acceleration come from that box (a point
    box too: the same values as S's), each from the vehicle's own stream."""
    box = _scenario(3, s_speed_gain_box_per_s=[0.2, 0.9], s_accel_max_box_mps2=[1.0, 3.0])
    point = _scenario(3, s_speed_gain_box_per_s=[0.7, 0.7], s_accel_max_box_mps2=[1.5, 1.5])
    for episode in range(20):
        vehicles = sample_episode(0, episode, box, AGGR).vehicles
        assert all(0.2 <= v.speed_gain_per_s <= 0.9 for v in vehicles)
        assert all(1.0 <= v.accel_max_mps2 <= 3.0 for v in vehicles)
        assert len({v.speed_gain_per_s for v in vehicles}) == 3  # each its own draw
        assert {
            (v.speed_gain_per_s, v.accel_max_mps2)
            for v in sample_episode(0, episode, point, AGGR).vehicles
        } == {(0.7, 1.5)}
