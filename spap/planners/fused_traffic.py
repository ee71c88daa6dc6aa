"""SPAP's decision against several surrounding vehicles in compiled passes, without the (H, A, F) arrays.

``traffic_safety`` computes what ``traffic.safety_against_every_vehicle`` and ``traffic.combined_safety`` compute
with numpy (one ``SafetyEvaluator.evaluate`` per vehicle on shared rollouts), and ``traffic_rewards`` what
``traffic.sampled_routes``, ``traffic.sample_starts`` and ``traffic.joint_expected_reward`` compute; both perform
the same floating-point operations in the same order (numba, no fast-math), so the results are bit-identical to
that plain path (``tests/test_fused_traffic.py``):

- each plan's positions and speeds are ``kernels.ego_at`` (the closed form of ``kernels.ego_rollouts``) at the
  steps something looks at: the reward horizon, each vehicle's conflict window, the horizon's last step for a
  vehicle whose conflict may last past it;
- Q (sum of v_E over the reward horizon) is summed step by step, as numpy sums along the leading axis; each
  action's Omega is numpy's pairwise mean over its samples (``fused.pairwise_sum`` / N).

``vehicle_conflicts`` gives every vehicle's ``SafetyEvaluator.conflict`` numbers, each checked against it. A
vehicle whose draws cannot change any sample's Q (``traffic.draws_count``) draws nothing: its ``drawn`` is False
and its samples count as route 1's, which changes no sample's Q.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from spap.planners.fused import pair_ok, pairwise_sum
from spap.planners.kernels import ego_at, known_conflict, ramp_cap, searchsorted_left

# columns of a vehicle's row in the (K, 8) inputs: position [m], speed [m/s], speed-law gain [1/s] and top
# acceleration [m/s^2], lowest entry point [m], in the ego's lane now, routes 2 and 3 feasible (1.0: true)
S_D, S_V, GAIN, ACCEL_MAX, ENTRY_LOW, IN_EGO_LANE, STAYS, EXITS = range(8)
# columns of a vehicle's row in the (K, 6) conflict steps: its union set's [start, stop), the window's 1-based
# first and last steps ((1, 0): none), the reward-horizon steps before route 3's ramp, past the horizon (1)
START, STOP, FIRST, LAST, ROWS_EXIT, TERMINAL = range(6)


@njit(cache=True)
def vehicle_conflicts(
    vehicles: np.ndarray,
    step_s: float,
    desired_mps: float,
    s_accel_min_mps2: float,
    diverge_m: float,
    steps: int,
    reward_steps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``SafetyEvaluator.conflict`` of every vehicle whose motion is known, S first (``vehicles`` (K, 8), columns
    ``S_D``..``EXITS``): (K, H+1) its path's positions [m], (K, 6) its conflict's steps (columns
    ``START``..``TERMINAL``) and (K, 2) its slowest and fastest speeds [m/s] after the horizon."""
    n_k = vehicles.shape[0]
    paths, numbers, speeds = (
        np.empty((n_k, steps + 1)),
        np.empty((n_k, 6), np.int64),
        np.empty((n_k, 2)),
    )
    for k in range(n_k):
        d, _, start, stop, _, first, last, rows_exit, speeds[k, 0], speeds[k, 1] = known_conflict(
            vehicles[k, S_D],
            vehicles[k, S_V],
            vehicles[k, GAIN],
            desired_mps,
            s_accel_min_mps2,
            vehicles[k, ACCEL_MAX],
            step_s,
            steps,
            vehicles[k, ENTRY_LOW],
            vehicles[k, IN_EGO_LANE] != 0.0,
            vehicles[k, STAYS] != 0.0,
            vehicles[k, EXITS] != 0.0,
            diverge_m,
            reward_steps,
        )
        paths[k] = d
        numbers[k, START], numbers[k, STOP], numbers[k, FIRST], numbers[k, LAST] = (
            start,
            stop,
            first,
            last,
        )
        numbers[k, ROWS_EXIT], numbers[k, TERMINAL] = rows_exit, stop > steps
    return paths, numbers, speeds


