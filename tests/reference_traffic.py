"""The planners' traffic decisions with plain numpy, the references their compiled passes are checked against:
SPAP's (``spap.planners.traffic``, drawing every vehicle's samples every step; ``spap.planners.fused_traffic``
compiled) and MPC's QPs over every choice of branches (``qp_rows.traffic_choices`` compiled)."""

from __future__ import annotations

import itertools

import numpy as np

from spap.planners.base import Diagnostics
from spap.planners.mpc import BRANCHES, EgoQp, Plan, WindowRows
from spap.planners.safety import Conflict
from spap.planners.spap import Evaluation, SpapPlanner, choose_action
from spap.planners.traffic import (
    adapt_every_vehicle,
    combined_safety,
    joint_expected_reward,
    safety_against_every_vehicle,
    sample_starts,
    sampled_routes,
)
from spap.scenario.state import State


class PlainTrafficSpap(SpapPlanner):
    """SPAP whose traffic decision is the numpy path over every vehicle's (H, A, F) rollouts."""

    def _plan_in_traffic(self, state: State) -> float:
        views, adapted = adapt_every_vehicle(self.trackers, state)
        uniforms = [rng.random(out=u) for rng, u in zip(self.rngs, self._traffic_uniforms)]
        ego, results = safety_against_every_vehicle(
            self.evaluator.safety, views, adapted, self.tracker.prediction.diverge_m
        )
        safe, min_gap = combined_safety(results)
        steps = self.evaluator.reward_steps
        shape = (len(self.actions),) if self.config.samples_per_action else ()
        routes, starts = [], []
        for tracker, a, r, u in zip(self.trackers, adapted, results, uniforms):
            u = u.reshape(*shape, self.config.n_samples, 3)
            entries = tracker.sample_entry_points(a, u[..., :2]) if a.entry_is_uncertain else None
            starts.append(sample_starts(r, entries, self.config.n_samples, steps))
            routes.append(np.broadcast_to(sampled_routes(a, u[..., 2]), starts[-1].shape))
        reward, per_sample = joint_expected_reward(ego, results, routes, starts, steps)
        result = Evaluation(
            self.actions, safe, min_gap, reward / steps, results[0].window, per_sample / steps
        )
        index, fallback = choose_action(result, self.config, self.previous_accel)
        self.fallback_steps += fallback
        self.last_decision = Diagnostics(
            adapted=adapted[0],
            evaluation=result,
            index=index,
            fallback=fallback,
            traffic=tuple((a, r.window) for a, r in zip(adapted[1:], results[1:])),
        )
        self.previous_accel = float(result.actions[index])
        return self.previous_accel


def reference_choices(
    qp: EgoQp, state: State, conflicts: list[Conflict]
) -> list[tuple[tuple[int, ...], np.ndarray, np.ndarray]]:
    """MPC's QPs in traffic with numpy: for each choice of branches of the vehicles whose window meets the
    horizon (``itertools.product`` order), every row's lower and upper bounds, each meeting vehicle's branch
    bounds intersected; the choices with a branch that cannot pass verification or contradictory bounds left
    out."""
    per_vehicle = []
    for conflict in (c for c in conflicts if not c.window.empty):
        steps, (lower, upper, viable) = qp._conflict_bounds(state, conflict)
        full = [
            (qp._full(lower[b], steps, -np.inf), qp._full(upper[b], steps, np.inf))
            for b in range(len(BRANCHES))
        ]
        per_vehicle.append((full, viable))
    out = []
    for choice in itertools.product(range(len(BRANCHES)), repeat=len(per_vehicle)):
        if not all(viable[b] for (_, viable), b in zip(per_vehicle, choice)):
            continue
        lower = np.max([full[b][0] for (full, _), b in zip(per_vehicle, choice)], axis=0)
        upper = np.min([full[b][1] for (full, _), b in zip(per_vehicle, choice)], axis=0)
        if not np.any(lower > upper):
            out.append((choice, lower, upper))
    return out


def reference_solve_in_traffic(
    qp: EgoQp, state: State, conflicts: list[Conflict], last_accel: float
) -> list[Plan]:
    """``EgoQp.solve_in_traffic`` with numpy: every choice of ``reference_choices`` solved afresh."""
    if all(c.window.empty for c in conflicts):
        return qp.solve(state, conflicts[0], last_accel)
    h, nb = qp.steps, qp.blocks.shape[1]
    linear = qp._linear(state.ego_v, last_accel)
    plans = []
    for choice, lower, upper in reference_choices(qp, state, conflicts):
        on = nb + h + np.flatnonzero(np.isfinite(lower[nb + h :]) | np.isfinite(upper[nb + h :]))
        bounded = np.concatenate([np.arange(nb + h), on])
        positions = qp.position_rows[on - nb - h]
        rows = WindowRows(
            np.ascontiguousarray(np.vstack([qp.speed_rows, positions])),
            np.ascontiguousarray(np.vstack([qp.speed_rows[qp._speed_kinks], positions])),
            np.concatenate([np.arange(nb), nb + qp._speed_kinks, on]),
        )
        branch = ", ".join(BRANCHES[b] for b in choice)
        solved = qp._solve_branch(branch, linear, lower, upper, rows, (1, 0))
        plan = (
            None
            if solved is None
            else qp._verified(solved, rows, lower[bounded], upper[bounded], branch)
        )
        if plan is not None:
            plans.append(plan)
    return sorted(plans, key=lambda p: p.cost)
