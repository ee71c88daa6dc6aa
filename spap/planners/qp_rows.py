"""MPC's QP data for one decision in one compiled pass: both branches' row bounds, whether each can be feasible,
and the linear cost (``spap.planners.mpc.EgoQp``).

Rows are [z (nb); v(tau) - v0 (H); d(tau) - d0 - tau dt v0 on the conflict window (W)]: a position row off the
window bounds nothing, so it is left out of the problem (DAQP returns the same solution, bit for bit, in about
half the time; ``tests/test_fused.py``). The operations are numpy's of the plain construction, in the same order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from spap.planners.kernels import ego_at, ramp_cap

BEHIND, AHEAD = 0, 1  # branch rows of the bound arrays (``mpc.BRANCHES`` order)


@njit(cache=True)
def _extreme_position(
    tau: float, horizon: float, v0_mps: float, accel_mps2: float, step_s: float, v_max_mps: float
) -> float:
    """d_E(tau) - d_E(0) [m] of holding ``accel_mps2`` from the first step on (``kernels.ego_at`` with action =
    follow-up; ``horizon`` = H)."""
    v1 = min(max(v0_mps + accel_mps2 * step_s, 0.0), v_max_mps)
    f_dt = accel_mps2 * step_s
    bound = v_max_mps if accel_mps2 > 0 else 0.0
    return ego_at(
        tau,
        v0_mps,
        v1,
        f_dt,
        0.5 * accel_mps2 * step_s,
        bound,
        ramp_cap(v1, f_dt, bound, horizon),
        step_s,
        v_max_mps,
    )[0]


@njit(cache=True)
def branch_bounds(
    v0_mps: float,
    ego_d_m: float,
    s_low_m: np.ndarray,
    s_high_m: np.ndarray,
    tau_dt_s: np.ndarray,
    first: int,
    last: int,
    terminal: bool,
    s_v_low_mps: float,
    s_v_high_mps: float,
    gap_m: float,
    n_blocks: int,
    accel_min_mps2: float,
    accel_max_mps2: float,
    v_max_mps: float,
    step_s: float,
    slack_m: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(2, nb + H + W) lower and upper row bounds of the behind and ahead branches, and (2,) whether each may have
    a plan that passes verification (its bounds are consistent and full acceleration / full braking reach every
    position bound within ``slack_m``).

    ``s_low_m``, ``s_high_m`` (H+1,): S's envelope (the same positions if its motion is known): behind rows
    keep clear of the low side, ahead rows of the high side.
    ``first..last``: the window's 1-based steps (W = last - first + 1; none: 1, 0); ``terminal``: the conflict
    may last past the horizon, so the last speed must not let S close in (behind: at most S's lowest speed
    afterwards, ahead: at least its highest); ``gap_m`` = delta_d_s + margin.
    """
    steps = s_low_m.shape[0] - 1
    width = max(last - first + 1, 0)
    n_rows = n_blocks + steps + width
    lower, upper = np.empty((2, n_rows)), np.empty((2, n_rows))
    viable = np.ones(2, np.bool_)
    speed_last = n_blocks + steps - 1
    # every plan lies between full acceleration and full braking: their positions on the window, both branches'
    farthest, nearest = np.empty(width), np.empty(width)
    for k in range(width):
        tau = first + k
        free_run = tau_dt_s[tau - 1] * v0_mps
        farthest[k] = (
            _extreme_position(float(tau), float(steps), v0_mps, accel_max_mps2, step_s, v_max_mps)
            - free_run
        )
        nearest[k] = (
            _extreme_position(float(tau), float(steps), v0_mps, accel_min_mps2, step_s, v_max_mps)
            - free_run
        )
    for b in range(2):
        lower[b, :n_blocks], upper[b, :n_blocks] = accel_min_mps2, accel_max_mps2
        lower[b, n_blocks : n_blocks + steps], upper[b, n_blocks : n_blocks + steps] = (
            -v0_mps,
            v_max_mps - v0_mps,
        )
        for k in range(width):
            tau = first + k
            row = n_blocks + steps + k
            if b == BEHIND:
                s_rel = (s_low_m[tau] - ego_d_m) - tau_dt_s[tau - 1] * v0_mps
                lower[b, row], upper[b, row] = -np.inf, s_rel - gap_m
            else:
                s_rel = (s_high_m[tau] - ego_d_m) - tau_dt_s[tau - 1] * v0_mps
                lower[b, row], upper[b, row] = s_rel + gap_m, np.inf
        if terminal:
            if b == BEHIND:
                upper[b, speed_last] = min(upper[b, speed_last], s_v_low_mps - v0_mps)
            else:
                lower[b, speed_last] = max(lower[b, speed_last], s_v_high_mps - v0_mps)
        for row in range(n_rows):
            if lower[b, row] > upper[b, row]:
                viable[b] = False
        for k in range(width):
            row = n_blocks + steps + k
            if not (
                farthest[k] >= lower[b, row] - slack_m and nearest[k] <= upper[b, row] + slack_m
            ):
                viable[b] = False
    return lower, upper, viable


