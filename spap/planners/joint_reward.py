"""ExpectedReward (Alg. 3, sampled model) when S's longitudinal parameters are uncertain (``scenario=uncertain_speed``).

Each sample n of Alg. 3 is then a joint draw of the entry point d_lc^2 and of S's parameters w_n = (k, a_max) from
the adapted box, so it has its own trajectory of S: its own entry step, its own ramp step (route 3) and its own
gaps. For each sample and route its value is the largest Q of the action's plans (one per follow-up) that keep
clear of that sample's S within the reward horizon: |d_S,n(tau) - d_E(tau)| > delta_d_s at every step from its
entry step on (to its ramp step on route 3); the smallest Q if none does (the rule of the known-speed path,
``fused._expected_reward``). Omega is the p'-weighted mean over the samples, route 1 being free. With a point box
every sample has the same trajectory and this is the known-speed path's value (``tests/test_joint_reward.py``).

SafetyEval is not sampled: it judges each action against the whole envelope (``safety``, ``fused``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from spap.planners.fused import pairwise_sum
from spap.planners.kernels import ego_at, ramp_cap, searchsorted_left


@njit(cache=True)
def sample_paths(
    s_d0_m: float,
    s_v0_mps: float,
    gains_per_s: np.ndarray,
    accel_maxs_mps2: np.ndarray,
    desired_mps: float,
    accel_min_mps2: float,
    step_s: float,
    steps: int,
) -> np.ndarray:
    """(rows, N, steps + 1) positions [m] of S under each sampled (k, a_max) (``kernels.s_path`` step by step)."""
    rows, n_samples = gains_per_s.shape
    paths = np.empty((rows, n_samples, steps + 1))
    for r in range(rows):
        for n in range(n_samples):
            d, v = s_d0_m, s_v0_mps
            paths[r, n, 0] = d
            gain, accel_max = gains_per_s[r, n], accel_maxs_mps2[r, n]
            for k in range(steps):
                accel = min(max(gain * (desired_mps - v), accel_min_mps2), accel_max)
                accel = max(accel, -v / step_s)
                d = d + v * step_s + 0.5 * accel * step_s * step_s
                v = v + accel * step_s
                paths[r, n, k + 1] = d
    return paths


@njit(cache=True)
def _clear(
    path: np.ndarray,
    ego_positions: np.ndarray,
    ego_d_m: float,
    first: int,
    last: int,
    limit_m: float,
) -> bool:
    """Whether a plan (positions d_E(tau) - d_E(0), tau = 1..R at index tau - 1) keeps |gap| > limit at every step
    first..last of one sample's S."""
    for tau in range(first, last + 1):
        if abs((path[tau] - ego_d_m) - ego_positions[tau - 1]) <= limit_m:
            return False
    return True


@njit(cache=True)
def _behind(
    path: np.ndarray,
    ego_positions: np.ndarray,
    ego_d_m: float,
    first: int,
    last: int,
    limit_m: float,
) -> bool:
    """Whether a plan stays more than ``limit_m`` behind one sample's S at every step first..last."""
    for tau in range(first, last + 1):
        if (path[tau] - ego_d_m) - ego_positions[tau - 1] <= limit_m:
            return False
    return True


@njit(cache=True)
def _largest_clear(
    path: np.ndarray,
    positions: np.ndarray,
    ego_d_m: float,
    first: int,
    last: int,
    limit_m: float,
    by_sides: bool,
) -> int:
    """The largest follow-up index whose plan keeps clear of one sample's S over first..last (-1: none), for an
    ascending grid (positions rise with the index at every step).

    ``by_sides``: no gap can jump over the unsafe band in one step (``fused.gaps_cannot_jump``), so a clear plan
    stays behind S throughout or ahead of it throughout. Plans ahead form an up-set and plans behind a down-set
    of the index, so the top plan is the answer if it is clear, else the largest plan behind, found by bisection.
    Otherwise every plan is tried from the top."""
    n_f = positions.shape[0]
    if _clear(path, positions[n_f - 1], ego_d_m, first, last, limit_m):
        return n_f - 1
    if not by_sides:
        for j in range(n_f - 2, -1, -1):
            if _clear(path, positions[j], ego_d_m, first, last, limit_m):
                return j
        return -1
    # the answer is in [low - 1, high - 1]: plans below low are behind, high is not
    low, high = (0, n_f - 1)
    while low < high:
        middle = (low + high) // 2
        if _behind(path, positions[middle], ego_d_m, first, last, limit_m):
            low = middle + 1
        else:
            high = middle
    return low - 1