@njit(cache=True)
def traffic_safety(
    v0_mps: float,
    ego_d_m: float,
    vehicles: np.ndarray,
    actions: np.ndarray,
    followups: np.ndarray,
    step_s: float,
    v_max_mps: float,
    desired_mps: float,
    s_accel_min_mps2: float,
    diverge_m: float,
    limit_m: float,
    steps: int,
    reward_steps: int,
) -> tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]:
    """Every vehicle's conflict (``vehicle_conflicts``, whose three arrays come last) and SafetyEval against all
    of them: (A,) safe and MinGap [m] against every vehicle's union set, (A, F) Q of every plan (sum of v_E over
    the reward horizon), (K, 2, A, F) each plan's last unsafe step per vehicle for a conflict that stays (route 2)
    or ends at the ramp (route 3), 0 if none, and (K, 2) whether any plan has one. A vehicle whose window goes
    past the horizon also needs the gap to only grow afterwards (its final speed in its range after the
    horizon). ``limit_m``: delta_d_s and the rounding margin."""
    paths_m, numbers, s_speeds = vehicle_conflicts(
        vehicles, step_s, desired_mps, s_accel_min_mps2, diverge_m, steps, reward_steps
    )
    first, last = numbers[:, FIRST].copy(), numbers[:, LAST].copy()
    rows_exit, terminal = numbers[:, ROWS_EXIT].copy(), numbers[:, TERMINAL] != 0
    s_v_low_mps, s_v_high_mps = s_speeds[:, 0].copy(), s_speeds[:, 1].copy()
    n_k, columns = paths_m.shape
    n_a, n_f = actions.shape[0], followups.shape[0]
    horizon = float(steps)
    s_rel = np.empty((n_k, columns))  # each vehicle ahead of the ego's position now [m]
    for k in range(n_k):
        for tau in range(columns):
            s_rel[k, tau] = paths_m[k, tau] - ego_d_m
    window_stop = 0  # the last step any window looks at
    for k in range(n_k):
        if first[k] <= last[k]:
            window_stop = max(window_stop, min(last[k], steps))
    f_dt, half_f_dt, bound = np.empty(n_f), np.empty(n_f), np.empty(n_f)
    for j in range(n_f):
        f_dt[j] = followups[j] * step_s
        half_f_dt[j] = 0.5 * followups[j] * step_s
        bound[j] = v_max_mps if followups[j] > 0 else 0.0
    safe = np.zeros(n_a, np.bool_)
    min_gap = np.empty(n_a)
    plan_reward = np.zeros((n_a, n_f))
    last_bad = np.zeros((n_k, 2, n_a, n_f), np.int64)
    # per follow-up (the innermost loops run over them, element by element): its ramp_cap, its position and
    # speed at the step, and each vehicle's smallest clearance over its window
    ramps, positions, speeds = np.empty(n_f), np.empty(n_f), np.empty(n_f)
    window_min = np.empty((n_k, n_f))
    for i in range(n_a):
        v1 = min(max(v0_mps + actions[i] * step_s, 0.0), v_max_mps)
        for j in range(n_f):
            ramps[j] = ramp_cap(v1, f_dt[j], bound[j], horizon)
        window_min[:] = np.inf
        for tau in range(1, max(reward_steps, window_stop) + 1):
            t = float(tau)
            for j in range(n_f):
                positions[j], speeds[j] = ego_at(
                    t, v0_mps, v1, f_dt[j], half_f_dt[j], bound[j], ramps[j], step_s, v_max_mps
                )
            if tau <= reward_steps:
                for j in range(n_f):
                    plan_reward[i, j] += speeds[j]
            for k in range(n_k):
                in_window = first[k] <= tau <= last[k]
                if in_window:
                    ahead = s_rel[k, tau]
                    for j in range(n_f):
                        size = max(ahead - positions[j], positions[j] - ahead)
                        window_min[k, j] = min(window_min[k, j], size)
                if tau <= reward_steps:  # route 2's rows are the whole reward horizon
                    _mark_unsafe(
                        last_bad[k, 0, i],
                        last_bad[k, 1, i],
                        positions,
                        s_rel[k, tau],
                        limit_m,
                        tau,
                        tau <= rows_exit[k],
                    )
        best_ok, best_any = -np.inf, -np.inf
        for j in range(n_f):
            ok, pair_gap = True, np.inf
            for k in range(n_k):  # against each vehicle's union set, with its terminal check
                vehicle_ok, gap = pair_ok(
                    window_min[k, j],
                    terminal[k],
                    horizon,
                    s_rel[k, steps],
                    s_rel[k, steps],
                    v0_mps,
                    v1,
                    followups[j],
                    f_dt[j],
                    half_f_dt[j],
                    bound[j],
                    ramps[j],
                    step_s,
                    v_max_mps,
                    limit_m,
                    s_v_low_mps[k],
                    s_v_high_mps[k],
                )
                ok = ok and vehicle_ok
                pair_gap = min(pair_gap, gap)
            if ok:
                safe[i] = True
                best_ok = max(best_ok, pair_gap)
            best_any = max(best_any, pair_gap)
        min_gap[i] = best_ok if safe[i] else best_any
    unsafe_routes = np.zeros(
        (n_k, 2), np.bool_
    )  # some plan has an unsafe step against route 2 / route 3
    for k in range(n_k):
        for r in range(2):
            unsafe_routes[k, r] = last_bad[k, r].max() > 0
    return safe, min_gap, plan_reward, last_bad, unsafe_routes, paths_m, numbers, s_speeds


