"""Worst-case greedy: the largest action SafetyEval judges safe; no probabilities, no samples (ours).

The ablation that isolates what ExpectedReward (paper Alg. 3) adds to SPAP: it adapts the
prediction and runs SPAP's SafetyEval (Alg. 2) on SPAP's action grid, then takes the largest
safe acceleration; if none is safe, the shared fallback (``safety.safest_action``). Theorem 3.1's
argument applies to it as to SPAP: every chosen action has a follow-up safe for the whole union set.
"""

from __future__ import annotations

import numpy as np

from spap.config.planners import GreedyPlannerConfig
from spap.config.schema import ScenarioConfig
from spap.planners.base import Diagnostics, EpisodeContext, Planner
from spap.planners.rollout import action_grid
from spap.planners.safety import SafetyEvaluator, safest_action
from spap.planners.spap import Evaluation
from spap.planners.traffic import (
    adapt_every_vehicle,
    combined_safety,
    safety_against_every_vehicle,
    vehicle_trackers,
)
from spap.scenario.state import State


def greedy_action(safe: np.ndarray, min_gap_m: np.ndarray) -> tuple[int, bool]:
    """(index of the largest safe action of an ascending grid, whether it was the no-safe-action fallback)."""
    if not safe.any():
        return safest_action(min_gap_m), True
    return int(np.flatnonzero(safe)[-1]), False


class GreedyPlanner(Planner):
    """Worst-case greedy: not told S's aggressiveness. With several surrounding vehicles, SafetyEval against
    every vehicle's union set (``traffic.combined_safety``), as SPAP's."""

    requires_prediction = True
    plans_in_traffic = True
    config: GreedyPlannerConfig
    config_class = GreedyPlannerConfig

    def __init__(self, config: GreedyPlannerConfig, scenario: ScenarioConfig) -> None:
        super().__init__(config, scenario)
        self.actions = action_grid(
            scenario.ego_accel_min_mps2, scenario.ego_accel_max_mps2, config.accel_step_mps2
        )
        steps = int(round(config.horizon_s / scenario.step_s))
        self.safety = SafetyEvaluator(scenario, self.actions, steps, config.safety_threshold_m)

    def _reset(self, context: EpisodeContext) -> None:
        self.trackers = vehicle_trackers(context.vehicle_predictions)
        self.tracker = self.trackers[0]  # S's

    def _plan(self, state: State) -> float:
        diverge_m = self.tracker.prediction.diverge_m
        if state.others:
            views, every = adapt_every_vehicle(self.trackers, state)
            _, results = safety_against_every_vehicle(self.safety, views, every, diverge_m)
            adapted, window = every[0], results[0].window
            safe, min_gap = combined_safety(results)
            traffic = tuple((a, r.window) for a, r in zip(every[1:], results[1:]))
        else:
            traffic = ()
            adapted = self.tracker.update(state)
            safety = self.safety.evaluate(state, adapted, diverge_m)
            safe, min_gap, window = safety.safe, safety.min_gap_m, safety.window
        index, fallback = greedy_action(safe, min_gap)
        self.fallback_steps += fallback
        next_speed = np.clip(
            state.ego_v + self.actions * self.scenario.step_s, 0.0, self.scenario.speed_limit_mps
        )
        # The recordings' candidates panel plots each action's value: here the next step's speed [m/s].
        evaluation = Evaluation(self.actions, safe, min_gap, next_speed, window)
        self.last_decision = Diagnostics(
            adapted=adapted, evaluation=evaluation, index=index, fallback=fallback, traffic=traffic
        )
        return float(self.actions[index])


class GreedyAggPlanner(GreedyPlanner):
    """Worst-case greedy told S's aggressiveness q_a (narrower lane-change gap support), as SPAP+agg is."""

    requires_aggressiveness = True
