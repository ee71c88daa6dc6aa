"""SPAP and SPAP+agg: speculative planning with adaptive prediction (paper Algorithms 1-3).

Every decision, vectorised over actions x follow-ups x horizon (x samples):

- **Adapt** the prediction to S's lane history (``PredictionTracker``).
- **SafetyEval** (Alg. 2): for each action a, MinGap is the best, over
  follow-up accelerations f held constant afterwards, of the smallest
  |d_E - d_S| over the union set of S's possible steps in the ego's lane. The
  follow-ups are the action grid itself, which contains a_min (stay behind)
  and a_max (get ahead), so the continuation of a safe plan is again a plan
  on the grid: this is what makes Theorem 3.1 hold step by step. A conflict
  that may last past the horizon also needs a terminal check: behind S with
  f <= 0 and no faster than S, or ahead with f >= 0 and no slower, so the gap
  can only grow afterwards. Unsafe iff MinGap <= delta_d_s.
- **ExpectedReward** (Alg. 3): N_s samples of the entry point per feasible
  route, drawn afresh for every action (Alg. 1 calls Alg. 3 once per a_t;
  ``samples_per_action: false`` shares one set); for each sample, the best
  follow-up that keeps that sample safe within the reward horizon; Q of a
  plan is the sum of v_E over that horizon (Eq. 9). Weighted by p'_i. The
  reward horizon is shorter than the safety horizon: with the two equal, the
  best plan closes on S exactly at the horizon's end, which the next step
  pushes one step further, so SPAP would never close in.
- **Speculative planning** (Alg. 1): among safe actions the one with the
  largest phi(Omega, delta_d) = Omega / H + w * min(delta_d, cap) (ties: the
  larger acceleration, as Alg. 1's ">=" does). If no action is safe (never
  under a conservative prediction from a safe start), our fallback takes the
  action with the largest MinGap (Alg. 1 as printed would keep u = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from spap.config.schema import PlannerConfig, ScenarioConfig, require_all
from spap.planners.base import EpisodeContext, Planner
from spap.planners.kernels import best_reward_by_start, gap_profile
from spap.planners.rollout import (ConflictWindow, EgoRolloutModel, EgoRollouts, action_grid, entry_steps, exit_step,
                                   s_trajectory, union_window)
from spap.prediction.adapt import AdaptedPrediction, PredictionTracker
from spap.scenario.spec import PLANNER_STREAM, episode_rng
from spap.sim.state import State

NO_CONFLICT_GAP_M = 100.0  # [m] paper Alg. 1-2: the initial "minimum gap"
ROUNDING_MARGIN_M = 1e-9  # [m] our rollouts and the simulator round differently in the last bits


@dataclass
class SpapPlannerConfig(PlannerConfig):
    """SPAP's parameters (all ours except N_s's default, the paper's sweet spot)."""

    n_samples: int = 50  # [-] N_s, samples per feasible route (paper Table II: 50)
    accel_step_mps2: float = 0.5  # [m/s^2] delta_a of the action grid
    horizon_s: float = 8.0  # [s] planning horizon: time to stop from 30 m/s at a_min, or reach it from 15
    safety_threshold_m: float = 10.0  # [m] delta_d_s, = scenario.min_gap_m
    gap_weight_per_s: float = 0.01  # [1/s] w in phi: (m/s) of mean speed traded per m of MinGap
    gap_cap_m: float = 30.0  # [m] MinGap counted in phi up to this
    reward_horizon_s: float = 1.0  # [s] horizon of Q in ExpectedReward (<= horizon_s), calibrated
    samples_per_action: bool = True  # paper Alg. 1 calls Alg. 3 per action, which draws its own N_s samples

    def __post_init__(self) -> None:
        checks: list[tuple[str, object, bool, str]] = [("planner.n_samples", self.n_samples, self.n_samples >= 1, ">= 1"),
                  ("planner.accel_step_mps2", self.accel_step_mps2, self.accel_step_mps2 > 0, "> 0"),
                  ("planner.horizon_s", self.horizon_s, self.horizon_s > 0, "> 0"),
                  ("planner.safety_threshold_m", self.safety_threshold_m, self.safety_threshold_m >= 0, ">= 0"),
                  ("planner.gap_weight_per_s", self.gap_weight_per_s, self.gap_weight_per_s >= 0, ">= 0"),
                  ("planner.gap_cap_m", self.gap_cap_m, self.gap_cap_m >= 0, ">= 0"),
                  ("planner.reward_horizon_s", self.reward_horizon_s,
                   0 < self.reward_horizon_s <= self.horizon_s, "in (0, horizon_s]")]
        require_all(checks)


