"""MPC and MPC+agg: robust receding-horizon speed planning, a QP solved by DAQP (or OSQP).

Each decision solves, over the ego's accelerations u_0..u_{H-1} (the first step
on its own, then held over blocks of ``block_s``: move blocking), the QP

    minimise   mean_tau (v_E(tau) - v_max)^2 + w_a mean_j u_j^2 + w_j mean_j (u_j - u_{j-1})^2
    subject to a_min <= u_j <= a_max,  0 <= v_E(tau) <= v_max,
               ballistic dynamics (linear in u),
               the safety gap against the **union of all possible S trajectories of every
               feasible route** (worst case, no probabilities), adapted like SPAP's:
               behind:  d_E(tau) <= d_S(tau) - delta_d_s - margin  on the conflict window,
               ahead:   d_E(tau) >= d_S(tau) + delta_d_s + margin,
               and, if the conflict may last past the horizon, a terminal speed
               (behind: no faster than S will be; ahead: no slower), so holding the
               final speed keeps the gap growing.

The ahead/behind choice is made explicitly: both QPs are solved and the better
feasible plan is kept. The solver (``qp_solver``) is DAQP, a dual active-set
method for small dense QPs that returns the exact optimum, or OSQP (ADMM, each
branch its own instance, warm-started from its last solution); the matrices are
built once. Every solution is checked by simulating it; if neither is feasible,
the planner falls back to the grid action with the largest worst-case gap
(SPAP's SafetyEval) and counts a fallback.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import daqp
import numpy as np
import osqp
from scipy import sparse

from spap.config.planners import MpcPlannerConfig
from spap.config.schema import ScenarioConfig
from spap.planners.base import EpisodeContext, Planner
from spap.planners.kernels import ego_rollouts
from spap.planners.rollout import action_grid, s_trajectory
from spap.planners.safety import ConflictWindow, SafetyEvaluator, safest_action, union_window
from spap.prediction.adapt import PredictionTracker
from spap.scenario.state import State

BRANCHES = ("behind", "ahead")
OSQP_SETUP_SPEED_MPS = 25.0  # [m/s] speed of the set-up problem only: every solve replaces its vectors
_SOLVED = {int(osqp.SolverStatus.OSQP_SOLVED), int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE)}


@dataclass(frozen=True)
class Plan:
    """A solved branch: step accelerations (H,) [m/s^2], its cost (lower is better), the branch name."""

    accels_mps2: np.ndarray
    cost: float
    branch: str


def blocking_matrix(steps: int, block_steps: int) -> np.ndarray:
    """(H, nb) step accelerations from block values: step 0 alone, then blocks of ``block_steps``."""
    block_of_step = np.concatenate([[0], 1 + np.arange(steps - 1) // block_steps])
    return (block_of_step[:, None] == np.arange(block_of_step[-1] + 1)[None, :]).astype(float)


class EgoQp:
    """The QP's fixed structure over block accelerations z (u = B z).

    Rows: [z (nb); v(tau) - v0 (H); d(tau) - d0 - tau dt v0 (H)]; only their bounds and the
    linear cost change between decisions.
    """

    def __init__(self, steps: int, scenario: ScenarioConfig, config: MpcPlannerConfig) -> None:
        dt = scenario.step_s
        self.steps, self.dt, self.scenario, self.config = steps, dt, scenario, config
        tau = np.arange(1, steps + 1)[:, None]
        j = np.arange(steps)[None, :]
        self.blocks = blocking_matrix(steps, max(1, int(round(config.block_s / dt))))  # (H, nb)
        self.speed_rows = np.where(j < tau, dt, 0.0) @ self.blocks  # (H, nb)
        self.position_rows = np.where(j < tau, dt * dt * (tau - j - 0.5), 0.0) @ self.blocks  # (H, nb)
        nb = self.blocks.shape[1]
        matrix = sparse.vstack([sparse.identity(nb), sparse.csc_matrix(self.speed_rows),
                                sparse.csc_matrix(self.position_rows)], format="csc")
        jerk = np.diff(np.vstack([np.zeros((1, steps)), np.eye(steps)]), axis=0) @ self.blocks  # (H, nb): u_j - u_{j-1}
        self._jerk_first = jerk[0]  # u_0 - u_{-1}: u_{-1} (the last applied) enters the linear term
        hessian = (self.speed_rows.T @ self.speed_rows + config.accel_weight * self.blocks.T @ self.blocks
                   + config.jerk_weight * jerk.T @ jerk) * (2.0 / steps)
        self._hessian = sparse.csc_matrix(np.triu(hessian))
        self._matrix = matrix
        self._dense_hessian = np.ascontiguousarray(hessian)  # DAQP: dense H and the rows below the z bounds
        self._dense_rows = np.ascontiguousarray(np.vstack([self.speed_rows, self.position_rows]))
        self.solvers: dict[str, osqp.OSQP] = {}
        self.reset()

    def reset(self) -> None:
        """Fresh solvers: warm starts and OSQP's adapted step size must not carry over between episodes,
        or an episode's result would depend on which episodes its worker ran before (DAQP keeps no state)."""
        cfg, h = self.config, self.steps
        if cfg.qp_solver != "osqp":
            return
        v = OSQP_SETUP_SPEED_MPS
        lower, upper = self._bounds(v, np.zeros(h), ConflictWindow.none(h), "behind", (v, v))
        for branch in BRANCHES:
            solver = osqp.OSQP()
            solver.setup(P=self._hessian, q=self._linear(v, 0.0), A=self._matrix, l=lower, u=upper,
                         eps_abs=cfg.solver_eps, eps_rel=cfg.solver_eps, max_iter=cfg.solver_max_iter,
                         polishing=False, warm_starting=True, verbose=False)
            self.solvers[branch] = solver

    def _linear(self, v0: float, last_accel: float) -> np.ndarray:
        """(nb,) linear cost: speed error (v0 - v_max) and the jerk of the first step against ``last_accel``."""
        speed_error = v0 - self.scenario.speed_limit_mps
        return (2.0 / self.steps) * (self.speed_rows.sum(axis=0) * speed_error
                                     - self.config.jerk_weight * self._jerk_first * last_accel)

    def _bounds(self, v0: float, s_rel_m: np.ndarray, window: ConflictWindow, branch: str,
                s_speed_range: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """Row bounds for one decision; ``s_rel_m`` (H,) is d_S(tau) - d_E(0) - tau dt v0."""
        sc, cfg, h = self.scenario, self.config, self.steps
        nb = self.blocks.shape[1]
        lower = np.concatenate([np.full(nb, sc.ego_accel_min_mps2), np.full(h, -v0), np.full(h, -np.inf)])
        upper = np.concatenate([np.full(nb, sc.ego_accel_max_mps2), np.full(h, sc.speed_limit_mps - v0),
                                np.full(h, np.inf)])
        speed, position = nb, nb + h  # first row of each block of rows
        if window.empty:
            return lower, upper
        gap = cfg.safety_threshold_m + cfg.margin_m
        first, last = window.horizon_steps()
        steps = np.arange(first - 1, last)  # 0-based indices of the constrained steps
        if branch == "behind":
            upper[position + steps] = s_rel_m[steps] - gap
        else:
            lower[position + steps] = s_rel_m[steps] + gap
        if window.beyond_horizon:  # hold the final speed afterwards: S must not close in
            low_speed, high_speed = s_speed_range
            last = speed + h - 1
            if branch == "behind":
                upper[last] = min(upper[last], low_speed - v0)
            else:
                lower[last] = max(lower[last], high_speed - v0)
        return lower, upper

    def solve(self, state: State, s_d: np.ndarray, s_v: np.ndarray, window: ConflictWindow,
              last_accel: float) -> list[Plan]:
        """Feasible, verified plans of both branches (one if there is no conflict), best cost first."""
        h, dt, v0 = self.steps, self.dt, state.ego_v
        free_run_m = np.arange(1, h + 1) * dt * v0  # d0 + tau dt v0 is left out of the position rows
        s_rel = s_d[1:] - state.ego_d - free_run_m
        extremes = self._position_extremes(v0, free_run_m)
        v_d = self.scenario.desired_speed
        s_speed_range = (min(s_v[-1], v_d), max(s_v[-1], v_d))
        linear = self._linear(v0, last_accel)
        plans = []
        for branch in BRANCHES[:1] if window.empty else BRANCHES:
            lower, upper = self._bounds(v0, s_rel, window, branch, s_speed_range)
            if np.any(lower > upper) or not self._reachable(extremes, lower, upper):  # no plan can pass verification
                continue
            solved = self._solve_branch(branch, linear, lower, upper)
            if solved is None:
                continue
            blocks = np.clip(solved[0], self.scenario.ego_accel_min_mps2, self.scenario.ego_accel_max_mps2)
            if self._satisfies(blocks, lower, upper):
                plans.append(Plan(self.blocks @ blocks, solved[1], branch))
        return sorted(plans, key=lambda plan: plan.cost)

    def _solve_branch(self, branch: str, linear: np.ndarray, lower: np.ndarray,
                      upper: np.ndarray) -> tuple[np.ndarray, float] | None:
        """Block accelerations and cost (0.5 z'Hz + q'z) of one branch's QP, or None if not solved."""
        if self.config.qp_solver == "daqp":  # the first nb bounds are DAQP's simple bounds on z
            z, cost, flag, _ = daqp.solve(self._dense_hessian, linear, self._dense_rows, upper, lower)
            return (np.asarray(z), float(cost)) if flag >= 1 else None
        solver = self.solvers[branch]
        solver.update(q=linear, l=lower, u=upper)
        result = solver.solve(raise_error=False)
        if int(result.info.status_val) not in _SOLVED:
            return None
        return result.x, float(result.info.obj_val)

    def _position_extremes(self, v0: float, free_run_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(H,) position rows of full acceleration and of full braking from ``v0``: every plan lies between."""
        sc = self.scenario
        full = np.array([sc.ego_accel_max_mps2, sc.ego_accel_min_mps2])
        positions = ego_rollouts(v0, full, full, self.dt, sc.speed_limit_mps, self.steps)[0]  # (H, 2, 2)
        return positions[:, 0, 0] - free_run_m, positions[:, 1, 1] - free_run_m

    def _reachable(self, extremes: tuple[np.ndarray, np.ndarray], lower: np.ndarray, upper: np.ndarray) -> bool:
        """False when even full acceleration (or full braking) misses a position bound by more than the
        verification's slack, so the QP need not be solved."""
        farthest, nearest = extremes
        h, nb = self.steps, self.blocks.shape[1]
        slack = 0.5 * self.config.margin_m
        rows = slice(nb + h, nb + 2 * h)
        return bool(np.all(farthest >= lower[rows] - slack) and np.all(nearest <= upper[rows] + slack))

    def _satisfies(self, blocks: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
        """The plan meets every row within half the margin (the margin keeps it safe)."""
        rows = np.concatenate([blocks, self.speed_rows @ blocks, self.position_rows @ blocks])
        slack = 0.5 * self.config.margin_m
        return bool(np.all(rows >= lower - slack) and np.all(rows <= upper + slack))


class MpcPlanner(Planner):
    """MPC: not told S's aggressiveness."""

    requires_prediction = True
    config: MpcPlannerConfig
    config_class = MpcPlannerConfig

    def __init__(self, config: MpcPlannerConfig, scenario: ScenarioConfig) -> None:
        super().__init__(config, scenario)
        self.steps = int(round(config.horizon_s / scenario.step_s))
        self.qp = EgoQp(self.steps, scenario, config)
        grid = action_grid(scenario.ego_accel_min_mps2, scenario.ego_accel_max_mps2, config.fallback_accel_step_mps2)
        self.fallback = SafetyEvaluator(scenario, grid, self.steps, config.safety_threshold_m)
        self._last: dict[str, Any] = {}

    def _reset(self, context: EpisodeContext) -> None:
        self.tracker = PredictionTracker(context.prediction)
        self.qp.reset()
        self._last_accel = 0.0

    def _plan(self, state: State) -> float:
        adapted = self.tracker.update(state)
        s_d, s_v = s_trajectory(state.s_d, state.s_v, self.scenario, self.steps)
        window = union_window(adapted, s_d, self.tracker.prediction.diverge_m)
        plans = self.qp.solve(state, s_d, s_v, window, self._last_accel)
        if plans:
            best = plans[0]
            self._last = {"adapted": adapted, "window": window, "plan": best, "plans": plans, "fallback": False}
            self._last_accel = float(best.accels_mps2[0])
            return self._last_accel
        self.fallback_steps += 1
        safety = self.fallback.evaluate(state, adapted, self.tracker.prediction.diverge_m)
        self._last = {"adapted": adapted, "window": window, "plan": None, "fallback": True, "safety": safety}
        self._last_accel = float(safety.actions[safest_action(safety.min_gap_m)])
        return self._last_accel

    @property
    def diagnostics(self) -> dict[str, Any]:
        return self._last


class MpcAggPlanner(MpcPlanner):
    """MPC+agg: told S's aggressiveness q_a (narrower union sets)."""

    requires_aggressiveness = True
