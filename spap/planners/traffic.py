"""SafetyEval and ExpectedReward against several surrounding vehicles (``scenario.vehicles`` > 1).

- **SafetyEval**: an (action, follow-up) pair is safe iff it is safe against every vehicle's union set
  (each with its own terminal check): one follow-up must keep the ego clear of the union, over vehicles, of
  each vehicle's union set. Its MinGap is the smallest over the vehicles. One ``SafetyEvaluator`` pass per
  vehicle on the same ego rollouts: the cost is linear in K, with no product of the vehicles' routes.
  Theorem 3.1's step carries over: each vehicle's union set only shrinks under its Adapt, so the
  continuation of a pair safe against all of them is again safe against all of them.
- **ExpectedReward** (Alg. 3, jointly): N samples per action, each drawing every vehicle's route from its
  adapted p' and its entry point from its adapted distribution, independently per vehicle (our reading: the
  paper's driver looks at no other car). A sample's Q is the best plan reward among follow-ups whose last
  unsafe step against each vehicle on route 2 or 3 comes before that vehicle's entry (as Alg. 3's single
  vehicle), the least reward if there is none; Omega is the mean over samples.

The planner runs the compiled passes of ``spap.planners.fused_traffic``; the numpy functions here are their plain
reference (and MPC's fallback in traffic). A vehicle's draws count only if some sample of it could change a Q
(``draws_count``); a vehicle whose draws cannot count moves its stream on without drawing.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

from spap.planners.fused_traffic import traffic_safety, vehicle_conflicts
from spap.planners.rollout import EgoRollouts, entry_steps, known_speed_law
from spap.planners.safety import ConflictWindow, SafetyEvaluator, SafetyResult
from spap.prediction.adapt import AdaptedPrediction, PredictionTracker
from spap.prediction.model import N_ROUTES
from spap.scenario.state import State


def vehicle_trackers(predictions: tuple[Any, ...]) -> list[PredictionTracker]:
    """An Adapt tracker per surrounding vehicle's prediction (``EpisodeContext.vehicle_predictions``), S's first."""
    return [PredictionTracker(prediction) for prediction in predictions]


def adapt_every_vehicle(
    trackers: list[PredictionTracker], state: State
) -> tuple[list[State], list[AdaptedPrediction]]:
    """Each vehicle's view of ``state`` (it in S's place) and its prediction adapted to it, S first."""
    views = [state.with_s(vehicle) for vehicle in state.vehicles]
    return views, [tracker.update(view) for tracker, view in zip(trackers, views)]


def safety_against_every_vehicle(
    safety: SafetyEvaluator,
    views: list[State],
    adapted: list[AdaptedPrediction],
    diverge_m: float,
) -> tuple[EgoRollouts, list[SafetyResult]]:
    """The ego's rollouts (one set for all) and SafetyEval against each vehicle's union set."""
    ego = safety.rollouts(views[0].ego_v)
    return ego, [safety.evaluate(v, a, diverge_m, ego) for v, a in zip(views, adapted)]


class VehicleConflicts(NamedTuple):
    """``SafetyEvaluator.conflict`` of every vehicle (``fused_traffic.vehicle_conflicts``), S first: (K, H+1) paths
    [m], (K, 6) the conflicts' steps (columns ``fused_traffic.START``..``TERMINAL``), (K, 2) each vehicle's slowest
    and fastest speeds [m/s] after the horizon, and the union sets' windows."""

    paths_m: np.ndarray
    steps: np.ndarray
    s_speeds_mps: np.ndarray
    windows: list[ConflictWindow]

    @classmethod
    def of(
        cls, paths_m: np.ndarray, steps: np.ndarray, s_speeds_mps: np.ndarray, horizon: int
    ) -> VehicleConflicts:
        windows = [ConflictWindow(start, stop, horizon) for start, stop in steps[:, :2].tolist()]
        return cls(paths_m, steps, s_speeds_mps, windows)