@dataclass(frozen=True)
class Evaluation:
    """Per-action results of one decision (A = number of actions)."""

    actions: np.ndarray  # (A,) [m/s^2]
    safe: np.ndarray  # (A,) Theta_t == 0
    min_gap_m: np.ndarray  # (A,) delta_d_t, MinGap over the union set
    expected_reward: np.ndarray  # (A,) Omega_t / H, mean ego speed over the horizon [m/s]
    window: ConflictWindow
    reward_samples: np.ndarray | None = None  # (A, N) each sample's p'-weighted max Q / H [m/s]; mean = expected_reward


class SafetyEvaluator:
    """Alg. 2 and 3 for one decision; shared by SPAP and the reference tests."""

    def __init__(self, scenario: ScenarioConfig, actions: np.ndarray, steps: int, threshold_m: float,
                 reward_steps: int | None = None, keep_samples: bool = False) -> None:
        self.scenario, self.actions, self.steps, self.threshold_m = scenario, actions, steps, threshold_m
        self.keep_samples = keep_samples  # also return each sample's reward (the sampling-sensitivity check)
        self.reward_steps = steps if reward_steps is None else min(reward_steps, steps)
        self.rollouts = EgoRolloutModel(actions, actions, scenario, steps)  # follow-ups = the action grid

    def evaluate(self, state: State, adapted: AdaptedPrediction, entry_points_m: np.ndarray,
                 diverge_m: float) -> Evaluation:
        """SafetyEval and ExpectedReward for every action.

        ``entry_points_m``: samples of d_lc^2, (N,) shared by all actions or (A, N), one set per action.
        """
        s_d, s_v = s_trajectory(state.s_d, state.s_v, self.scenario, self.steps)
        ego = self.rollouts(state.ego_v)
        window = union_window(adapted, s_d, diverge_m)
        first, last = (1, 0) if window.empty else window.horizon_steps()
        limit_m = self.threshold_m + ROUNDING_MARGIN_M
        exit_at = exit_step(s_d, diverge_m)
        window_min, gap_end, bad_stay, bad_exit = gap_profile(  # (A, F) each; "bad": last step with |gap| <= limit
            ego.positions_m, s_d[1:] - state.ego_d, limit_m, first, last,
            self._reward_rows(self.steps + 1), self._reward_rows(exit_at))

        pair_gap = np.minimum(window_min, NO_CONFLICT_GAP_M)  # (A, F): MinGap of each (action, follow-up)
        pair_ok = pair_gap > limit_m
        if window.beyond_horizon:
            pair_ok &= self._terminal_ok(gap_end, ego, s_v, limit_m)
        safe = pair_ok.any(axis=1)
        min_gap = np.where(safe, np.where(pair_ok, pair_gap, -np.inf).max(axis=1), pair_gap.max(axis=1))

        reward, samples = self._expected_reward(adapted, ego, (bad_stay, bad_exit), s_d, entry_points_m)
        return Evaluation(self.actions, safe, min_gap, reward / self.reward_steps, window,
                          None if samples is None else samples / self.reward_steps)

    def _reward_rows(self, stop: int) -> int:
        """Steps 1..rows of the reward horizon in which a conflict ending at ``stop`` (exclusive) can occur."""
        return min(stop, self.reward_steps + 1) - 1

    def _terminal_ok(self, gap_end: np.ndarray, ego: EgoRollouts, s_v: np.ndarray, limit_m: float) -> np.ndarray:
        """(A, F): after the horizon the gap can only grow, and starts above the threshold."""
        v_d = self.scenario.desired_speed
        s_v_low, s_v_high = min(s_v[-1], v_d), max(s_v[-1], v_d)  # S's speed moves monotonically to v_d
        f = ego.followups[None, :]
        v_end = ego.speeds_mps[-1]
        behind = (gap_end > 0) & (f <= 0) & (v_end <= s_v_low)
        ahead = (gap_end < 0) & (f >= 0) & (v_end >= s_v_high)
        return (np.abs(gap_end) > limit_m) & (behind | ahead)

    def _expected_reward(self, adapted: AdaptedPrediction, ego: EgoRollouts, last_bad: tuple[np.ndarray, np.ndarray],
                         s_d: np.ndarray, entry_points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(A,) Alg. 3: sum over feasible routes of p'_i times the mean over samples of max_f Q; with
        ``keep_samples`` also (A, N), each sample's sum over routes (its mean over samples is the same
        expectation, summed in another order, so it is kept apart from the planner's own sum).

        ``last_bad``: (A, F) last unsafe step within the reward horizon for a conflict that stays
        (route 2) and one that ends at the ramp (route 3).
        """
        plan_reward = ego.speeds_mps[:self.reward_steps].sum(axis=0)  # (A, F) Q: sum of v_E over the reward horizon
        free = plan_reward.max(axis=1)  # (A,) no conflict: the best follow-up is unconstrained
        if adapted.entry_is_uncertain:
            starts = np.minimum(entry_steps(s_d, entry_points_m), self.reward_steps + 1)
        else:  # S is in the lane, may be entering now, or cannot enter: only the samples' shape matters
            starts = np.ones(entry_points_m.shape, dtype=np.intp)
        starts = np.broadcast_to(starts, (len(self.actions), starts.shape[-1]))  # (A, N)
        total = np.zeros(len(self.actions))
        per_sample = np.zeros(starts.shape) if self.keep_samples else None
        for route in range(3):
            p = adapted.probs[route]
            if not adapted.feasible[route] or p == 0:
                continue
            if route == 0:
                total += p * free
                values = free[:, None]
            else:
                # A sample (start s) is safe under (a, f) iff its last unsafe step comes before s; what may
                # happen past the horizon is SafetyEval's concern (its terminal check), not the reward's.
                table = best_reward_by_start(plan_reward, last_bad[route - 1], self.reward_steps)  # (A, T + 1)
                values = np.take_along_axis(table, starts - 1, axis=1)  # (A, N)
                total += p * values.mean(axis=1)  # (A,): the mean over samples
            if per_sample is not None:
                per_sample += p * values
        weight = adapted.probs[adapted.feasible].sum()
        if weight <= 0:
            return free, None if per_sample is None else np.broadcast_to(free[:, None], starts.shape).copy()
        return total / weight, None if per_sample is None else per_sample / weight


class SpapPlanner(Planner):
    """SPAP: not told S's aggressiveness."""

    requires_prediction = True
    config: SpapPlannerConfig
    config_class = SpapPlannerConfig

    def __init__(self, config: SpapPlannerConfig, scenario: ScenarioConfig) -> None:
        super().__init__(config, scenario)
        self.actions = action_grid(scenario.ego_accel_min_mps2, scenario.ego_accel_max_mps2, config.accel_step_mps2)
        steps = int(round(config.horizon_s / scenario.step_s))
        reward_steps = int(round(config.reward_horizon_s / scenario.step_s))
        self.evaluator = SafetyEvaluator(scenario, self.actions, steps, config.safety_threshold_m, reward_steps)
        self._last: dict[str, Any] = {}

    def _reset(self, context: EpisodeContext) -> None:
        self.tracker = PredictionTracker(context.prediction)
        self.rng = episode_rng(context.seed, context.episode, PLANNER_STREAM)

    def _plan(self, state: State) -> float:
        adapted = self.tracker.update(state)
        shape = (len(self.actions),) if self.config.samples_per_action else ()
        uniforms = self.rng.random((*shape, self.config.n_samples, 2))  # every step, so later draws never depend on use
        entries = (self.tracker.sample_entry_points(adapted, uniforms) if adapted.entry_is_uncertain
                   else np.full(uniforms.shape[:-1], np.nan))  # unused (ExpectedReward needs their shape only)
        result = self.evaluator.evaluate(state, adapted, entries, self.tracker.prediction.diverge_m)
        index, fallback = choose_action(result, self.config)
        self.fallback_steps += fallback
        self._last = {"adapted": adapted, "evaluation": result, "index": index, "fallback": fallback}
        return float(result.actions[index])

    @property
    def diagnostics(self) -> dict[str, Any]:
        return self._last


class SpapAggPlanner(SpapPlanner):
    """SPAP+agg: told S's aggressiveness q_a, which narrows the lane-change gap support."""

    requires_aggressiveness = True


def safe_phi(expected_reward: np.ndarray, min_gap_m: np.ndarray, safe: np.ndarray,
             config: SpapPlannerConfig) -> np.ndarray:
    """(..., A) phi(Omega, delta_d) of Alg. 1 for the safe actions, -inf for the others."""
    phi = expected_reward + config.gap_weight_per_s * np.minimum(min_gap_m, config.gap_cap_m)
    return np.where(safe, phi, -np.inf)


def last_argmax(values: np.ndarray) -> np.ndarray:
    """(...) index of the last maximum along the last axis: Alg. 1's ">=" keeps the larger action on ties."""
    flipped = np.argmax(values[..., ::-1], axis=-1)
    return values.shape[-1] - 1 - flipped


def choose_action(result: Evaluation, config: SpapPlannerConfig) -> tuple[int, bool]:
    """Alg. 1: index of the chosen action and whether it was the no-safe-action fallback."""
    if not result.safe.any():
        return int(np.argmax(result.min_gap_m)), True
    return int(last_argmax(safe_phi(result.expected_reward, result.min_gap_m, result.safe, config))), False
