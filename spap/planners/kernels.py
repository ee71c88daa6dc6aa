"""Compiled inner loops of the planners' models (numba, no fast-math: IEEE results as in numpy/Python).

Each kernel performs the same floating-point operations in the same order as
the plain code it replaces (``spap.sim.dynamics`` for S, the closed form of
``EgoRolloutModel`` for the ego), so the results are bit-identical; tests
compare both with the plain reference implementations. Compiled on first use
and cached on disk (``cache=True``), so a worker pays the compile once.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def s_path(
    d0_m: float,
    v0_mps: float,
    gain_per_s: float,
    desired_mps: float,
    accel_min_mps2: float,
    accel_max_mps2: float,
    step_s: float,
    steps: int,
) -> tuple[np.ndarray, np.ndarray]:
    """(H+1,) positions [m] and speeds [m/s] of S's speed keeping (``s_accel_mps2``, ``bounded_accel``,
    ``ballistic_step`` step by step)."""
    d = np.empty(steps + 1)
    v = np.empty(steps + 1)
    d[0], v[0] = d0_m, v0_mps
    for k in range(steps):
        raw = gain_per_s * (desired_mps - v[k])
        accel = min(max(raw, accel_min_mps2), accel_max_mps2)
        # no upper speed bound for S (bounded_accel's v_max = inf)
        accel = max(accel, -v[k] / step_s)
        d[k + 1] = d[k] + v[k] * step_s + 0.5 * accel * step_s * step_s
        v[k + 1] = v[k] + accel * step_s
    return d, v


@njit(cache=True)
def ramp_cap(v1_mps: float, f_dt: float, bound_mps: float, horizon: float) -> float:
    """Steps over which a plan's speed ramps from v_1 by f dt per step before it reaches ``bound_mps`` (v_max
    for f > 0, else 0), capped to [0, H]; H for f = 0."""
    ramp_steps = horizon if f_dt == 0 else np.ceil((bound_mps - v1_mps) / f_dt)
    return min(max(ramp_steps, 0.0), horizon)


@njit(cache=True)
def ego_at(
    tau: float,
    v0_mps: float,
    v1_mps: float,
    f_dt: float,
    half_f_dt: float,
    bound_mps: float,
    ramp_steps: float,
    step_s: float,
    v_max_mps: float,
) -> tuple[float, float]:
    """(d_E(tau) - d_E(0) [m], v_E(tau) [m/s]) of the plan that applies a then f (v_1 = v_0 + a dt clipped,
    f dt, f dt / 2, its bound, its ``ramp_cap``): the closed form of ``ego_rollouts`` at one step."""
    speed = min(max(v1_mps + f_dt * (tau - 1.0), 0.0), v_max_mps)
    on_ramp = min(tau, ramp_steps)
    summed = on_ramp * (v1_mps + half_f_dt * (on_ramp - 1.0)) + (tau - on_ramp) * bound_mps
    return step_s * (summed - 0.5 * speed + 0.5 * v0_mps), speed


@njit(cache=True)
def ego_rollouts(
    v0_mps: float,
    actions: np.ndarray,
    followups: np.ndarray,
    step_s: float,
    v_max_mps: float,
    steps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H, A, F) positions d_E(tau) - d_E(0) [m], speeds [m/s], and (A, F) summed speeds, tau = 1..H.

    The closed form of ``EgoRolloutModel``: speeds ramp by f dt per step from v_1 = v_0 + a dt (both
    clipped to [0, v_max]); the running sum of speeds is the ramp's arithmetic series up to the step
    where it reaches its bound, the bound afterwards (``ego_at``).
    """
    n_a, n_f = actions.shape[0], followups.shape[0]
    positions = np.empty((steps, n_a, n_f))
    speeds = np.empty((steps, n_a, n_f))
    summed_end = np.empty((n_a, n_f))
    h = float(steps)
    for i in range(n_a):
        v1 = min(max(v0_mps + actions[i] * step_s, 0.0), v_max_mps)
        for j in range(n_f):
            f = followups[j]
            f_dt = f * step_s
            half_f_dt = 0.5 * f * step_s
            bound = v_max_mps if f > 0 else 0.0
            cap = ramp_cap(v1, f_dt, bound, h)
            for k in range(steps):
                positions[k, i, j], speeds[k, i, j] = ego_at(
                    float(k + 1), v0_mps, v1, f_dt, half_f_dt, bound, cap, step_s, v_max_mps
                )
            on_ramp = min(h, cap)  # the running sum at tau = H (the speeds' sum over the horizon)
            summed_end[i, j] = on_ramp * (v1 + half_f_dt * (on_ramp - 1.0)) + (h - on_ramp) * bound
    return positions, speeds, summed_end


