"""A deliberately plain, loop-by-loop SafetyEval / ExpectedReward to check the vectorised one against.

Written from the paper's Algorithms 2-3 and the rules in spap.planners.spap's
docstring, sharing nothing with it but the dynamics helpers and the adapted
prediction (the input).
"""

from __future__ import annotations

import math

import numpy as np

from spap.planners.safety import ROUNDING_MARGIN_M
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.state import State
from spap.scenario.surrounding import s_accel_mps2
from spap.sim.dynamics import ballistic_step, bounded_accel


def s_path_by_steps(
    state: State,
    scenario,
    steps: int,
    gain_per_s: float | None = None,  # type: ignore[no-untyped-def]
    accel_max_mps2: float | None = None,
):
    """S's positions and speeds step by step, with the scenario's fixed parameters unless given."""
    gain = scenario.s_speed_gain_per_s if gain_per_s is None else gain_per_s
    accel_max = scenario.s_accel_max_mps2 if accel_max_mps2 is None else accel_max_mps2
    d, v = [state.s_d], [state.s_v]
    for _ in range(steps):
        accel = bounded_accel(
            v[-1], s_accel_mps2(v[-1], scenario, gain, accel_max), scenario.step_s
        )
        nd, nv = ballistic_step(d[-1], v[-1], accel, scenario.step_s)
        d.append(nd)
        v.append(nv)
    return d, v


def ego_path_by_steps(state: State, a: float, f: float, scenario, steps: int):  # type: ignore[no-untyped-def]
    d, v, out_d, out_v = state.ego_d, state.ego_v, [], []
    for k in range(steps):
        accel = bounded_accel(v, a if k == 0 else f, scenario.step_s, scenario.speed_limit_mps)
        d, v = ballistic_step(d, v, accel, scenario.step_s)
        out_d.append(d)
        out_v.append(v)
    return out_d, out_v  # tau = 1..H


def _in_lane(tau: int, entry_m: float, s_d: list[float], in_lane_now: bool) -> bool:
    return in_lane_now or s_d[tau - 1] >= entry_m


def _on_ramp(tau: int, s_d: list[float], diverge_m: float) -> bool:
    return s_d[tau] >= diverge_m


def _union(adapted: AdaptedPrediction, s_d: list[float], steps: int, diverge_m: float):  # type: ignore[no-untyped-def]
    """union(tau): whether S may be in the ego's lane at tau (tau > steps: past the horizon)."""
    routes = [r for r in (1, 2) if adapted.feasible[r]]  # array index 1 = route 2, 2 = route 3

    def union(t: int) -> bool:
        if not routes:
            return False
        if t > steps:  # beyond the horizon: route 2 stays for ever, route 3 only until the ramp
            return 1 in routes or not _on_ramp(steps, s_d, diverge_m)
        entered = _in_lane(t, adapted.entry_low_m, s_d, adapted.in_ego_lane)
        return entered and (1 in routes or not _on_ramp(t, s_d, diverge_m))

    return union


def _plan_ok(ego_d, ego_v, f, s_d, s_v, steps, threshold, scenario, conflict):  # type: ignore[no-untyped-def]
    """(ok, min_gap) for one ego plan against S occupying the ego's lane at steps ``conflict(tau)``."""
    gaps = [abs(s_d[t] - ego_d[t - 1]) for t in range(1, steps + 1) if conflict(t)]
    min_gap = min(gaps) if gaps else None
    ok = all(g > threshold for g in gaps)
    if conflict(steps + 1):  # the conflict may go on past the horizon
        v_d = scenario.desired_speed
        gap_end = s_d[steps] - ego_d[-1]
        behind = gap_end > 0 and f <= 0 and ego_v[-1] <= min(s_v[steps], v_d)
        ahead = gap_end < 0 and f >= 0 and ego_v[-1] >= max(s_v[steps], v_d)
        ok = ok and abs(gap_end) > threshold and (behind or ahead)
        if min_gap is None:
            min_gap = abs(gap_end)
    return ok, (100.0 if min_gap is None else min(min_gap, 100.0))


