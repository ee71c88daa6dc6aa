"""What SPAP and MPC share: the union set of S's possible steps in the ego's lane, SafetyEval, the fallback.

- **Traj / the union set** (Alg. 2): ``union_window`` is the union, over every feasible route and
  every parameter value still possible after Adapt, of the horizon steps in which S may be in the
  ego's lane. With S's longitudinal parameters in a box (``scenario=uncertain_speed``), S's position at
  each step is anywhere in its envelope [low, high] (``rollout.s_envelope``): it may enter as early as
  the high side allows and leave by the ramp as late as the low side allows, and the gap is the
  clearance to the envelope (behind: low - d_E, ahead: d_E - high).
- **SafetyEval / MinGap** (Alg. 2): for each action a, MinGap is the best, over follow-up
  accelerations f held constant afterwards, of the smallest |d_E - d_S| over the union set. The
  follow-ups are the action grid itself, which contains a_min (stay behind) and a_max (get ahead),
  so the continuation of a safe plan is again a plan on the grid: this is what makes Theorem 3.1
  hold step by step. A conflict that may last past the horizon also needs a terminal check: behind S
  with f <= 0 and no faster than S, or ahead with f >= 0 and no slower, so the gap can only grow
  afterwards. Unsafe iff MinGap <= delta_d_s.
- **The fallback**: if no action is safe (never under a conservative prediction from a safe start),
  the action with the largest MinGap (Alg. 1 as printed would keep u = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from spap.config.schema import ScenarioConfig
from spap.planners.kernels import conflict_steps, gap_profile, known_conflict, union_steps
from spap.planners.rollout import (
    EgoRolloutModel,
    EgoRollouts,
    SEnvelope,
    known_speed_law,
    s_envelope,
)
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.state import State

NO_CONFLICT_GAP_M = 100.0  # [m] paper Alg. 1-2: the initial "minimum gap", and MinGap's cap
ROUNDING_MARGIN_M = 1e-9  # [m] our rollouts and the simulator round differently in the last bits


class ConflictWindow(NamedTuple):
    """Horizon steps [start, stop) where S may be in the ego's lane, of a horizon of ``steps``.

    ``stop = steps + 1`` means the conflict may go on past the horizon: such a window is never
    empty, even when it starts past the horizon too.
    """

    start: int
    stop: int
    steps: int

    @classmethod
    def none(cls, steps: int) -> ConflictWindow:
        """No feasible route can put S in the ego's lane."""
        return cls(0, 0, steps)

    @property
    def beyond_horizon(self) -> bool:
        return self.stop > self.steps

    @property
    def empty(self) -> bool:
        return self.start >= self.stop and not self.beyond_horizon

    def horizon_steps(self) -> tuple[int, int]:
        """(first, last), 1-based and inclusive: the window's steps inside the horizon. A window that
        starts past the horizon is judged at the horizon's last step."""
        return min(self.start, self.steps), self.steps if self.beyond_horizon else self.stop - 1


def union_window(
    adapted: AdaptedPrediction,
    s_positions_m: np.ndarray,
    diverge_m: float,
    s_lower_m: np.ndarray | None = None,
) -> ConflictWindow:
    """The union over every feasible route and parameter of S's steps in the ego's lane (Traj, Alg. 2).

    ``s_positions_m`` (H+1,): S's positions, or the high side of its envelope with ``s_lower_m`` the low side.
    """
    return _window_and_exit(
        adapted, s_positions_m, s_positions_m if s_lower_m is None else s_lower_m, diverge_m
    )[0]


def _window_and_exit(
    adapted: AdaptedPrediction, s_high_m: np.ndarray, s_low_m: np.ndarray, diverge_m: float
) -> tuple[ConflictWindow, int]:
    """``union_window`` and route 3's latest ramp step (the first tau with d_S >= diverge on the envelope's low
    side), in one compiled call."""
    start, stop, exit_at = union_steps(
        s_high_m,
        s_low_m,
        adapted.entry_low_m,
        adapted.in_ego_lane,
        bool(adapted.feasible[1]),
        bool(adapted.feasible[2]),
        diverge_m,
    )
    return ConflictWindow(start, stop, len(s_high_m) - 1), exit_at


