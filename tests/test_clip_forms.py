"""The per-step clips written as comparisons equal the ``min(max(...))`` they stand for, bit for bit.

``bounded_accel``, S's speed law, IDM's formula and its output clip run every step of every episode and spell
their clips as two comparisons (builtin calls cost more than the arithmetic there). Each is held here to the
plain ``min``/``max`` version on any floats, NaN, infinities and signed zeros included.
"""

from __future__ import annotations

import math
import struct
from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from spap.config.planners import IdmPlannerConfig, LeaderRule
from spap.planners.idm import IdmConstants, IdmPlanner, idm_accel_mps2
from spap.scenario.state import State
from spap.scenario.vehicle import s_accel_mps2
from spap.sim.dynamics import bounded_accel
from tests.conftest import typed

_SCENARIO = typed().scenario
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, -0.0])
FINITE = st.floats(-1e6, 1e6) | st.sampled_from([0.0, -0.0])


def _bits(value: float) -> bytes:
    """The float's IEEE bits (tells -0.0 from 0.0 and one NaN from another value)."""
    return struct.pack("<d", value)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or _bits(a) == _bits(b)


@settings(max_examples=500)
@given(
    speed=ANY_FLOAT,
    accel=ANY_FLOAT,
    step=st.floats(0.01, 1.0),
    v_max=st.floats(0.0, 100.0) | st.just(math.inf),
)
def test_bounded_accel_is_min_of_max(speed: float, accel: float, step: float, v_max: float) -> None:
    plain = min(max(accel, -speed / step), (v_max - speed) / step)
    assert _same(bounded_accel(speed, accel, step, v_max), plain)


@settings(max_examples=500)
@given(
    speed=ANY_FLOAT,
    gain=ANY_FLOAT,
    accel_max=ANY_FLOAT,
    accel_min=st.floats(-10.0, -0.01),
)
def test_the_speed_law_is_min_of_max(
    speed: float, gain: float, accel_max: float, accel_min: float
) -> None:
    scenario = replace(_SCENARIO, s_accel_min_mps2=accel_min)
    plain = min(max(gain * (scenario.desired_speed - speed), scenario.s_accel_min_mps2), accel_max)
    assert _same(s_accel_mps2(speed, scenario, gain, accel_max), plain)


def _plain_idm(v: float, v0: float, gap: float, leader_v: float, c: IdmConstants) -> float:
    """IDM with a leader in its textbook form (the reference of ``idm_accel_mps2``)."""
    free = 1.0 - (v / v0) ** c.accel_exponent
    s_star = c.standstill_gap_m + max(
        0.0, v * c.time_headway_s + v * (v - leader_v) / c.sqrt_ab_twice_mps2
    )
    return c.max_accel_mps2 * (free - (s_star / max(gap, 1e-3)) ** 2)


_CONSTANTS = IdmConstants(1.5, 4.0, 2.0, 1.5, 2.0 * math.sqrt(1.5 * 2.0))
_IDM1 = IdmPlannerConfig(
    _target_="spap.planners.idm.IdmPlanner",
    name="idm",
    display_name="IDM",
    leader_rule=LeaderRule.same_lane,
    desired_speed_mps=_SCENARIO.desired_speed,
)


@settings(max_examples=500)
@given(v=FINITE, gap=ANY_FLOAT, leader_v=FINITE)
def test_idm_with_a_leader_is_the_textbook_formula(v: float, gap: float, leader_v: float) -> None:
    got = idm_accel_mps2(v, 25.0, gap, leader_v, _CONSTANTS)
    assert _same(got, _plain_idm(v, 25.0, gap, leader_v, _CONSTANTS))


@settings(max_examples=300)
@given(ego_v=st.floats(0.0, 40.0), gap=st.floats(-4.9, 200.0), s_v=st.floats(0.0, 40.0))
def test_idm_planner_output_is_its_formula_clipped_by_min_of_max(
    ego_v: float, gap: float, s_v: float
) -> None:
    state = State(0, 100.0, ego_v, 2, 100.0 + gap + _SCENARIO.vehicle_length_m, s_v, 2, False)
    gap_m = state.s_d - state.ego_d - _SCENARIO.vehicle_length_m  # the gap the planner sees
    raw = idm_accel_mps2(ego_v, _IDM1.desired_speed_mps, gap_m, s_v, IdmConstants.of(_IDM1))
    plain = min(max(raw, _SCENARIO.ego_accel_min_mps2), _SCENARIO.ego_accel_max_mps2)
    assert _same(IdmPlanner(_IDM1, _SCENARIO)._plan(state), plain)


@settings(max_examples=300)
@given(ego_v=st.floats(0.0, 40.0))
def test_idm_planner_without_a_leader_is_the_free_road_formula_clipped(ego_v: float) -> None:
    state = State(0, 100.0, ego_v, 2, 150.0, 20.0, 0, False)  # S in lane 0: no leader for IDM1
    raw = idm_accel_mps2(ego_v, _IDM1.desired_speed_mps, None, 20.0, IdmConstants.of(_IDM1))
    plain = min(max(raw, _SCENARIO.ego_accel_min_mps2), _SCENARIO.ego_accel_max_mps2)
    assert _same(IdmPlanner(_IDM1, _SCENARIO)._plan(state), plain)