def vehicle_rows(
    safety: SafetyEvaluator, views: list[State], adapted: list[AdaptedPrediction]
) -> np.ndarray:
    """(K, 8) what each vehicle's conflict reads (columns ``fused_traffic.S_D``..``EXITS``); each vehicle's motion
    must be known (a point box)."""
    rows = []
    for view, a in zip(views, adapted):
        law = known_speed_law(a.s_box, safety.scenario)
        if law is None:
            raise ValueError(
                "SafetyEval in traffic needs each vehicle's motion known (a point box)"
            )
        _, route_2, route_3 = a.feasible.tolist()  # Python bools: numpy's scalars cost more to read
        rows.append((view.s_d, view.s_v, *law, a.entry_low_m, a.in_ego_lane, route_2, route_3))
    return np.array(rows, dtype=float)


def conflicts_of_every_vehicle(
    safety: SafetyEvaluator,
    views: list[State],
    adapted: list[AdaptedPrediction],
    diverge_m: float,
) -> VehicleConflicts:
    """Each vehicle's conflict in one compiled call."""
    sc = safety.scenario
    return VehicleConflicts.of(
        *vehicle_conflicts(
            vehicle_rows(safety, views, adapted),
            sc.step_s,
            sc.desired_speed,
            sc.s_accel_min_mps2,
            diverge_m,
            safety.steps,
            safety.reward_steps,
        ),
        safety.steps,
    )


class TrafficSafety(NamedTuple):
    """SafetyEval against every vehicle's union set (``fused_traffic.traffic_safety``): (A,) safe and MinGap [m],
    (A, F) each plan's Q over the reward horizon, (K, 2, A, F) its last unsafe steps against each vehicle
    (route 2, route 3; 0: none) and (K, 2) whether any plan has one; each vehicle's conflict."""

    safe: np.ndarray
    min_gap_m: np.ndarray
    plan_reward: np.ndarray
    last_bad: np.ndarray
    unsafe_routes: np.ndarray
    conflicts: VehicleConflicts


def compiled_traffic_safety(
    safety: SafetyEvaluator,
    state: State,
    views: list[State],
    adapted: list[AdaptedPrediction],
    diverge_m: float,
) -> TrafficSafety:
    """Each vehicle's conflict, ``safety_against_every_vehicle`` and ``combined_safety`` in one compiled pass."""
    sc = safety.scenario
    safe, min_gap, plan_reward, last_bad, unsafe_routes, paths, steps, s_speeds = traffic_safety(
        float(state.ego_v),
        float(state.ego_d),
        vehicle_rows(safety, views, adapted),
        safety.actions,
        safety.actions,
        sc.step_s,
        sc.speed_limit_mps,
        sc.desired_speed,
        sc.s_accel_min_mps2,
        diverge_m,
        safety.limit_m,
        safety.steps,
        safety.reward_steps,
    )
    conflicts = VehicleConflicts.of(paths, steps, s_speeds, safety.steps)
    return TrafficSafety(safe, min_gap, plan_reward, last_bad, unsafe_routes, conflicts)


def combined_safety(results: list[SafetyResult]) -> tuple[np.ndarray, np.ndarray]:
    """(A,) safe and MinGap [m] against every vehicle's union set (module docstring)."""
    pair_ok = np.logical_and.reduce([r.pair_ok for r in results])
    pair_gap = np.minimum.reduce([r.pair_gap_m for r in results])
    safe = pair_ok.any(axis=1)
    min_gap = np.where(safe, np.where(pair_ok, pair_gap, -np.inf).max(axis=1), pair_gap.max(axis=1))
    return safe, min_gap


def sampled_routes(adapted: AdaptedPrediction, uniforms: np.ndarray) -> np.ndarray:
    """(...) route indices (0: route 1, 1: route 2, 2: route 3) drawn by ``uniforms`` (...) in [0, 1) from the
    adapted p' over the feasible routes; all route 1 (no conflict) when no feasible route has weight."""
    edges = route_edges(adapted)
    if edges is None:
        return np.zeros(uniforms.shape, dtype=np.int64)
    routes: np.ndarray = np.minimum(np.searchsorted(edges, uniforms, side="right"), N_ROUTES - 1)
    return routes.astype(np.int64)


def route_edges(adapted: AdaptedPrediction) -> np.ndarray | None:
    """(3,) the adapted p' over the feasible routes as cumulative shares: a uniform u draws the first route whose
    edge exceeds u (all 1 when only route 1 has weight); None when no feasible route has weight."""
    # in Python floats, numpy's where, sum and cumsum in numpy's order (left to right over three numbers)
    w1, w2, w3 = (
        share if feasible else 0.0
        for share, feasible in zip(adapted.probs.tolist(), adapted.feasible.tolist())
    )
    total = w1 + w2 + w3
    if total <= 0:
        return None
    return np.array([w1 / total, (w1 + w2) / total, total / total])


