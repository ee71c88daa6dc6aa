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
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from spap.planners.rollout import EgoRollouts, entry_steps
from spap.planners.safety import SafetyEvaluator, SafetyResult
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
    weights = np.where(adapted.feasible, adapted.probs, 0.0)
    total = weights.sum()
    if total <= 0:
        return np.zeros(uniforms.shape, dtype=np.int64)
    edges = np.cumsum(weights) / total
    routes: np.ndarray = np.minimum(np.searchsorted(edges, uniforms, side="right"), N_ROUTES - 1)
    return routes.astype(np.int64)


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