@njit(cache=True)
def linear_cost(
    v0_mps: float,
    v_max_mps: float,
    last_accel_mps2: float,
    speed_row_sums: np.ndarray,
    jerk_first: np.ndarray,
    jerk_weight: float,
    steps: int,
) -> np.ndarray:
    """(nb,) the QP's linear cost: (2 / H) (speed-row sums x (v0 - v_max) - w_j x jerk-first x last accel)."""
    speed_error = v0_mps - v_max_mps
    out = np.empty(speed_row_sums.shape[0])
    for k in range(out.shape[0]):
        out[k] = (2.0 / steps) * (
            speed_row_sums[k] * speed_error - jerk_weight * jerk_first[k] * last_accel_mps2
        )
    return out


@njit(cache=True)
def verified_plan(
    z: np.ndarray,
    rows: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    accel_min_mps2: float,
    accel_max_mps2: float,
    slack: float,
    first_position_row: int,
) -> tuple[np.ndarray, bool, float]:
    """The solver's block accelerations clipped to [a_min, a_max] (as np.clip), whether they meet every bounded
    row within ``slack``, and their smallest distance [m] to a position bound (inf without position rows).

    Rows are the blocks themselves (the first nb bounds) and ``rows`` @ blocks (the rest; from
    ``first_position_row`` of ``rows`` on, the window's positions, bounded on one side by S's envelope
    -+ the gap). The dot products are summed in order, not as BLAS sums them, so a value within ~1e-15 of
    a bound +- the slack (half the 5 cm margin) could be judged otherwise than numpy would."""
    n_blocks = z.shape[0]
    blocks = np.empty(n_blocks)
    clearance = np.inf
    for k in range(n_blocks):
        blocks[k] = min(max(z[k], accel_min_mps2), accel_max_mps2)
    for k in range(n_blocks):
        if not (blocks[k] >= lower[k] - slack and blocks[k] <= upper[k] + slack):
            return blocks, False, clearance
    for r in range(rows.shape[0]):
        value = 0.0
        for k in range(n_blocks):
            value += rows[r, k] * blocks[k]
        low, high = lower[n_blocks + r], upper[n_blocks + r]
        if not (value >= low - slack and value <= high + slack):
            return blocks, False, clearance
        if r >= first_position_row:
            clearance = min(clearance, value - low, high - value)
    return blocks, True, clearance


@njit(cache=True)
def traffic_choices(
    v0_mps: float,
    ego_d_m: float,
    paths_m: np.ndarray,
    first: np.ndarray,
    last: np.ndarray,
    terminal: np.ndarray,
    s_speeds_mps: np.ndarray,
    tau_dt_s: np.ndarray,
    gap_m: float,
    n_blocks: int,
    accel_min_mps2: float,
    accel_max_mps2: float,
    v_max_mps: float,
    step_s: float,
    slack_m: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The QPs of MPC in traffic, one per choice of behind or ahead for each of the K' vehicles whose window
    meets the horizon (``first[k] <= last[k]``; paths (K, H+1), windows' 1-based steps, past the horizon, and
    (K, 2) speeds after it): (C, nb + 2H) lower and upper bounds over every row, each vehicle's branch rows
    (``branch_bounds``, off its window unbounded) intersected, and (C, K') the choices' branches, in
    ``itertools.product`` order (the first vehicle's branch varies slowest). A choice with a branch that
    cannot pass verification, or whose bounds contradict each other, is left out."""
    steps = paths_m.shape[1] - 1
    n_full = n_blocks + 2 * steps
    meeting = np.flatnonzero(first <= last)
    n_m = meeting.shape[0]
    full_lower, full_upper = np.empty((n_m, 2, n_full)), np.empty((n_m, 2, n_full))
    viable = np.empty((n_m, 2), np.bool_)
    for m in range(n_m):
        k = meeting[m]
        lower, upper, viable[m] = branch_bounds(
            v0_mps,
            ego_d_m,
            paths_m[k],
            paths_m[k],
            tau_dt_s,
            first[k],
            last[k],
            terminal[k],
            s_speeds_mps[k, 0],
            s_speeds_mps[k, 1],
            gap_m,
            n_blocks,
            accel_min_mps2,
            accel_max_mps2,
            v_max_mps,
            step_s,
            slack_m,
        )
        on_window = n_blocks + steps + first[k] - 1
        for b in range(2):  # ``mpc.EgoQp._full``: the window's position rows, the others unbounded
            full_lower[m, b, :] = -np.inf
            full_upper[m, b, :] = np.inf
            full_lower[m, b, : n_blocks + steps] = lower[b, : n_blocks + steps]
            full_upper[m, b, : n_blocks + steps] = upper[b, : n_blocks + steps]
            full_lower[m, b, on_window : n_blocks + steps + last[k]] = lower[b, n_blocks + steps :]
            full_upper[m, b, on_window : n_blocks + steps + last[k]] = upper[b, n_blocks + steps :]
    n_choices = 1 << n_m
    out_lower, out_upper = np.empty((n_choices, n_full)), np.empty((n_choices, n_full))
    choices = np.empty((n_choices, n_m), np.int64)
    count = 0
    for code in range(n_choices):
        ok = True
        for m in range(n_m):
            choices[count, m] = (code >> (n_m - 1 - m)) & 1
            ok = ok and viable[m, choices[count, m]]
        if not ok:
            continue
        for row in range(n_full):
            low, high = -np.inf, np.inf
            for m in range(n_m):
                low = max(low, full_lower[m, choices[count, m], row])
                high = min(high, full_upper[m, choices[count, m], row])
            out_lower[count, row], out_upper[count, row] = low, high
            ok = ok and low <= high
        if ok:
            count += 1
    return out_lower[:count], out_upper[:count], choices[:count]
