"""MPC and MPC+agg: robust receding-horizon speed planning, a QP solved by DAQP (or OSQP).

Each decision solves, over the ego's accelerations u_0..u_{H-1} (the first step
on its own, then held over blocks of ``block_s``: move blocking), the QP

    minimise   mean_tau (v_E(tau) - v_max)^2 + w_a mean_j u_j^2 + w_j mean_j (u_j - u_{j-1})^2
    subject to a_min <= u_j <= a_max,  0 <= v_E(tau) <= v_max,
               ballistic dynamics (linear in u),
               the safety gap against the **union of all possible S trajectories of every
               feasible route** (worst case, no probabilities), adapted like SPAP's; with S's
               parameters in a box, against its envelope [low, high] (``rollout.s_envelope``):
               behind:  d_E(tau) <= d_S,low(tau) - delta_d_s - margin  on the conflict window,
               ahead:   d_E(tau) >= d_S,high(tau) + delta_d_s + margin,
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

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import daqp
import numpy as np
import osqp
from scipy import sparse

from spap.config.checks import require
from spap.config.planners import MpcPlannerConfig
from spap.config.schema import ScenarioConfig
from spap.planners.base import Diagnostics, EpisodeContext, Planner
from spap.planners.daqp_workspace import DaqpWorkspace
from spap.planners.fused_traffic import FIRST, LAST, TERMINAL
from spap.planners.qp_rows import branch_bounds, linear_cost, traffic_choices, verified_plan
from spap.planners.rollout import SEnvelope, action_grid
from spap.planners.safety import Conflict, SafetyEvaluator, safest_action
from spap.planners.traffic import (
    VehicleConflicts,
    adapt_every_vehicle,
    combined_safety,
    conflicts_of_every_vehicle,
    safety_against_every_vehicle,
    vehicle_trackers,
)
from spap.scenario.state import State

BRANCHES = ("behind", "ahead")
# [-] ours: the bounded-row matrices and their DAQP workspaces kept (~50 kB each)
WINDOW_CACHE_SIZE = 512
# [m/s] speed of the set-up problem only: every solve replaces its vectors
OSQP_SETUP_SPEED_MPS = 25.0
_SOLVED = {int(osqp.SolverStatus.OSQP_SOLVED), int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE)}


@dataclass(frozen=True)
class WindowRows:
    """The bounded rows of the decisions with one conflict window: the z bounds, the speeds, the window's positions.

    verified: (H + W, nb) every speed row and the window's position rows (a plan is checked against all).
    solved: the rows DAQP gets: the speeds only where their slope may change (the last step of each block and the
        horizon's end: within a block the speed is linear in tau, so bounds there bound it everywhere; DAQP's
        solution is the same, with 17 speed rows instead of 80), and the window's positions.
    solved_index: (nb + 17 + W,) where the solved rows' bounds are in the bounded rows' (z first).
    """

    verified: np.ndarray
    solved: np.ndarray
    solved_index: np.ndarray
    # DAQP set up for ``solved`` (a window's rows; None: each QP is solved afresh)
    daqp: DaqpWorkspace | None = None


class Plan(NamedTuple):
    """A solved branch: step accelerations (H,) [m/s^2], its cost (lower is better), the branch name, and
    its smallest clearance [m] to S's envelope on the conflict window (inf without a window)."""

    accels_mps2: np.ndarray
    cost: float
    branch: str
    min_gap_m: float = np.inf


