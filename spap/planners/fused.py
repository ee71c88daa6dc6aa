"""One compiled pass per decision: SafetyEval and ExpectedReward of SPAP (Alg. 2-3) without the (H, A, F) arrays.

``spap_decision`` fuses what ``SafetyEvaluator.evaluate`` (rollouts, gap profile, terminal check, MinGap) and
``SpapEvaluator._expected_reward`` (sampled model) compute with numpy, and performs the same floating-point
operations in the same order (numba, no fast-math), so its results are bit-identical to that plain path:

- the ego's positions and speeds are the closed form of ``kernels.ego_rollouts`` (``kernels.ego_at``), evaluated
  only at the steps something looks at (the reward horizon, the conflict window, and the horizon's last step for
  the terminal check);
- Q (sum of v_E over the reward horizon) is summed step by step, as numpy sums along the leading axis;
- each route's mean over samples is numpy's pairwise sum (``pairwise_sum``) divided by N, as ``ndarray.mean``.

With S's parameters in a box (``scenario=uncertain_speed``) S is an envelope [low, high] and a plan's gap at a step
is its clearance max(low - d_E, d_E - high) (|d_S - d_E| when low = high, bit for bit); what follows holds for
it as for a gap, with "behind" meaning below the low side and "ahead" above the high side.

Two exact shortcuts skip work whose outcome is known (never an approximation: the results stay bit-identical):

- **The extreme follow-ups decide.** For one action, the ego's position at every step rises with the follow-up
  f, so the gap falls with f. Over the window a plan is *behind* (gap > 0 throughout), *ahead* (< 0) or it
  crosses; the safe behind plans are a down-set of f (gap, terminal speed and f <= 0 all favour smaller f) with
  MinGap falling in f, the safe ahead plans an up-set with MinGap rising in f. So the action is safe iff a_min
  or a_max as follow-up is, and its MinGap is the larger of theirs. This needs that no plan's gap can jump over
  the unsafe band [-delta, delta] in one step (checked per decision: the gap changes by at most the ego's top
  step v_max dt minus S's smallest step, or S's largest step; with an envelope, the low side's smallest and
  the high side's largest step, the band being wider by the envelope) and an ascending follow-up grid; otherwise, and
  for an unsafe action whose MinGap might be a crossing plan's (at most half that jump), every follow-up is
  scanned.
- **S out of reach.** If the window starts after the reward horizon and S is farther than the gap can shrink
  within it (plus delta_d_s), or no route that can put S in the ego's lane has any probability (Omega is then
  the free best Q), the reward horizon needs the speeds only (no step there is unsafe, or none counts).

``tests/test_fused.py`` checks it against the plain path and the loop-by-loop reference on random decisions.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from spap.planners.kernels import best_reward_by_start_row, ego_at, ramp_cap, searchsorted_left
from spap.planners.safety import NO_CONFLICT_GAP_M

# [m] ours: rounding allowance of the per-step gap bound (gaps are computed to ~1e-11 m)
ROUNDING_SLACK_M = 1e-6
_PAIRWISE_BLOCK = 128  # numpy's PW_BLOCKSIZE: blocks up to this size are summed with 8 accumulators


@njit(cache=True)
def _block_sum(values: np.ndarray, start: int, count: int) -> float:
    """numpy's sum of a block of at most ``_PAIRWISE_BLOCK`` values: 8 accumulators, then the rest in order."""
    if count < 8:
        total = 0.0
        for i in range(start, start + count):
            total += values[i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    unrolled = count - count % 8
    while i < unrolled:
        at = start + i
        r0 += values[at]
        r1 += values[at + 1]
        r2 += values[at + 2]
        r3 += values[at + 3]
        r4 += values[at + 4]
        r5 += values[at + 5]
        r6 += values[at + 6]
        r7 += values[at + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < count:
        total += values[start + i]
        i += 1
    return total


@njit(cache=True)
def repeated_sum(value: float, count: int) -> float:
    """``_block_sum`` of ``count`` <= ``_PAIRWISE_BLOCK`` copies of ``value``, without the copies: the 8
    accumulators then hold the same sum, so the same additions are made once."""
    if count < 8:
        total = 0.0
        for _ in range(count):
            total += value
        return total
    accumulator = value
    for _ in range(count // 8 - 1):
        accumulator += value
    pair = accumulator + accumulator
    total = (pair + pair) + (pair + pair)
    for _ in range(count % 8):
        total += value
    return total


@njit(cache=True)
def pairwise_sum(values: np.ndarray) -> float:
    """Sum of a contiguous float64 array in numpy's pairwise order (``np.add.reduce``): blocks of up to 128
    values, a longer run split in two halves (the first a multiple of 8) whose sums are added. The recursion
    is unrolled into a stack (numba's on-disk cache cannot hold a recursive function)."""
    if values.shape[0] <= _PAIRWISE_BLOCK:
        return _block_sum(values, 0, values.shape[0])
    starts = np.empty(64, np.int64)
    counts = np.empty(64, np.int64)
    phases = np.zeros(64, np.int64)  # 0: left half next, 1: right half next, 2: both summed
    partial = np.empty(64)
    starts[0], counts[0], top, result = 0, values.shape[0], 1, 0.0
    while top > 0:
        frame = top - 1
        count = counts[frame]
        if count <= _PAIRWISE_BLOCK:
            result = _block_sum(values, starts[frame], count)
            top -= 1
            continue
        half = count // 2
        half -= half % 8
        if phases[frame] == 0:
            phases[frame] = 1
            starts[top], counts[top], phases[top] = starts[frame], half, 0
            top += 1
        elif phases[frame] == 1:
            partial[frame], phases[frame] = result, 2
            starts[top], counts[top], phases[top] = starts[frame] + half, count - half, 0
            top += 1
        else:
            result = partial[frame] + result
            top -= 1
    return result


@njit(cache=True)
def spap_decision(
    v0_mps: float,
    ego_d_m: float,
    s_low_m: np.ndarray,
    s_high_m: np.ndarray,
    actions: np.ndarray,
    followups: np.ndarray,
    step_s: float,
    v_max_mps: float,
    limit_m: float,
    first: int,
    last: int,
    rows_stay: int,
    rows_exit: int,
    terminal: bool,
    s_v_low_mps: float,
    s_v_high_mps: float,
    reward_steps: int,
    entries_m: np.ndarray,
    entry_uncertain: bool,
    probs: np.ndarray,
    feasible: np.ndarray,
    s_known: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A,) safe, MinGap [m] and Omega / H (the p'-weighted expected Q over the reward horizon's H steps: a mean
    speed [m/s]) of every action, and (A, F) Q of every plan.

    ``s_low_m``, ``s_high_m`` (H+1,) S's envelope, equal with ``s_known`` (S's motion known: Omega uses it; else
    Omega is left to ``joint_reward.expected_reward_joint``, which samples S's parameters, and is returned as
    zeros); ``first..last`` the conflict window's 1-based steps (1, 0: none);
    ``rows_stay`` / ``rows_exit`` the reward-horizon steps where a route-2 / route-3 conflict can be;
    ``terminal``: the window goes past the horizon (the gap must only grow afterwards, S's final speed in
    [s_v_low, s_v_high]); ``entries_m`` (A or 1, N) samples of d_lc^2; ``probs``/``feasible`` (3,): p' and the
    feasible routes.
    """
    steps = s_low_m.shape[0] - 1
    n_a, n_f = actions.shape[0], followups.shape[0]
    horizon = float(steps)
    f_dt, half_f_dt, bound = np.empty(n_f), np.empty(n_f), np.empty(n_f)
    for j in range(n_f):
        f_dt[j] = followups[j] * step_s
        half_f_dt[j] = 0.5 * followups[j] * step_s
        bound[j] = v_max_mps if followups[j] > 0 else 0.0
    s_rel = np.empty(steps + 1)  # S (its envelope's low side) ahead of the ego's position now [m]
    for k in range(steps + 1):
        s_rel[k] = s_low_m[k] - ego_d_m
    # and its high side (equal to s_rel, bit for bit, when S's motion is known)
    s_high_rel = np.empty(steps + 1)
    for k in range(steps + 1):
        s_high_rel[k] = s_high_m[k] - ego_d_m
    # the window's steps past the reward horizon: a plain minimum, no bookkeeping
    window_stop = min(last, steps)
    s_step_min, s_step_max = _s_step_range(s_low_m, s_high_m)
    # [m] |change of a gap| per step
    gap_jump_max = max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M
    # [m] largest |gap| over the window of a plan whose gap changes sign in it
    crossing_gap_max = 0.5 * gap_jump_max
    ascending = True
    for j in range(n_f - 1):
        ascending = ascending and followups[j] < followups[j + 1]
    # no gap can jump over the unsafe band
    by_extremes = ascending and n_f >= 2 and gap_jump_max < 2 * limit_m
    # [m] from step 0 on
    first_jump = max(max(v0_mps, v_max_mps) * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M
    # no step of the window in the reward horizon (none at all: first > last), and no step there can be unsafe
    # (S out of reach) or none matters (no route that puts S in the ego's lane has any probability: Omega is
    # route 1's, the free best Q)
    conflicts_weigh = (feasible[1] and probs[1] != 0) or (feasible[2] and probs[2] != 0)
    quiet = (first > reward_steps or first > last) and (
        (first > reward_steps and abs(s_rel[0]) - reward_steps * first_jump > limit_m)
        or not conflicts_weigh
    )
    safe = np.zeros(n_a, np.bool_)
    min_gap = np.empty(n_a)
    plan_reward = np.zeros((n_a, n_f))
    # [0]: a conflict that stays (route 2), [1]: one that exits (3)
    last_bad = np.zeros((2, n_a, n_f), np.int64)
    # each follow-up's ramp_cap, smallest |gap| on the window
    ramps, window_min = (np.empty(n_f), np.empty(n_f))
    for i in range(n_a):
        v1 = min(max(v0_mps + actions[i] * step_s, 0.0), v_max_mps)
        for j in range(n_f):
            ramps[j] = ramp_cap(v1, f_dt[j], bound[j], horizon)
            window_min[j] = np.inf
        # the reward horizon: Q, the last unsafe steps, the window
        for tau in range(1, reward_steps + 1):
            t = float(tau)
            in_window = first <= tau <= last
            if quiet:  # no gap can be unsafe here and the window starts later: Q only
                for j in range(n_f):
                    # ego_at's speed
                    plan_reward[i, j] += min(max(v1 + f_dt[j] * (t - 1.0), 0.0), v_max_mps)
                continue
            for j in range(n_f):
                position, speed = ego_at(
                    t, v0_mps, v1, f_dt[j], half_f_dt[j], bound[j], ramps[j], step_s, v_max_mps
                )
                size = max(s_rel[tau] - position, position - s_high_rel[tau])
                if in_window:
                    window_min[j] = min(window_min[j], size)
                if size <= limit_m:
                    if tau <= rows_stay:
                        last_bad[0, i, j] = tau
                    if tau <= rows_exit:
                        last_bad[1, i, j] = tau
                plan_reward[i, j] += speed
        rest = max(first, reward_steps + 1)  # the window's steps past the reward horizon
        scan_from, scan_to = 0, n_f  # the follow-ups whose window is scanned one by one (below)
        # the extreme follow-ups decide (module docstring), unless both are close to S
        if by_extremes:
            window_min[0], window_min[n_f - 1] = _window_min_pair(
                window_min[0],
                window_min[n_f - 1],
                rest,
                window_stop,
                s_rel,
                s_high_rel,
                v0_mps,
                v1,
                (f_dt[0], half_f_dt[0], bound[0], ramps[0]),
                (f_dt[n_f - 1], half_f_dt[n_f - 1], bound[n_f - 1], ramps[n_f - 1]),
                step_s,
                v_max_mps,
            )
            ok_low, gap_low = pair_ok(
                window_min[0],
                terminal,
                horizon,
                s_rel[steps],
                s_high_rel[steps],
                v0_mps,
                v1,
                followups[0],
                f_dt[0],
                half_f_dt[0],
                bound[0],
                ramps[0],
                step_s,
                v_max_mps,
                limit_m,
                s_v_low_mps,
                s_v_high_mps,
            )
            ok_high, gap_high = pair_ok(
                window_min[n_f - 1],
                terminal,
                horizon,
                s_rel[steps],
                s_high_rel[steps],
                v0_mps,
                v1,
                followups[n_f - 1],
                f_dt[n_f - 1],
                half_f_dt[n_f - 1],
                bound[n_f - 1],
                ramps[n_f - 1],
                step_s,
                v_max_mps,
                limit_m,
                s_v_low_mps,
                s_v_high_mps,
            )
            if ok_low or ok_high or max(gap_low, gap_high) >= crossing_gap_max:
                safe[i] = ok_low or ok_high
                min_gap[i] = (
                    max(gap_low if ok_low else -np.inf, gap_high if ok_high else -np.inf)
                    if safe[i]
                    else max(gap_low, gap_high)
                )
                continue
            # an unsafe action whose MinGap may be a middle follow-up's: every one
            scan_from, scan_to = 1, n_f - 1
        for j in range(scan_from, scan_to):
            window_min[j] = _window_min(
                window_min[j],
                rest,
                window_stop,
                s_rel,
                s_high_rel,
                v0_mps,
                v1,
                f_dt[j],
                half_f_dt[j],
                bound[j],
                ramps[j],
                step_s,
                v_max_mps,
            )
        best_ok, best_any = -np.inf, -np.inf
        for j in range(n_f):
            ok, pair_gap = pair_ok(
                window_min[j],
                terminal,
                horizon,
                s_rel[steps],
                s_high_rel[steps],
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
                s_v_low_mps,
                s_v_high_mps,
            )
            if ok:
                safe[i] = True
                best_ok = max(best_ok, pair_gap)
            best_any = max(best_any, pair_gap)
        min_gap[i] = best_ok if safe[i] else best_any
    # sum of p' over the feasible routes, in route order (numpy's sum of probs[feasible])
    weight = 0.0
    for route in range(3):
        if feasible[route]:
            weight += probs[route]
    if not s_known:
        return safe, min_gap, np.zeros(n_a), plan_reward  # an envelope: Omega needs each sample's S
    return (
        safe,
        min_gap,
        _expected_reward(
            plan_reward,
            last_bad,
            s_low_m,
            reward_steps,
            entries_m,
            entry_uncertain,
            probs,
            feasible,
            weight,
        ),
        plan_reward,
    )


@njit(cache=True)
def _s_step_range(s_low_m: np.ndarray, s_high_m: np.ndarray) -> tuple[float, float]:
    """[m] S's smallest step (on its envelope's low side) and largest (on its high side) over the horizon."""
    s_step_min, s_step_max = np.inf, -np.inf
    for k in range(s_low_m.shape[0] - 1):
        s_step_min = min(s_step_min, s_low_m[k + 1] - s_low_m[k])
        s_step_max = max(s_step_max, s_high_m[k + 1] - s_high_m[k])
    return s_step_min, s_step_max


@njit(cache=True)
def gaps_cannot_jump(
    s_low_m: np.ndarray, s_high_m: np.ndarray, v_max_mps: float, step_s: float, limit_m: float
) -> bool:
    """Whether no plan's gap to any trajectory inside S's envelope can jump over [-limit, limit] in one step: the
    ego moves at most v_max dt and S (any trajectory of the box: its speeds lie between the two sides') between
    the low side's smallest and the high side's largest step (``spap_decision``'s condition)."""
    s_step_min, s_step_max = _s_step_range(s_low_m, s_high_m)
    return max(v_max_mps * step_s - s_step_min, s_step_max) + ROUNDING_SLACK_M < 2 * limit_m


@njit(cache=True, inline="always")
def _window_min(
    smallest: float,
    start: int,
    stop: int,
    s_rel: np.ndarray,
    s_high_rel: np.ndarray,
    v0_mps: float,
    v1_mps: float,
    f_dt: float,
    half_f_dt: float,
    bound_mps: float,
    ramp_steps: float,
    step_s: float,
    v_max_mps: float,
) -> float:
    """min(``smallest``, the clearance to S's envelope over the 1-based steps start..stop) of one plan."""
    for tau in range(start, stop + 1):
        position, _ = ego_at(
            float(tau), v0_mps, v1_mps, f_dt, half_f_dt, bound_mps, ramp_steps, step_s, v_max_mps
        )
        smallest = min(smallest, max(s_rel[tau] - position, position - s_high_rel[tau]))
    return smallest


@njit(cache=True, inline="always")
def _window_min_pair(
    smallest_a: float,
    smallest_b: float,
    start: int,
    stop: int,
    s_rel: np.ndarray,
    s_high_rel: np.ndarray,
    v0_mps: float,
    v1_mps: float,
    plan_a: tuple[float, float, float, float],
    plan_b: tuple[float, float, float, float],
    step_s: float,
    v_max_mps: float,
) -> tuple[float, float]:
    """``_window_min`` of two plans in one loop (two independent chains: the processor overlaps them), each
    plan given as its (f dt, f dt / 2, bound, ramp steps)."""
    fa, half_a, bound_a, ramp_a = plan_a
    fb, half_b, bound_b, ramp_b = plan_b
    for tau in range(start, stop + 1):
        t = float(tau)
        position_a, _ = ego_at(t, v0_mps, v1_mps, fa, half_a, bound_a, ramp_a, step_s, v_max_mps)
        position_b, _ = ego_at(t, v0_mps, v1_mps, fb, half_b, bound_b, ramp_b, step_s, v_max_mps)
        low, high = s_rel[tau], s_high_rel[tau]
        smallest_a = min(smallest_a, max(low - position_a, position_a - high))
        smallest_b = min(smallest_b, max(low - position_b, position_b - high))
    return smallest_a, smallest_b


@njit(cache=True, inline="always")
def pair_ok(
    window_min_m: float,
    terminal: bool,
    horizon: float,
    s_end_low_m: float,
    s_end_high_m: float,
    v0_mps: float,
    v1_mps: float,
    followup_mps2: float,
    f_dt: float,
    half_f_dt: float,
    bound_mps: float,
    ramp_steps: float,
    step_s: float,
    v_max_mps: float,
    limit_m: float,
    s_v_low_mps: float,
    s_v_high_mps: float,
) -> tuple[bool, float]:
    """(safe against the whole union set, MinGap capped at NO_CONFLICT_GAP_M [m]) of a follow-up whose smallest
    clearance over the window is ``window_min_m``; with ``terminal``, also the check that the gap can only grow
    after the horizon (S's envelope ahead of the ego at the horizon's end: ``s_end_low_m``, ``s_end_high_m``).
    Scalars only: a caller's loop indexes its arrays (a view made per call would cost more than the check)."""
    pair_gap = min(window_min_m, NO_CONFLICT_GAP_M)
    ok = pair_gap > limit_m
    if terminal and ok:
        position, v_end = ego_at(
            horizon, v0_mps, v1_mps, f_dt, half_f_dt, bound_mps, ramp_steps, step_s, v_max_mps
        )
        behind = s_end_low_m - position > limit_m and followup_mps2 <= 0 and v_end <= s_v_low_mps
        ahead = position - s_end_high_m > limit_m and followup_mps2 >= 0 and v_end >= s_v_high_mps
        ok = behind or ahead
    return ok, pair_gap


@njit(cache=True)
def _expected_reward(
    plan_reward: np.ndarray,
    last_bad: np.ndarray,
    s_d_m: np.ndarray,
    reward_steps: int,
    entries_m: np.ndarray,
    entry_uncertain: bool,
    probs: np.ndarray,
    feasible: np.ndarray,
    weight: float,
) -> np.ndarray:
    """(A,) Alg. 3 (sampled model) over H: p'_1 times the free best Q plus, for routes 2 and 3, p'_i times the mean
    over samples of the best Q among follow-ups whose last unsafe step comes before the sample's entry step, all
    divided by the reward horizon's steps H (Omega / H, the mean ego speed [m/s], as numpy divides the array)."""
    n_a, n_f = plan_reward.shape
    n_samples = entries_m.shape[1]
    reward = np.empty(n_a)
    values = np.empty(n_samples)
    # each sample's first step in the ego's lane, capped at T + 1
    starts = np.ones(n_samples, np.int64)
    one_start = True
    best_by_start = np.empty(reward_steps + 1)
    for i in range(n_a):
        free = -np.inf
        for j in range(n_f):
            free = max(free, plan_reward[i, j])
        if weight <= 0:
            reward[i] = free / reward_steps
            continue
        # a sample set per action, or one shared
        if entry_uncertain and (i == 0 or entries_m.shape[0] > 1):
            row = i if entries_m.shape[0] > 1 else 0
            within = s_d_m[:reward_steps]
            beyond = within[reward_steps - 1]
            for n in range(n_samples):  # min(1 + np.searchsorted(s_d_m, entry), T + 1)
                entry = entries_m[row, n]
                starts[n] = (
                    reward_steps + 1 if entry > beyond else 1 + searchsorted_left(within, entry)
                )
            one_start = True  # every sample enters at the same step: their values are equal
            for n in range(1, n_samples):
                one_start = one_start and starts[n] == starts[0]
        total = 0.0
        for route in range(3):
            p = probs[route]
            if not feasible[route] or p == 0:
                continue
            if route == 0:
                total += p * free
                continue
            best_reward_by_start_row(
                plan_reward[i], last_bad[route - 1, i], reward_steps, best_by_start
            )
            if one_start and n_samples <= _PAIRWISE_BLOCK:
                summed = repeated_sum(best_by_start[starts[0] - 1], n_samples)
            else:
                for n in range(n_samples):
                    values[n] = best_by_start[starts[n] - 1]
                summed = pairwise_sum(values)
            total += p * (summed / n_samples)
        reward[i] = total / weight / reward_steps
    return reward


@njit(cache=True)
def best_safe_action(
    expected_reward: np.ndarray,
    min_gap_m: np.ndarray,
    safe: np.ndarray,
    gap_weight_per_s: float,
    gap_cap_m: float,
    comfort_weight_s: float,
    actions: np.ndarray,
    previous_accel: float,
) -> int:
    """Alg. 1's choice among the safe actions: the last index of the largest phi = Omega / H + w min(delta_d, cap),
    less ``comfort_weight_s`` |a - previous| when that weight is > 0 (NaN previous: none); -1 if no action is
    safe. ``spap.planners.spap.safe_phi`` and ``last_argmax`` in one loop, operation for operation."""
    any_safe = False
    for j in range(actions.shape[0]):
        any_safe = any_safe or safe[j]
    if not any_safe:
        return -1
    best, index = -np.inf, -1
    # from the top: ties keep the larger action (Alg. 1's ">=")
    for j in range(actions.shape[0] - 1, -1, -1):
        phi = (
            expected_reward[j] + gap_weight_per_s * min(min_gap_m[j], gap_cap_m)
            if safe[j]
            else -np.inf
        )
        if comfort_weight_s > 0 and previous_accel == previous_accel:
            phi = phi - comfort_weight_s * abs(actions[j] - previous_accel)
        if phi > best or index < 0:
            best, index = phi, j
    return index