@njit(cache=True)
def gap_profile(
    positions_m: np.ndarray,
    s_low_ahead_m: np.ndarray,
    s_high_ahead_m: np.ndarray,
    threshold_m: float,
    first: int,
    last: int,
    rows_a: int,
    rows_b: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What SafetyEval and ExpectedReward need of the clearances between the ego (H, A, F) and S's envelope
    [low, high] ahead of it (H,) each: ``clearance = max(low - d_E, d_E - high)``, the distance to the nearest
    position S may be at (negative inside the envelope; |d_S - d_E| when low = high).

    Returns (A, F) arrays: the smallest clearance over the 1-based steps first..last (inf if none), the
    clearances behind (low - d_E) and ahead (d_E - high) at the horizon's end, and for ``rows_a`` / ``rows_b``
    the last step tau <= rows with clearance <= threshold (0 if none).
    """
    steps, n_a, n_f = positions_m.shape
    window_min = np.full((n_a, n_f), np.inf)
    behind_end = np.empty((n_a, n_f))
    ahead_end = np.empty((n_a, n_f))
    last_bad_a = np.zeros((n_a, n_f), np.int64)
    last_bad_b = np.zeros((n_a, n_f), np.int64)
    for k in range(steps):
        tau = k + 1
        in_window = first <= tau <= last
        for i in range(n_a):
            for j in range(n_f):
                behind = s_low_ahead_m[k] - positions_m[k, i, j]
                ahead = positions_m[k, i, j] - s_high_ahead_m[k]
                size = max(behind, ahead)
                if in_window and size < window_min[i, j]:
                    window_min[i, j] = size
                if size <= threshold_m:
                    if tau <= rows_a:
                        last_bad_a[i, j] = tau
                    if tau <= rows_b:
                        last_bad_b[i, j] = tau
                if tau == steps:
                    behind_end[i, j] = behind
                    ahead_end[i, j] = ahead
    return window_min, behind_end, ahead_end, last_bad_a, last_bad_b


@njit(cache=True)
def best_reward_by_start(
    plan_reward: np.ndarray, last_bad: np.ndarray, reward_steps: int
) -> np.ndarray:
    """(A, T + 1) [a, s - 1]: the largest plan_reward[a, f] among follow-ups with last_bad[a, f] < s, or the
    smallest plan_reward[a, :] when there is none (every follow-up conflicts with a sample entering at s)."""
    table = np.empty((plan_reward.shape[0], reward_steps + 1))
    for i in range(plan_reward.shape[0]):
        best_reward_by_start_row(plan_reward[i], last_bad[i], reward_steps, table[i])
    return table


@njit(cache=True)
def best_reward_by_start_row(
    plan_reward: np.ndarray, last_bad: np.ndarray, reward_steps: int, out: np.ndarray
) -> None:
    """``best_reward_by_start`` of one action (its follow-ups' (F,) rewards and last unsafe steps), into ``out``."""
    worst = np.inf
    out[:] = -np.inf  # first by last unsafe step, then the running maximum over it
    for j in range(plan_reward.shape[0]):
        worst = min(worst, plan_reward[j])
        t = last_bad[j]
        if t <= reward_steps:
            out[t] = max(out[t], plan_reward[j])
    best = -np.inf
    for s in range(reward_steps + 1):  # column s holds starts s + 1: last bad step <= s
        best = max(best, out[s])
        out[s] = best if best > -np.inf else worst


@njit(cache=True)
def reward_after_reveal(
    speeds_mps: np.ndarray,
    positions_m: np.ndarray,
    followups: np.ndarray,
    s_ahead_m: np.ndarray,
    step_s: float,
    v_max_mps: float,
    limit_m: float,
    reward_steps: int,
    reveal_steps: np.ndarray,
    conflict_stop: int,
) -> np.ndarray:
    """(A, F, K) [a, f, k]: the best Q (sum of v_E over tau = 1..R) of the plan that applies a, then f up to
    the reveal step rho = reveal_steps[k], then the best follow-up g (any of ``followups``) from the decision
    at rho on; -inf if no g keeps it clear.

    "Clear": |gap| > ``limit_m`` at every step rho <= tau <= R with tau < ``conflict_stop`` (S in the ego's
    lane from its entry step rho on; 0: no constraint, e.g. route 1 once revealed). rho > R: no switch and
    no constraint within the reward horizon. Q rises with g, so the largest g that keeps the plan clear is
    the best one (searched from the top).
    """
    _, n_a, n_f = speeds_mps.shape
    n_k = reveal_steps.shape[0]
    table = np.empty((n_a, n_f, n_k))
    for i in range(n_a):
        for j in range(n_f):
            # prefix[t]: sum of the (a, f) plan's speeds over tau = 1..t
            prefix = np.zeros(reward_steps + 1)
            for k in range(reward_steps):
                prefix[k + 1] = prefix[k] + speeds_mps[k, i, j]
            for kk in range(n_k):
                rho = reveal_steps[kk]
                if rho > reward_steps:
                    table[i, j, kk] = prefix[reward_steps]
                    continue
                v_start, d_start = speeds_mps[rho - 1, i, j], positions_m[rho - 1, i, j]
                best = -np.inf
                if not (rho < conflict_stop and abs(s_ahead_m[rho - 1] - d_start) <= limit_m):
                    for g_index in range(n_f - 1, -1, -1):
                        g_dt = followups[g_index] * step_s
                        v_prev, d, post, ok = v_start, d_start, 0.0, True
                        for tau in range(rho + 1, reward_steps + 1):
                            v = min(max(v_start + g_dt * (tau - rho), 0.0), v_max_mps)
                            d += 0.5 * (v_prev + v) * step_s
                            v_prev = v
                            post += v
                            if tau < conflict_stop and abs(s_ahead_m[tau - 1] - d) <= limit_m:
                                ok = False
                                break
                        if ok:
                            best = prefix[rho] + post
                            break
                table[i, j, kk] = best
    return table


@njit(cache=True)
def searchsorted_left(values: np.ndarray, x: float) -> int:
    """``np.searchsorted(values, x)`` for an ascending ``values`` without NaN: the first index with values[i] >= x
    (a NaN ``x`` sorts last, as in numpy)."""
    if x != x:
        return values.shape[0]
    low, high = 0, values.shape[0]
    while low < high:
        middle = (low + high) // 2
        if values[middle] < x:
            low = middle + 1
        else:
            high = middle
    return low


@njit(cache=True)
def union_steps(
    s_high_m: np.ndarray,
    s_low_m: np.ndarray,
    entry_low_m: float,
    in_ego_lane: bool,
    stays: bool,
    exits: bool,
    diverge_m: float,
) -> tuple[int, int, int]:
    """(start, stop, exit_at) of ``safety.union_window``: the union set's horizon steps [start, stop) with S
    possibly in the ego's lane ((0, 0) if no feasible route can put it there), and route 3's latest ramp step,
    the first tau with d_S(tau) >= diverge on the envelope's low side (H+1 = beyond). S may enter from the first
    step its envelope's high side passes the entry point's lower bound."""
    steps = s_high_m.shape[0] - 1
    exit_at = min(searchsorted_left(s_low_m, diverge_m), steps + 1)
    if not (stays or exits):
        return 0, 0, exit_at
    start = 1 if in_ego_lane else min(1 + searchsorted_left(s_high_m, entry_low_m), steps + 1)
    return start, steps + 1 if stays else exit_at, exit_at


@njit(cache=True)
def known_conflict(
    d0_m: float,
    v0_mps: float,
    gain_per_s: float,
    desired_mps: float,
    accel_min_mps2: float,
    accel_max_mps2: float,
    step_s: float,
    steps: int,
    entry_low_m: float,
    in_ego_lane: bool,
    stays: bool,
    exits: bool,
    diverge_m: float,
    reward_steps: int,
) -> tuple[np.ndarray, np.ndarray, int, int, int, int, int, int, float, float]:
    """``safety.SafetyEvaluator.conflict``'s numbers when S's motion is known (its envelope is one path), in one
    call: ``s_path``'s (H+1,) positions [m] and speeds [m/s], ``union_steps`` on that path (start, stop,
    exit_at), then ``conflict_steps`` (first, last, rows_exit, S's slowest and fastest speeds after the
    horizon)."""
    d, v = s_path(
        d0_m, v0_mps, gain_per_s, desired_mps, accel_min_mps2, accel_max_mps2, step_s, steps
    )
    start, stop, exit_at = union_steps(d, d, entry_low_m, in_ego_lane, stays, exits, diverge_m)
    first, last, rows_exit, v_low, v_high = conflict_steps(
        start, stop, exit_at, steps, reward_steps, v[steps], v[steps], desired_mps
    )
    return d, v, start, stop, exit_at, first, last, rows_exit, v_low, v_high


@njit(cache=True)
def conflict_steps(
    start: int,
    stop: int,
    exit_at: int,
    steps: int,
    reward_steps: int,
    v_low_end_mps: float,
    v_high_end_mps: float,
    desired_mps: float,
) -> tuple[int, int, int, float, float]:
    """What ``safety.Conflict`` derives from the union set's steps [start, stop) of a horizon of ``steps``:
    (first, last) its 1-based steps inside the horizon ((1, 0) if it is empty; one that starts past the horizon
    is judged at its last step), the reward-horizon steps before route 3's ramp step ``exit_at``, and S's
    slowest and fastest speeds after the horizon (each of its trajectories moves monotonically to v_d from
    the envelope's end speeds)."""
    if start >= stop and stop <= steps:  # empty, and not one that may go on past the horizon
        first, last = 1, 0
    else:
        first, last = min(start, steps), steps if stop > steps else stop - 1
    rows_exit = min(exit_at, reward_steps + 1) - 1
    return first, last, rows_exit, min(v_low_end_mps, desired_mps), max(v_high_end_mps, desired_mps)