def _cost(plan: Plan) -> float:
    return plan.cost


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
        # (H, nb)
        self.position_rows = np.where(j < tau, dt * dt * (tau - j - 0.5), 0.0) @ self.blocks
        nb = self.blocks.shape[1]
        matrix = sparse.vstack(
            [
                sparse.identity(nb),
                sparse.csc_matrix(self.speed_rows),
                sparse.csc_matrix(self.position_rows),
            ],
            format="csc",
        )
        # (H, nb): u_j - u_{j-1}
        jerk = np.diff(np.vstack([np.zeros((1, steps)), np.eye(steps)]), axis=0) @ self.blocks
        self._jerk_first = jerk[0]  # u_0 - u_{-1}: u_{-1} (the last applied) enters the linear term
        hessian = (
            self.speed_rows.T @ self.speed_rows
            + config.accel_weight * self.blocks.T @ self.blocks
            + config.jerk_weight * jerk.T @ jerk
        ) * (2.0 / steps)
        self._hessian = sparse.csc_matrix(np.triu(hessian))
        self._matrix = matrix
        # DAQP: dense H and the rows below the z bounds
        self._dense_hessian = np.ascontiguousarray(hessian)
        self._dense_rows = np.ascontiguousarray(np.vstack([self.speed_rows, self.position_rows]))
        self._window_rows_cache: dict[
            tuple[int, int], WindowRows
        ] = {}  # window steps -> its bounded rows
        # a traffic QP's bounded position rows -> its bounded rows and their indices among every row
        self._traffic_rows_cache: dict[bytes, tuple[WindowRows, np.ndarray]] = {}
        self._block_of_step = self.blocks.argmax(axis=1)  # (H,) the block of each step
        new_block = np.append(self._block_of_step[1:] != self._block_of_step[:-1], True)
        # tau - 1 of the speeds after each block's last step
        self._speed_kinks = np.flatnonzero(new_block)
        # (nb,) the linear cost's speed part, per m/s of error
        self._speed_row_sums = self.speed_rows.sum(axis=0)
        self._tau_dt = np.arange(1, steps + 1) * dt  # [s] tau dt, tau = 1..H
        # [m] a verified plan meets every row within half the margin
        self._slack_m = 0.5 * config.margin_m
        self._bound_constants = (
            config.safety_threshold_m + config.margin_m,
            nb,
            scenario.ego_accel_min_mps2,
            scenario.ego_accel_max_mps2,
            scenario.speed_limit_mps,
            dt,
            self._slack_m,
        )
        self.solvers: dict[str, osqp.OSQP] = {}
        self.reset()

    def reset(self) -> None:
        """Fresh solvers: warm starts and OSQP's adapted step size must not carry over between episodes,
        or an episode's result would depend on which episodes its worker ran before (DAQP keeps no state)."""
        cfg, h = self.config, self.steps
        if cfg.qp_solver != "osqp":
            return
        v = OSQP_SETUP_SPEED_MPS
        far = np.full(h + 1, np.inf)
        lower, upper, _ = self._bounds(v, 0.0, SEnvelope(far, far, far, far), (1, 0), False, (v, v))
        for branch in BRANCHES:
            solver = osqp.OSQP()
            solver.setup(
                P=self._hessian,
                q=self._linear(v, 0.0),
                A=self._matrix,
                l=self._full(lower[0], (1, 0), -np.inf),
                u=self._full(upper[0], (1, 0), np.inf),
                eps_abs=cfg.solver_eps,
                eps_rel=cfg.solver_eps,
                max_iter=cfg.solver_max_iter,
                polishing=False,
                warm_starting=True,
                verbose=False,
            )
            self.solvers[branch] = solver

    def _linear(self, v0: float, last_accel: float) -> np.ndarray:
        """(nb,) linear cost: speed error (v0 - v_max) and the jerk of the first step against ``last_accel``."""
        return linear_cost(
            float(v0),
            self.scenario.speed_limit_mps,
            float(last_accel),
            self._speed_row_sums,
            self._jerk_first,
            self.config.jerk_weight,
            self.steps,
        )

    def _bounds(
        self,
        v0: float,
        ego_d: float,
        envelope: SEnvelope,
        steps: tuple[int, int],
        terminal: bool,
        s_speed_range: tuple[float, float],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(2, rows) lower and upper bounds of the behind and ahead branches over the bounded rows (the z bounds,
        the speeds, the positions on the window's 1-based ``steps``: ``qp_rows``), and (2,) whether each branch can
        pass verification; ``terminal``: the conflict may last past the horizon."""
        return branch_bounds(
            float(v0),
            float(ego_d),
            envelope.d_low_m,
            envelope.d_high_m,
            self._tau_dt,
            steps[0],
            steps[1],
            terminal,
            float(s_speed_range[0]),
            float(s_speed_range[1]),
            *self._bound_constants,
        )

    def _conflict_bounds(
        self, state: State, conflict: Conflict
    ) -> tuple[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The window's 1-based steps ((1, 0): none) and ``_bounds`` of a decision from ``state`` against the
        union set ``conflict`` (S's speed after the horizon in its range there)."""
        steps = (conflict.first, conflict.last)
        bounds = self._bounds(
            state.ego_v,
            state.ego_d,
            conflict.envelope,
            steps,
            conflict.window.beyond_horizon,
            (conflict.s_v_low_mps, conflict.s_v_high_mps),
        )
        return steps, bounds

    def _window_rows(self, steps: tuple[int, int]) -> WindowRows:
        """The bounded rows of a decision whose window has the 1-based ``steps`` (first, last), cached (a
        decision's window is one of few)."""
        rows = self._window_rows_cache.get(steps)
        if rows is None:
            if len(self._window_rows_cache) >= WINDOW_CACHE_SIZE:
                self._window_rows_cache.clear()
            first, last = steps
            # the window's bounds follow the z and speed bounds
            start = self.blocks.shape[1] + self.steps
            rows = self._rows(
                np.arange(first - 1, last), np.arange(start, start + last - first + 1)
            )
            self._window_rows_cache[steps] = rows
        return rows

    def _rows(
        self, steps_at: np.ndarray, bounds_at: np.ndarray, workspace: bool = True
    ) -> WindowRows:
        """The bounded rows with the position rows of the 0-based horizon steps ``steps_at``, whose bounds sit at
        ``bounds_at`` of the caller's bounds (after the z and speed bounds); with ``workspace``, DAQP set up for
        them (when it is the solver)."""
        nb = self.blocks.shape[1]
        positions = self.position_rows[steps_at]
        solved = np.ascontiguousarray(np.vstack([self.speed_rows[self._speed_kinks], positions]))
        return WindowRows(
            np.ascontiguousarray(np.vstack([self.speed_rows, positions])),
            solved,
            np.concatenate([np.arange(nb), nb + self._speed_kinks, bounds_at]),
            DaqpWorkspace(self._dense_hessian, solved, nb)
            if workspace and self.config.qp_solver == "daqp"
            else None,
        )

    def _full(self, bounded: np.ndarray, steps: tuple[int, int], infinite: float) -> np.ndarray:
        """Bounds over every row (OSQP's fixed structure) from those over the bounded rows: ``infinite`` (-inf for
        lower bounds, inf for upper) on the position rows off the window's 1-based ``steps``."""
        nb, h = self.blocks.shape[1], self.steps
        first, last = steps
        full = np.full(nb + 2 * h, infinite)
        full[: nb + h] = bounded[: nb + h]
        full[nb + h + first - 1 : nb + h + last] = bounded[nb + h :]
        return full

    def solve(self, state: State, conflict: Conflict, last_accel: float) -> list[Plan]:
        """Feasible, verified plans of both branches (one if there is no conflict) against the union set
        ``conflict`` (``SafetyEvaluator.conflict``), best cost first."""
        steps, (lower, upper, viable) = self._conflict_bounds(state, conflict)
        linear = self._linear(state.ego_v, last_accel)
        rows = self._window_rows(steps)
        plans = []
        for b, branch in enumerate(BRANCHES[:1] if conflict.window.empty else BRANCHES):
            if not viable[b]:  # no plan can pass verification
                continue
            solved = self._solve_branch(branch, linear, lower[b], upper[b], rows, steps)
            plan = (
                None if solved is None else self._verified(solved, rows, lower[b], upper[b], branch)
            )
            if plan is not None:
                plans.append(plan)
        return sorted(plans, key=_cost)

    def _verified(
        self,
        solved: tuple[np.ndarray, float],
        rows: WindowRows,
        lower: np.ndarray,
        upper: np.ndarray,
        branch: str,
    ) -> Plan | None:
        """The solved branch as a Plan if it meets every bounded row (``lower``, ``upper`` over the z bounds and
        ``rows.verified``) within the slack, else None."""
        sc = self.scenario
        blocks, ok, bound_distance_m = verified_plan(
            solved[0],
            rows.verified,
            lower,
            upper,
            sc.ego_accel_min_mps2,
            sc.ego_accel_max_mps2,
            self._slack_m,
            self.steps,  # the speed rows come first
        )
        if not ok:
            return None
        # = blocks matrix @ blocks; the position bounds sit the gap inside the envelope
        return Plan(
            blocks[self._block_of_step],
            solved[1],
            branch,
            bound_distance_m + self._bound_constants[0],
        )

    def solve_in_traffic(
        self,
        state: State,
        conflicts: VehicleConflicts,
        s_conflict: Callable[[], Conflict],
        last_accel: float,
    ) -> list[Plan]:
        """Feasible, verified plans against several vehicles' union sets (S's first), best cost first: one QP
        per choice of behind or ahead for every vehicle whose window meets the horizon (2^K' choices), its rows
        each vehicle's branch rows intersected; a choice whose bounds contradict each other (behind one vehicle
        and ahead of another where they cannot be so) is skipped unsolved (``qp_rows.traffic_choices``).
        ``s_conflict``: S's ``SafetyEvaluator.conflict``, asked for only when no window meets the horizon."""
        steps = conflicts.steps
        if not (steps[:, FIRST] <= steps[:, LAST]).any():  # every window is empty
            return self.solve(state, s_conflict(), last_accel)
        lowers, uppers, choices = traffic_choices(
            float(state.ego_v),
            float(state.ego_d),
            conflicts.paths_m,
            steps[:, FIRST].copy(),
            steps[:, LAST].copy(),
            steps[:, TERMINAL] != 0,
            conflicts.s_speeds_mps,
            self._tau_dt,
            *self._bound_constants,
        )
        linear = self._linear(state.ego_v, last_accel)
        plans = []
        for lower, upper, choice in zip(lowers, uppers, choices.tolist()):
            rows, bounded = self._traffic_rows(lower, upper)
            branch = ", ".join(BRANCHES[b] for b in choice)
            solved = self._solve_branch(branch, linear, lower, upper, rows, (1, 0))
            plan = (
                None
                if solved is None
                else self._verified(solved, rows, lower[bounded], upper[bounded], branch)
            )
            if plan is not None:
                plans.append(plan)
        return sorted(plans, key=_cost)

    def _traffic_rows(self, lower: np.ndarray, upper: np.ndarray) -> tuple[WindowRows, np.ndarray]:
        """The bounded rows of a traffic QP (bounds over every row: the z bounds, the speeds, and the position
        rows some vehicle's window bounds) and their indices among every row, cached by those rows."""
        nb, h = self.blocks.shape[1], self.steps
        on = nb + h + np.flatnonzero(np.isfinite(lower[nb + h :]) | np.isfinite(upper[nb + h :]))
        key = on.tobytes()
        cached = self._traffic_rows_cache.get(key)
        if cached is None:
            if len(self._traffic_rows_cache) >= WINDOW_CACHE_SIZE:
                self._traffic_rows_cache.clear()
            cached = (
                self._rows(on - nb - h, on, workspace=False),
                np.concatenate([np.arange(nb + h), on]),
            )
            self._traffic_rows_cache[key] = cached
        return cached

    def _solve_branch(
        self,
        branch: str,
        linear: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        rows: WindowRows,
        steps: tuple[int, int],
    ) -> tuple[np.ndarray, float] | None:
        """Block accelerations and cost (0.5 z'Hz + q'z) of one branch's QP given the bounds of the bounded rows
        (the window's 1-based ``steps``), or None if not solved."""
        if self.config.qp_solver == "daqp":  # the first nb bounds are DAQP's simple bounds on z
            if rows.daqp is not None:
                z, cost, flag = rows.daqp.solve(linear, upper, lower, rows.solved_index)
            else:
                z, cost, flag, _ = daqp.solve(
                    self._dense_hessian,
                    linear,
                    rows.solved,
                    upper[rows.solved_index],
                    lower[rows.solved_index],
                )
            return (np.asarray(z), float(cost)) if flag >= 1 else None
        solver = self.solvers[branch]  # OSQP keeps every row: its matrix is set up once
        solver.update(
            q=linear, l=self._full(lower, steps, -np.inf), u=self._full(upper, steps, np.inf)
        )
        result = solver.solve(raise_error=False)
        if int(result.info.status_val) not in _SOLVED:
            return None
        return result.x, float(result.info.obj_val)


class MpcPlanner(Planner):
    """MPC: not told S's aggressiveness. With several surrounding vehicles, robust against every vehicle's
    union set, behind or ahead of each (``EgoQp.solve_in_traffic``)."""

    requires_prediction = True
    plans_in_traffic = True
    config: MpcPlannerConfig
    config_class = MpcPlannerConfig

    def __init__(self, config: MpcPlannerConfig, scenario: ScenarioConfig) -> None:
        super().__init__(config, scenario)
        self.steps = int(round(config.horizon_s / scenario.step_s))
        self.qp = EgoQp(self.steps, scenario, config)
        grid = action_grid(
            scenario.ego_accel_min_mps2,
            scenario.ego_accel_max_mps2,
            config.fallback_accel_step_mps2,
        )
        self.fallback = SafetyEvaluator(scenario, grid, self.steps, config.safety_threshold_m)
        require(
            scenario.vehicles == 1 or config.qp_solver == "daqp",
            "planner.qp_solver",
            config.qp_solver,
            f"daqp with scenario.vehicles={scenario.vehicles} (the traffic QPs change rows each decision)",
        )

    def _reset(self, context: EpisodeContext) -> None:
        self.trackers = vehicle_trackers(context.vehicle_predictions)
        self.tracker = self.trackers[0]  # S's
        self.qp.reset()
        self._last_accel = 0.0

    def _plan(self, state: State) -> float:
        if state.others:
            return self._plan_in_traffic(state)
        adapted = self.tracker.update(state)
        conflict = self.fallback.conflict(state, adapted, self.tracker.prediction.diverge_m)
        window = conflict.window
        plans = self.qp.solve(state, conflict, self._last_accel)
        if plans:
            best = plans[0]
            self.last_decision = Diagnostics(
                adapted=adapted, window=window, plan=best, plans=tuple(plans)
            )
            self._last_accel = float(best.accels_mps2[0])
            return self._last_accel
        self.fallback_steps += 1
        safety = self.fallback.evaluate(state, adapted, self.tracker.prediction.diverge_m)
        self.last_decision = Diagnostics(adapted=adapted, window=window, fallback=True)
        self._last_accel = float(safety.actions[safest_action(safety.min_gap_m)])
        return self._last_accel

    def _plan_in_traffic(self, state: State) -> float:
        """The QP against every surrounding vehicle's union set; the fallback against all of them."""
        views, adapted = adapt_every_vehicle(self.trackers, state)
        diverge_m = self.tracker.prediction.diverge_m
        conflicts = conflicts_of_every_vehicle(self.fallback, views, adapted, diverge_m)
        plans = self.qp.solve_in_traffic(
            state,
            conflicts,
            lambda: self.fallback.conflict(views[0], adapted[0], diverge_m),
            self._last_accel,
        )
        traffic = tuple(zip(adapted[1:], conflicts.windows[1:]))
        window = conflicts.windows[0]
        if plans:
            best = plans[0]
            self.last_decision = Diagnostics(
                adapted=adapted[0], window=window, plan=best, plans=tuple(plans), traffic=traffic
            )
            self._last_accel = float(best.accels_mps2[0])
            return self._last_accel
        self.fallback_steps += 1
        _, results = safety_against_every_vehicle(self.fallback, views, adapted, diverge_m)
        _, min_gap = combined_safety(results)
        self.last_decision = Diagnostics(
            adapted=adapted[0], window=window, fallback=True, traffic=traffic
        )
        self._last_accel = float(results[0].actions[safest_action(min_gap)])
        return self._last_accel


class MpcAggPlanner(MpcPlanner):
    """MPC+agg: told S's aggressiveness q_a (narrower union sets)."""

    requires_aggressiveness = True