def reference_evaluate(
    state: State,
    adapted: AdaptedPrediction,
    entries: np.ndarray,
    actions: np.ndarray,
    scenario,
    steps: int,
    threshold: float,
    diverge_m: float,
    reward_steps: int,
):  # type: ignore[no-untyped-def]
    """(safe (A,), min_gap (A,), mean-speed reward (A,)) by brute force; Q sums v_E over ``reward_steps``.

    ``entries``: (N,) entry points shared by all actions, or (A, N), row a for action a.
    """
    # the planners' rule: |gap| <= delta_d_s + 1e-9 m is unsafe
    threshold = threshold + ROUNDING_MARGIN_M
    s_d, s_v = s_path_by_steps(state, scenario, steps)
    union = _union(adapted, s_d, steps, diverge_m)

    safe, min_gap = [], []
    for a in actions:
        plans = [(ego_path_by_steps(state, a, f, scenario, steps), f) for f in actions]
        results = [
            _plan_ok(d, v, f, s_d, s_v, steps, threshold, scenario, union) for (d, v), f in plans
        ]
        any_ok = any(ok for ok, _ in results)
        safe.append(any_ok)
        min_gap.append(max(g for ok, g in results if ok) if any_ok else max(g for _, g in results))
    fixed = (
        np.full(entries.shape, scenario.s_speed_gain_per_s),
        np.full(entries.shape, scenario.s_accel_max_mps2),
    )
    reward = reference_joint_reward(
        state,
        adapted,
        entries,
        *fixed,
        actions,
        scenario,
        steps,
        threshold - ROUNDING_MARGIN_M,
        diverge_m,
        reward_steps,
    )  # every sample: S known
    return np.array(safe), np.array(min_gap), reward


def _first_step(s_d: list[float], entry_m: float, steps: int) -> int:
    """First tau >= 1 with S commanded into the lane at ``entry_m`` by tau - 1 (steps + 1: beyond the horizon)."""
    for tau in range(1, steps + 1):
        if s_d[tau - 1] >= entry_m:
            return tau
    return steps + 1


def _switched_path(state: State, a: float, f: float, g: float, rho: int, scenario, steps: int):  # type: ignore[no-untyped-def]
    """Positions and speeds at tau = 1..steps: a at step 0, f at the decisions 1..rho - 1, g from decision rho on."""
    d, v, out_d, out_v = state.ego_d, state.ego_v, [], []
    for k in range(steps):
        wanted = a if k == 0 else (f if k < rho else g)
        accel = bounded_accel(v, wanted, scenario.step_s, scenario.speed_limit_mps)
        d, v = ballistic_step(d, v, accel, scenario.step_s)
        out_d.append(d)
        out_v.append(v)
    return out_d, out_v


def _after_entry(
    adapted: AdaptedPrediction, s_d: list[float], steps: int, diverge_m: float
) -> tuple[int, bool]:
    """(first tau at which S in the lane no longer constrains: never while route 2 is feasible, else the
    ramp; whether S's entry is still uncertain)."""
    exit_at = next((t for t in range(steps + 1) if _on_ramp(t, s_d, diverge_m)), steps + 1)
    uncertain = (
        adapted.consistent
        and not adapted.in_ego_lane
        and bool(adapted.feasible[1] or adapted.feasible[2])
    )
    return (steps + 1 if adapted.feasible[1] else exit_at), uncertain


