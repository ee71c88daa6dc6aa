"""IDM1-3: the Intelligent Driver Model with three rules for when S is the leader.

IDM1 follows S only in the ego's lane, IDM2 also when S is in the adjacent
lane 1 indicating right, IDM3 whenever S is ahead on the highway (our reading
of the paper, docs/scenario.md). With several surrounding vehicles, the nearest
one ahead that its rule picks leads. Without a leader the ego runs free towards v_0.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from spap.config.planners import IdmPlannerConfig, LeaderRule
from spap.config.schema import ScenarioConfig
from spap.planners.base import Planner
from spap.scenario.lanes import EGO_LANE, HIGHWAY_LANES
from spap.scenario.state import State


class IdmConstants(NamedTuple):
    """What IDM's formula reads of its config, looked up once per planner (the formula runs every step)."""

    max_accel_mps2: float  # a
    accel_exponent: float  # delta
    standstill_gap_m: float  # s_0
    time_headway_s: float  # T
    sqrt_ab_twice_mps2: float  # 2 sqrt(a b)

    @classmethod
    def of(cls, config: IdmPlannerConfig) -> IdmConstants:
        return cls(
            config.max_accel_mps2,
            config.accel_exponent,
            config.standstill_gap_m,
            config.time_headway_s,
            2.0 * math.sqrt(config.max_accel_mps2 * config.comfortable_decel_mps2),
        )


def idm_accel_mps2(
    v_mps: float,
    v0_mps: float,
    gap_m: float | None,
    leader_v_mps: float,
    constants: IdmConstants,
) -> float:
    """IDM acceleration; ``gap_m`` is the bumper-to-bumper gap, None without a leader."""
    c = constants
    free = 1.0 - (v_mps / v0_mps) ** c.accel_exponent
    if gap_m is None:
        return c.max_accel_mps2 * free
    dv = v_mps - leader_v_mps
    # max(0, ...) and max(gap, 1e-3) as comparisons (the same values; the builtins' calls cost more)
    dynamic_m = v_mps * c.time_headway_s + v_mps * dv / c.sqrt_ab_twice_mps2
    s_star = c.standstill_gap_m + (dynamic_m if dynamic_m > 0.0 else 0.0)
    gap = 1e-3 if 1e-3 > gap_m else gap_m
    return c.max_accel_mps2 * (free - (s_star / gap) ** 2)


# the rules compared every step, looked up once (an enum member's lookup costs more than the comparison)
_ADJACENT_INDICATING, _ANY_LANE = LeaderRule.adjacent_indicating, LeaderRule.any_lane


def leads(rule: LeaderRule, ego_d_m: float, d_m: float, lane: int, indicating_right: bool) -> bool:
    """Whether a vehicle at ``d_m`` in ``lane`` leads the ego at ``ego_d_m`` under ``rule`` (it must be ahead in
    all rules)."""
    if d_m <= ego_d_m or lane >= HIGHWAY_LANES:
        return False
    if lane == EGO_LANE:
        return True
    if rule is _ADJACENT_INDICATING:
        return lane == EGO_LANE - 1 and indicating_right
    return rule is _ANY_LANE


def is_leader(rule: LeaderRule, state: State) -> bool:
    """Whether S (vehicle 1) is the ego's leader under ``rule``."""
    return leads(rule, state.ego_d, state.s_d, state.s_lane, state.s_indicating_right)


def leader(rule: LeaderRule, state: State) -> tuple[float, float] | None:
    """(position [m], speed [m/s]) of the nearest surrounding vehicle ahead that leads the ego under ``rule``;
    None: none does."""
    best = (state.s_d, state.s_v) if is_leader(rule, state) else None
    for other in state.others:
        if leads(rule, state.ego_d, other.d_m, other.lane, other.indicating_right) and (
            best is None or other.d_m < best[0]
        ):
            best = (other.d_m, other.v_mps)
    return best


class IdmPlanner(Planner):
    """IDM with the leader rule of ``config.leader_rule`` applied to the nearest vehicle it picks; output clipped
    to [a_min, a_max]."""

    config: IdmPlannerConfig
    config_class = IdmPlannerConfig

    def __init__(self, config: IdmPlannerConfig, scenario: ScenarioConfig) -> None:
        super().__init__(config, scenario)
        self._rule = LeaderRule(config.leader_rule)
        self._constants = IdmConstants.of(config)
        self._v0_mps = config.desired_speed_mps
        self._length_m = scenario.vehicle_length_m
        self._accel_range_mps2 = (scenario.ego_accel_min_mps2, scenario.ego_accel_max_mps2)

    def _plan(self, state: State) -> float:
        front = leader(self._rule, state)
        if front is None:
            accel = idm_accel_mps2(state.ego_v, self._v0_mps, None, state.s_v, self._constants)
        else:
            gap = front[0] - state.ego_d - self._length_m
            accel = idm_accel_mps2(state.ego_v, self._v0_mps, gap, front[1], self._constants)
        low, high = self._accel_range_mps2
        # min(max(accel, low), high), as bounded_accel writes it
        accel = low if accel < low else accel
        return high if accel > high else accel
