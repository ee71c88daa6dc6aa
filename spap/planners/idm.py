"""IDM1-3: the Intelligent Driver Model with three rules for when S is the leader.

IDM1 follows S only in the ego's lane, IDM2 also when S is in the adjacent
lane 1 indicating right, IDM3 whenever S is ahead on the highway (our reading
of the paper, docs/scenario.md). Without a leader the ego runs free towards v_0.
"""

from __future__ import annotations

import math

from spap.config.planners import IdmPlannerConfig, LeaderRule
from spap.config.schema import ScenarioConfig
from spap.planners.base import Planner
from spap.scenario.lanes import EGO_LANE, HIGHWAY_LANES
from spap.scenario.state import State


def idm_accel_mps2(
    v_mps: float, v0_mps: float, gap_m: float | None, leader_v_mps: float, config: IdmPlannerConfig
) -> float:
    """IDM acceleration; ``gap_m`` is the bumper-to-bumper gap, None without a leader."""
    free = 1.0 - (v_mps / v0_mps) ** config.accel_exponent
    if gap_m is None:
        return config.max_accel_mps2 * free
    dv = v_mps - leader_v_mps
    s_star = config.standstill_gap_m + max(
        0.0,
        v_mps * config.time_headway_s
        + v_mps * dv / (2.0 * math.sqrt(config.max_accel_mps2 * config.comfortable_decel_mps2)),
    )
    gap = max(gap_m, 1e-3)
    return config.max_accel_mps2 * (free - (s_star / gap) ** 2)


def is_leader(rule: LeaderRule, state: State) -> bool:
    """Whether S is the ego's leader under ``rule`` (S must be ahead in all rules)."""
    if state.s_d <= state.ego_d or state.s_lane >= HIGHWAY_LANES:
        return False
    if state.s_lane == EGO_LANE:
        return True
    if rule is LeaderRule.adjacent_indicating:
        return state.s_lane == EGO_LANE - 1 and state.s_indicating_right
    return rule is LeaderRule.any_lane


class IdmPlanner(Planner):
    """IDM with the leader rule of ``config.leader_rule``; output clipped to [a_min, a_max]."""

    config: IdmPlannerConfig
    config_class = IdmPlannerConfig

    def __init__(self, config: IdmPlannerConfig, scenario: ScenarioConfig) -> None:
        super().__init__(config, scenario)
        self._rule = LeaderRule(config.leader_rule)

    def _plan(self, state: State) -> float:
        gap = state.gap_m - self.scenario.vehicle_length_m if is_leader(self._rule, state) else None
        accel = idm_accel_mps2(
            state.ego_v, self.config.desired_speed_mps, gap, state.s_v, self.config
        )
        return min(max(accel, self.scenario.ego_accel_min_mps2), self.scenario.ego_accel_max_mps2)