@njit(cache=True)
def expected_reward_joint(
    v0_mps: float,
    ego_d_m: float,
    plan_reward: np.ndarray,
    actions: np.ndarray,
    followups: np.ndarray,
    step_s: float,
    v_max_mps: float,
    limit_m: float,
    reward_steps: int,
    paths_m: np.ndarray,
    entries_m: np.ndarray,
    entry_uncertain: bool,
    probs: np.ndarray,
    feasible: np.ndarray,
    diverge_m: float,
    by_sides: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """(A,) Omega (a sum of speeds [m/s]; ``fused.spap_decision`` gives it over H) and (A, N) each sample's
    p'-weighted value.

    ``plan_reward`` (A, F) Q of each plan; ``paths_m`` (A or 1, N, R + 1) each sample's S positions over the reward
    horizon; ``entries_m`` (A or 1, N) its d_lc^2 (used when ``entry_uncertain``; else S is in the lane, may enter
    now or cannot enter, and every sample starts at step 1); ``by_sides``: no gap can jump over the unsafe band in
    one step (``fused.gaps_cannot_jump`` over S's envelope, which holds every sample's trajectory).
    """
    n_a, n_f = plan_reward.shape
    n_samples = paths_m.shape[1]
    weight = 0.0
    for route in range(3):
        if feasible[route]:
            weight += probs[route]
    ascending = True
    for j in range(n_f - 1):
        ascending = ascending and followups[j] < followups[j + 1]
    positions = np.empty((n_f, reward_steps))  # one action's plans, d_E(tau) - d_E(0)
    reward = np.empty(n_a)
    per_sample = np.empty((n_a, n_samples))
    values = np.empty((2, n_samples))  # routes 2 and 3
    horizon = float(paths_m.shape[2] - 1)
    for i in range(n_a):
        free, worst = -np.inf, np.inf
        for j in range(n_f):
            free = max(free, plan_reward[i, j])
            worst = min(worst, plan_reward[i, j])
        if weight <= 0:
            reward[i] = free
            per_sample[i, :] = free
            continue
        v1 = min(max(v0_mps + actions[i] * step_s, 0.0), v_max_mps)
        for j in range(n_f):
            f_dt = followups[j] * step_s
            bound = v_max_mps if followups[j] > 0 else 0.0
            cap = ramp_cap(v1, f_dt, bound, horizon)
            for k in range(reward_steps):
                positions[j, k] = ego_at(
                    float(k + 1),
                    v0_mps,
                    v1,
                    f_dt,
                    0.5 * followups[j] * step_s,
                    bound,
                    cap,
                    step_s,
                    v_max_mps,
                )[0]
        row = i if paths_m.shape[0] > 1 else 0
        for n in range(n_samples):
            path = paths_m[row, n]
            start = (
                1 + searchsorted_left(path[:reward_steps], entries_m[row, n])
                if entry_uncertain
                else 1
            )
            # its ramp step (R + 1: beyond)
            exit_at = min(searchsorted_left(path, diverge_m), reward_steps + 1)
            for route in range(1, 3):
                if not feasible[route] or probs[route] == 0:
                    continue
                last = reward_steps if route == 1 else exit_at - 1
                best = -np.inf
                if ascending:  # Q rises with the follow-up: the largest clear plan is the best
                    j = _largest_clear(path, positions, ego_d_m, start, last, limit_m, by_sides)
                    best = plan_reward[i, j] if j >= 0 else -np.inf
                else:
                    for j in range(n_f):
                        if plan_reward[i, j] > best and _clear(
                            path, positions[j], ego_d_m, start, last, limit_m
                        ):
                            best = plan_reward[i, j]
                values[route - 1, n] = best if best > -np.inf else worst
        total = 0.0
        per_sample[i, :] = 0.0
        for route in range(3):
            p = probs[route]
            if not feasible[route] or p == 0:
                continue
            if route == 0:
                total += p * free
                per_sample[i, :] += p * free
                continue
            total += p * (pairwise_sum(values[route - 1]) / n_samples)
            for n in range(n_samples):
                per_sample[i, n] += p * values[route - 1, n]
        reward[i] = total / weight
        for n in range(n_samples):
            per_sample[i, n] /= weight
    return reward, per_sample