def _revealed_expectation(
    adapted: AdaptedPrediction,
    samples: np.ndarray,
    s_d: list[float],
    steps: int,
    reward_steps: int,
    stop: int,
    value,
):  # type: ignore[no-untyped-def]
    """The p'-weighted mean of value(reveal step, constrained until) over the routes and samples: route 1 is
    revealed at the latest entry's step and free afterwards; a route-2/3 sample at its entry step. None if no
    route has weight."""
    total, weight = 0.0, 0.0
    for index in range(3):
        p = adapted.probs[index]
        if not adapted.feasible[index] or p == 0:
            continue
        weight += p
        if index == 0:
            total += p * value(
                min(_first_step(s_d, adapted.entry_high_m, steps), reward_steps + 1), 0
            )
        else:
            total += p * float(
                np.mean(
                    [
                        value(min(_first_step(s_d, e, steps), reward_steps + 1), stop)
                        for e in samples
                    ]
                )
            )
    return total / weight if weight > 0 else None


def reference_adaptive_reward(
    state: State,
    adapted: AdaptedPrediction,
    entries: np.ndarray,
    actions: np.ndarray,
    scenario,
    steps: int,
    threshold: float,
    diverge_m: float,
    reward_steps: int,
):  # type: ignore[no-untyped-def]
    """(A,) mean-speed reward of ``reward_model=adaptive`` by brute force, from its rule in words: each
    sample's plan keeps a union-safe follow-up f until the step at which the sample is revealed (S seen in
    the lane at its entry step; for route 1, S seen outside the lane at the latest possible entry's step),
    then may take any follow-up g that keeps it clear of S in the lane from the reveal on (for as long as
    route 2 is feasible S may stay; otherwise until the ramp) within the reward horizon; no switch is
    always allowed."""
    # the planners' rule: |gap| <= delta_d_s + 1e-9 m is unsafe
    threshold = threshold + ROUNDING_MARGIN_M
    s_d, s_v = s_path_by_steps(state, scenario, steps)
    union = _union(adapted, s_d, steps, diverge_m)
    stop, uncertain = _after_entry(adapted, s_d, steps, diverge_m)
    out = []
    for action_index, a in enumerate(actions):
        samples = entries[action_index] if entries.ndim == 2 else entries
        union_safe = [
            f
            for f in actions
            if _plan_ok(
                *ego_path_by_steps(state, a, f, scenario, steps),
                f,
                s_d,
                s_v,
                steps,
                threshold,
                scenario,
                union,
            )[0]
        ]
        prefixes = union_safe or list(actions)
        keep = max(
            sum(ego_path_by_steps(state, a, f, scenario, steps)[1][:reward_steps]) for f in prefixes
        )

        def value(rho: int, constrained_until: int, a=a, prefixes=prefixes, keep=keep) -> float:
            best = keep
            for f in prefixes:
                for g in actions:
                    d, v = _switched_path(state, a, f, g, rho, scenario, steps)
                    if all(
                        abs(s_d[t] - d[t - 1]) > threshold
                        for t in range(rho, reward_steps + 1)
                        if t < constrained_until
                    ):
                        best = max(best, sum(v[:reward_steps]))
            return best

        expected = (
            _revealed_expectation(adapted, samples, s_d, steps, reward_steps, stop, value)
            if uncertain
            else None
        )
        out.append((keep if expected is None else expected) / reward_steps)
    return np.array(out)