def draws_count(
    tracker: PredictionTracker,
    adapted: AdaptedPrediction,
    unsafe_routes: np.ndarray,
    beyond_m: float,
) -> bool:
    """Whether a vehicle's samples can change any sample's Q: a route that puts it in the ego's lane has weight
    and some plan an unsafe step against it on that route within the reward horizon (``unsafe_routes`` (2,):
    route 2, route 3), and, while its entry is uncertain, a draw can enter before the reward horizon ends
    (``beyond_m``: the entry point past which a sample enters after it). Otherwise every sample is route 1's
    or clear of every plan."""
    unsafe_2, unsafe_3 = unsafe_routes.tolist()  # Python values: numpy's scalars cost more to read
    _, feasible_2, feasible_3 = adapted.feasible.tolist()
    _, p_2, p_3 = adapted.probs.tolist()
    if not ((unsafe_2 and feasible_2 and p_2 != 0) or (unsafe_3 and feasible_3 and p_3 != 0)):
        return False
    return not adapted.entry_is_uncertain or tracker.lowest_entry_m(adapted) <= beyond_m


def sample_starts(
    result: SafetyResult, entries_m: np.ndarray | None, n_samples: int, reward_steps: int
) -> np.ndarray:
    """(A, N) each sample's first step in the ego's lane (capped at R + 1), as Alg. 3 reads it for one vehicle:
    from the sampled entry points while the entry is uncertain, else (``entries_m`` None) 1: in the lane, or
    entering now."""
    n_actions = len(result.actions)
    if entries_m is None:
        return np.ones((n_actions, n_samples), dtype=np.int64)
    starts = np.minimum(entry_steps(result.envelope.d_low_m, entries_m), reward_steps + 1)
    return np.broadcast_to(starts, (n_actions, starts.shape[-1])).astype(np.int64)  # a C-order copy


def joint_expected_reward(
    ego: EgoRollouts,
    results: list[SafetyResult],
    routes: list[np.ndarray],
    starts: list[np.ndarray],
    reward_steps: int,
) -> tuple[np.ndarray, np.ndarray]:
    """(A,) Omega, the mean over joint samples of each sample's best plan reward (module docstring), and (A, N)
    each sample's. ``routes`` and ``starts``: per vehicle, (A, N) each."""
    plan_reward = np.ascontiguousarray(ego.speeds_mps[:reward_steps].sum(axis=0))  # (A, F)
    order = np.ascontiguousarray(np.argsort(-plan_reward, axis=1, kind="stable"))
    last_bad = np.stack([np.stack([r.last_bad_stay, r.last_bad_exit]) for r in results])
    values: np.ndarray = best_rewards(
        plan_reward, order, last_bad.astype(np.int64), np.stack(routes), np.stack(starts)
    )
    return values.mean(axis=1), values


@njit(cache=True)
def best_rewards(
    plan_reward: np.ndarray,
    order: np.ndarray,
    last_bad: np.ndarray,
    routes: np.ndarray,
    starts: np.ndarray,
) -> np.ndarray:
    """(A, N) for each action a and sample n the best ``plan_reward[a, f]`` (follow-ups tried in ``order``, best
    first) with ``last_bad[j, r - 1, a, f] < starts[j, a, n]`` for every vehicle j on route r = routes[j, a, n]
    of 2 or 3 (index 1 or 2), or the least reward of action a if no follow-up qualifies.
    Shapes: plan_reward, order (A, F); last_bad (K, 2, A, F); routes, starts (K, A, N)."""
    n_vehicles, n_actions, n_samples = routes.shape
    n_followups = plan_reward.shape[1]
    out = np.empty((n_actions, n_samples))
    for a in range(n_actions):
        worst = plan_reward[a].min()
        for n in range(n_samples):
            value = worst
            for i in range(n_followups):
                f = order[a, i]
                clear = True
                for j in range(n_vehicles):
                    route = routes[j, a, n]
                    if route > 0 and last_bad[j, route - 1, a, f] >= starts[j, a, n]:
                        clear = False
                        break
                if clear:
                    value = plan_reward[a, f]
                    break
            out[a, n] = value
    return out