class Conflict(NamedTuple):
    """What one decision's union set fixes before any ego plan is looked at (H horizon steps).

    envelope: S's envelope, (H+1,) positions [m] and speeds [m/s] of its low and high sides (one trajectory
    when its parameters are known); window: the union set's steps, ``first..last`` the 1-based steps inside
    the horizon (1, 0: none); exit_at: route 3's latest ramp step; rows_stay / rows_exit: the reward-horizon
    steps in which a conflict that stays (route 2) or ends at the ramp (route 3) can occur;
    s_v_low_mps..s_v_high_mps: S's speeds after the horizon (each of its trajectories moves monotonically to
    v_d); limit_m: the threshold the gaps are judged against (delta_d_s and a rounding margin).
    """

    envelope: SEnvelope
    window: ConflictWindow
    first: int
    last: int
    exit_at: int
    rows_stay: int
    rows_exit: int
    s_v_low_mps: float
    s_v_high_mps: float
    limit_m: float


@dataclass(frozen=True)
class SafetyResult:
    """SafetyEval of one decision (A actions, F follow-ups, H horizon steps).

    safe: (A,) Theta_t == 0. min_gap_m: (A,) delta_d_t, MinGap over the union set.
    ego: the rollouts of every (action, follow-up); envelope: S's envelope (its positions [m] if known).
    last_bad_stay, last_bad_exit: (A, F) the last step within the reward horizon with |gap| <= the
        threshold for a conflict that stays (route 2) or ends at the ramp (route 3); ExpectedReward's input.
    pair_ok: (A, F) whether (action, follow-up) is safe against the whole union set (with the terminal check).
    s_ahead_m: (H,) S's position at tau = 1..H relative to the ego's now [m] (its envelope's low side);
    exit_at: route 3's latest ramp step.
    limit_m: the threshold the gaps are judged against (delta_d_s and a rounding margin).
    pair_gap_m: (A, F) MinGap of each (action, follow-up), capped at NO_CONFLICT_GAP_M.
    """

    actions: np.ndarray
    safe: np.ndarray
    min_gap_m: np.ndarray
    window: ConflictWindow
    ego: EgoRollouts
    envelope: SEnvelope
    last_bad_stay: np.ndarray
    last_bad_exit: np.ndarray
    pair_ok: np.ndarray
    s_ahead_m: np.ndarray
    exit_at: int
    limit_m: float
    pair_gap_m: np.ndarray


