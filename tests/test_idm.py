"""IDM physics and the three leader rules."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spap.config.planners import IdmPlannerConfig, LeaderRule
from spap.planners.idm import IdmConstants, IdmPlanner, idm_accel_mps2, is_leader
from spap.scenario.state import State
from spap.sim.dynamics import ballistic_step, bounded_accel
from tests.conftest import typed

_SCENARIO = typed().scenario


def _state(**kw: float) -> State:
    base = dict(
        step=0,
        ego_d=100.0,
        ego_v=25.0,
        ego_lane=2,
        s_d=130.0,
        s_v=25.0,
        s_lane=2,
        s_indicating_right=True,
    )
    base.update(kw)
    return State(**base)  # type: ignore[arg-type]


def _planner(rule: LeaderRule, scenario) -> IdmPlanner:  # type: ignore[no-untyped-def]
    cfg = IdmPlannerConfig(
        _target_="spap.planners.idm.IdmPlanner",
        name="idm",
        display_name="IDM",
        leader_rule=rule,
        desired_speed_mps=scenario.desired_speed,
    )
    return IdmPlanner(cfg, scenario)


def _drive(
    planner: IdmPlanner, scenario, ego_v: float, leader_d: float, leader_v: float, steps: int
):  # type: ignore[no-untyped-def]
    """Integrate the ego behind a constant-speed leader in its lane; return the state history."""
    ego_d, history = 0.0, []
    for k in range(steps):
        state = _state(step=k, ego_d=ego_d, ego_v=ego_v, s_d=leader_d, s_v=leader_v)
        history.append(state)
        accel = bounded_accel(ego_v, planner.plan(state), scenario.step_s, scenario.speed_limit_mps)
        ego_d, ego_v = ballistic_step(ego_d, ego_v, accel, scenario.step_s)
        leader_d += leader_v * scenario.step_s
    return history


def test_stops_standstill_gap_behind_a_stopped_leader(scenario) -> None:  # type: ignore[no-untyped-def]
    planner = _planner(LeaderRule.same_lane, scenario)
    history = _drive(planner, scenario, ego_v=25.0, leader_d=250.0, leader_v=0.0, steps=600)
    final = history[-1]
    bumper_gap = final.s_d - final.ego_d - scenario.vehicle_length_m
    assert final.ego_v < 0.05
    assert bumper_gap == pytest.approx(planner.config.standstill_gap_m, abs=0.5)
    # never touches the leader
    assert min(s.s_d - s.ego_d for s in history) > scenario.vehicle_length_m


def test_free_road_converges_to_desired_speed_and_never_exceeds_it(scenario) -> None:  # type: ignore[no-untyped-def]
    planner = _planner(LeaderRule.any_lane, scenario)
    # leader behind
    history = _drive(planner, scenario, ego_v=10.0, leader_d=-50.0, leader_v=0.0, steps=600)
    speeds = [s.ego_v for s in history]
    assert max(speeds) <= scenario.desired_speed + 1e-9
    assert speeds[-1] == pytest.approx(scenario.desired_speed, abs=0.3)


@settings(max_examples=200)
@given(v=st.floats(0, 30), gap=st.floats(0.5, 200), leader_v=st.floats(0, 30))
def test_accel_is_within_bounds_and_speed_within_limit(
    v: float, gap: float, leader_v: float
) -> None:
    scenario = _SCENARIO
    planner = _planner(LeaderRule.same_lane, scenario)
    accel = planner.plan(_state(ego_v=v, s_d=100.0 + gap + scenario.vehicle_length_m, s_v=leader_v))
    assert scenario.ego_accel_min_mps2 <= accel <= scenario.ego_accel_max_mps2
    next_v = (
        v + bounded_accel(v, accel, scenario.step_s, scenario.speed_limit_mps) * scenario.step_s
    )
    assert -1e-9 <= next_v <= scenario.speed_limit_mps + 1e-9  # rounding only


def test_closer_leader_means_harder_braking(scenario) -> None:  # type: ignore[no-untyped-def]
    cfg = _planner(LeaderRule.same_lane, scenario).config
    accels = [
        idm_accel_mps2(25.0, 25.0, gap, 25.0, IdmConstants.of(cfg))
        for gap in (5.0, 15.0, 40.0, 100.0)
    ]
    assert accels == sorted(accels)
    assert idm_accel_mps2(25.0, 25.0, None, 0.0, IdmConstants.of(cfg)) == pytest.approx(0.0)


@pytest.mark.parametrize(
    "rule, s_lane, indicating, leads",
    [
        (LeaderRule.same_lane, 2, True, True),
        (LeaderRule.same_lane, 1, True, False),
        (LeaderRule.adjacent_indicating, 1, True, True),
        (LeaderRule.adjacent_indicating, 1, False, False),
        (LeaderRule.adjacent_indicating, 0, True, False),
        (LeaderRule.any_lane, 0, False, True),
        (LeaderRule.any_lane, 3, True, False),  # on the ramp: gone
    ],
)
def test_leader_rules(rule: LeaderRule, s_lane: int, indicating: bool, leads: bool) -> None:
    assert is_leader(rule, _state(s_lane=s_lane, s_indicating_right=indicating)) is leads


@pytest.mark.parametrize("rule", list(LeaderRule))
def test_s_behind_is_never_a_leader(rule: LeaderRule) -> None:
    assert not is_leader(rule, _state(s_d=90.0, s_lane=2))