def reference_recourse_reward(
    state: State,
    adapted: AdaptedPrediction,
    entries: np.ndarray,
    actions: np.ndarray,
    scenario,
    steps: int,
    threshold: float,
    diverge_m: float,
    reward_steps: int,
):  # type: ignore[no-untyped-def]
    """(A,) mean-speed reward of ``reward_model=recourse`` by brute force: one follow-up f for every sample
    until the sample's reveal (the same reveals as ``reference_adaptive_reward``), then that sample's best g
    keeping it clear of S in the lane from the reveal on; a sample no g keeps clear rules f out. f ranges
    over every follow-up; Omega = max over f of the p'-weighted mean over samples; if every f is ruled
    out, the best Q of any plan."""
    # the planners' rule: |gap| <= delta_d_s + 1e-9 m is unsafe
    threshold = threshold + ROUNDING_MARGIN_M
    s_d, _ = s_path_by_steps(state, scenario, steps)
    stop, uncertain = _after_entry(adapted, s_d, steps, diverge_m)
    out = []
    for action_index, a in enumerate(actions):
        samples = entries[action_index] if entries.ndim == 2 else entries

        def value(f: float, rho: int, constrained_until: int, a=a) -> float:
            if rho > reward_steps:
                return sum(ego_path_by_steps(state, a, f, scenario, steps)[1][:reward_steps])
            best = -math.inf
            for g in actions:
                d, v = _switched_path(state, a, f, g, rho, scenario, steps)
                if all(
                    abs(s_d[t] - d[t - 1]) > threshold
                    for t in range(rho, reward_steps + 1)
                    if t < constrained_until
                ):
                    best = max(best, sum(v[:reward_steps]))
            return best

        best_f = -math.inf
        for f in actions:
            expected = (
                _revealed_expectation(
                    adapted,
                    samples,
                    s_d,
                    steps,
                    reward_steps,
                    stop,
                    lambda rho, until, f=f: value(f, rho, until),
                )
                if uncertain
                else None
            )
            best_f = max(best_f, value(f, reward_steps + 1, 0) if expected is None else expected)
        if best_f == -math.inf:
            best_f = max(
                sum(ego_path_by_steps(state, a, f, scenario, steps)[1][:reward_steps])
                for f in actions
            )
        out.append(best_f / reward_steps)
    return np.array(out)


def reference_joint_reward(
    state: State,
    adapted: AdaptedPrediction,
    entries: np.ndarray,
    gains: np.ndarray,
    accel_maxs: np.ndarray,
    actions: np.ndarray,
    scenario,
    steps: int,
    threshold: float,
    diverge_m: float,
    reward_steps: int,
):  # type: ignore[no-untyped-def]
    """(A,) mean-speed reward of ExpectedReward when each sample n is a joint draw of the entry point ``entries``
    and S's parameters (``gains``, ``accel_maxs``), all (N,) or (A, N): sample n's own S trajectory decides its
    entry step, its ramp step and its gaps; its value is the best Q of the plans clear of it within the reward
    horizon (the smallest Q if none), route 1 being free; the p'-weighted mean over samples."""
    # the planners' rule: |gap| <= delta_d_s + 1e-9 m is unsafe
    threshold = threshold + ROUNDING_MARGIN_M
    reward = []
    for action_index, a in enumerate(actions):

        def row(values: np.ndarray, action_index: int = action_index) -> np.ndarray:
            return values[action_index] if values.ndim == 2 else values

        plans = [(ego_path_by_steps(state, a, f, scenario, steps), f) for f in actions]
        sums = [sum(v[:reward_steps]) for (_, v), _ in plans]
        total, weight = 0.0, 0.0
        for index in range(3):
            p = adapted.probs[index]
            if not adapted.feasible[index] or p == 0:
                continue
            weight += p
            if index == 0:
                total += p * max(sums)
                continue
            per_sample = []
            for entry, gain, accel_max in zip(row(entries), row(gains), row(accel_maxs)):
                s_d, s_v = s_path_by_steps(state, scenario, steps, gain, accel_max)

                def conflict(t: int, entry=entry, index=index, s_d=s_d) -> bool:
                    if t > reward_steps:
                        return False
                    inside = (
                        adapted.in_ego_lane
                        or (adapted.consistent and s_d[t - 1] >= entry)
                        or not adapted.consistent
                    )
                    return inside and (index == 1 or not _on_ramp(t, s_d, diverge_m))

                clear = [
                    sums_v
                    for ((d, v), f), sums_v in zip(plans, sums)
                    if _plan_ok(d, v, f, s_d, s_v, steps, threshold, scenario, conflict)[0]
                ]
                per_sample.append(max(clear) if clear else min(sums))
            total += p * float(np.mean(per_sample))
        reward.append((total / weight if weight > 0 else max(sums)) / reward_steps)
    return np.array(reward)