@njit(cache=True, inline="always")
def _mark_unsafe(
    stay: np.ndarray,
    exit_: np.ndarray,
    positions: np.ndarray,
    ahead_m: float,
    limit_m: float,
    tau: int,
    counts_exit: bool,
) -> None:
    """Reward-horizon step ``tau`` as the last unsafe one (|gap| <= ``limit_m`` to a vehicle ``ahead_m`` of the
    ego's start) of every follow-up it is unsafe for, into ``stay`` (F,), and into ``exit_`` where it counts."""
    for j in range(positions.shape[0]):
        if max(ahead_m - positions[j], positions[j] - ahead_m) <= limit_m:
            stay[j] = tau
            if counts_exit:
                exit_[j] = tau


@njit(cache=True)
def traffic_rewards(
    plan_reward: np.ndarray,
    last_bad: np.ndarray,
    drawn: np.ndarray,
    uniforms: np.ndarray,
    route_edges: np.ndarray,
    entry_uncertain: np.ndarray,
    entries_m: np.ndarray,
    s_low_m: np.ndarray,
    reward_steps: int,
) -> tuple[np.ndarray, np.ndarray]:
    """(A,) Omega (the mean over joint samples of each sample's best plan reward, ``traffic.best_rewards``) and
    (A, N) each sample's.

    Per vehicle k: ``drawn[k]`` whether it has draws (else its samples are route 1's); ``uniforms[k]`` (R, N, 3)
    its draws (R = A, or 1 shared by all actions), the last of each a route's against ``route_edges[k]`` (3,),
    its adapted p' over the feasible routes as cumulative shares (``traffic.sampled_routes``); ``entries_m[k]``
    (R, N) its sampled d_lc^2 while ``entry_uncertain[k]`` (a sample's start is its first step in the ego's lane
    on ``s_low_m[k]`` (H+1,), capped at the reward horizon + 1), else every sample starts at 1.
    """
    n_k = last_bad.shape[0]
    n_a, n_f = plan_reward.shape
    n_samples = uniforms.shape[2]
    values = np.empty((n_a, n_samples))
    reward = np.empty(n_a)
    if not drawn.any():  # every sample's Q is the action's best plan reward
        for i in range(n_a):
            values[i, :] = plan_reward[i].max()
            reward[i] = pairwise_sum(values[i]) / n_samples
        return reward, values
    # follow-ups by plan reward, best first (np.argsort(-plan_reward, kind="stable"): ties keep their order)
    order = np.empty((n_a, n_f), np.int64)
    for i in range(n_a):
        for j in range(n_f):
            key = -plan_reward[i, j]
            at = j
            while at > 0 and -plan_reward[i, order[i, at - 1]] > key:
                order[i, at] = order[i, at - 1]
                at -= 1
            order[i, at] = j
    routes = np.zeros((n_k, n_samples), np.int64)
    starts = np.ones((n_k, n_samples), np.int64)
    for i in range(n_a):
        for k in range(n_k):
            if not drawn[k]:
                continue
            row = i if uniforms.shape[1] > 1 else 0
            for n in range(n_samples):
                u, route = uniforms[k, row, n, 2], 0
                while route < 3 and route_edges[k, route] <= u:  # searchsorted(edges, u, "right")
                    route += 1
                routes[k, n] = min(route, 2)
                if entry_uncertain[k]:  # min(1 + searchsorted(s_low, entry), R + 1)
                    entry = entries_m[k, row, n]
                    starts[k, n] = min(1 + searchsorted_left(s_low_m[k], entry), reward_steps + 1)
        worst = plan_reward[i].min()
        for n in range(n_samples):
            value = worst
            for rank in range(n_f):
                f = order[i, rank]
                clear = True
                for k in range(n_k):
                    route = routes[k, n]  # 0 (route 1) for a vehicle without draws
                    if route > 0 and last_bad[k, route - 1, i, f] >= starts[k, n]:
                        clear = False
                        break
                if clear:
                    value = plan_reward[i, f]
                    break
            values[i, n] = value
        reward[i] = pairwise_sum(values[i]) / n_samples
    return reward, values