class SafetyEvaluator:
    """Alg. 2 for every action of a grid, over ``steps`` horizon steps.

    ``reward_steps`` (<= steps) bounds where ``SafetyResult.last_bad_*`` look (ExpectedReward's horizon).
    """

    def __init__(
        self,
        scenario: ScenarioConfig,
        actions: np.ndarray,
        steps: int,
        threshold_m: float,
        reward_steps: int | None = None,
    ) -> None:
        self.scenario, self.actions, self.steps, self.threshold_m = (
            scenario,
            actions,
            steps,
            threshold_m,
        )
        self.reward_steps = steps if reward_steps is None else min(reward_steps, steps)
        # follow-ups = the action grid
        self.rollouts = EgoRolloutModel(actions, actions, scenario, steps)

    def conflict(self, state: State, adapted: AdaptedPrediction, diverge_m: float) -> Conflict:
        """What the union set of ``adapted`` fixes for this decision, before any ego plan is looked at."""
        sc = self.scenario
        law = known_speed_law(adapted.s_box, sc)
        if law is None:  # an envelope
            envelope = s_envelope(state.s_d, state.s_v, adapted.s_box, sc, self.steps)
            window, exit_at = _window_and_exit(
                adapted, envelope.d_high_m, envelope.d_low_m, diverge_m
            )
            first, last, rows_exit, s_v_low, s_v_high = conflict_steps(
                window.start,
                window.stop,
                exit_at,
                self.steps,
                self.reward_steps,
                float(envelope.v_low_mps[-1]),
                float(envelope.v_high_mps[-1]),
                sc.desired_speed,
            )
        else:  # one path: it, its window and their numbers in one compiled call
            d, v, start, stop, exit_at, first, last, rows_exit, s_v_low, s_v_high = known_conflict(
                float(state.s_d),
                float(state.s_v),
                float(law[0]),
                sc.desired_speed,
                sc.s_accel_min_mps2,
                float(law[1]),
                sc.step_s,
                self.steps,
                adapted.entry_low_m,
                adapted.in_ego_lane,
                bool(adapted.feasible[1]),
                bool(adapted.feasible[2]),
                diverge_m,
                self.reward_steps,
            )
            envelope, window = SEnvelope(d, v, d, v), ConflictWindow(start, stop, self.steps)
        return Conflict(
            envelope,
            window,
            first,
            last,
            exit_at,
            self.reward_steps,
            rows_exit,
            s_v_low,
            s_v_high,
            self.limit_m,
        )

    @property
    def limit_m(self) -> float:
        """[m] The threshold gaps are judged against: delta_d_s and the rounding margin."""
        return self.threshold_m + ROUNDING_MARGIN_M

    def evaluate(
        self,
        state: State,
        adapted: AdaptedPrediction,
        diverge_m: float,
        ego: EgoRollouts | None = None,
    ) -> SafetyResult:
        """SafetyEval of every action against the union set of ``adapted`` (``ego``: the rollouts from
        ``state``, when already made)."""
        c = self.conflict(state, adapted, diverge_m)
        ego = self.rollouts(state.ego_v) if ego is None else ego
        s_low_ahead = c.envelope.d_low_m[1:] - state.ego_d
        s_high_ahead = s_low_ahead if c.envelope.is_path else c.envelope.d_high_m[1:] - state.ego_d
        window_min, behind_end, ahead_end, bad_stay, bad_exit = (
            gap_profile(  # (A, F) each; "bad": clearance <= limit
                ego.positions_m,
                s_low_ahead,
                s_high_ahead,
                c.limit_m,
                c.first,
                c.last,
                c.rows_stay,
                c.rows_exit,
            )
        )

        # (A, F): MinGap of each (action, follow-up)
        pair_gap = np.minimum(window_min, NO_CONFLICT_GAP_M)
        pair_ok = pair_gap > c.limit_m
        if c.window.beyond_horizon:
            pair_ok &= self._terminal_ok(
                behind_end, ahead_end, ego, c.s_v_low_mps, c.s_v_high_mps, c.limit_m
            )
        safe = pair_ok.any(axis=1)
        min_gap = np.where(
            safe, np.where(pair_ok, pair_gap, -np.inf).max(axis=1), pair_gap.max(axis=1)
        )
        return SafetyResult(
            self.actions,
            safe,
            min_gap,
            c.window,
            ego,
            c.envelope,
            bad_stay,
            bad_exit,
            pair_ok,
            s_low_ahead,
            c.exit_at,
            c.limit_m,
            pair_gap,
        )

    def _terminal_ok(
        self,
        behind_end: np.ndarray,
        ahead_end: np.ndarray,
        ego: EgoRollouts,
        s_v_low_mps: float,
        s_v_high_mps: float,
        limit_m: float,
    ) -> np.ndarray:
        """(A, F): after the horizon the gap can only grow, and starts above the threshold: behind every
        position S may be at with f <= 0 and no faster than its slowest speed, or ahead of all with f >= 0 and no
        slower than its fastest."""
        f = ego.followups[None, :]
        v_end = ego.speeds_mps[-1]
        behind = (behind_end > limit_m) & (f <= 0) & (v_end <= s_v_low_mps)
        ahead = (ahead_end > limit_m) & (f >= 0) & (v_end >= s_v_high_mps)
        ok: np.ndarray = behind | ahead
        return ok


def safest_action(min_gap_m: np.ndarray) -> int:
    """The fallback when no action is safe: the index of the largest MinGap."""
    return int(np.argmax(min_gap_m))
