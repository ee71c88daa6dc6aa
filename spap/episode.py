"""Run one episode: planner and S's driver command, the simulator integrates, metrics are taken.

Safety (paper Eq. 6): a step is safe iff ``l_E != l_S`` or ``|d_E - d_S| >= d_m``.
SUMO's own collision report is cross-checked: a collision on a step we call
safe is a bug and raises.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from spap.config.schema import AggressivenessConfig, PredictionConfig, ScenarioConfig
from spap.lanes import EGO_LANE
from spap.planners.base import EpisodeContext, Planner
from spap.scenario.spec import EpisodeSpec
from spap.scenario.surrounding import SurroundingDriver
from spap.sim.base import Simulator
from spap.sim.dynamics import bounded_accel
from spap.sim.state import State

StepHook = Callable[[State, float, Planner], None]

TRACE_FIELDS = ("time_s", "ego_d", "ego_v", "ego_accel", "s_d", "s_v", "s_lane", "s_indicating", "unsafe", "collision")


@dataclass(frozen=True)
class EpisodeResult:
    """Metrics of one (episode, planner) pair, plus the per-step trace if asked for."""

    metrics: dict[str, Any]
    trace: dict[str, np.ndarray] = field(default_factory=dict)


def is_unsafe(state: State, min_gap_m: float) -> bool:
    """Paper Eq. 6 violated at this step."""
    return state.ego_lane == state.s_lane and abs(state.gap_m) < min_gap_m


def make_context(spec: EpisodeSpec, planner: Planner, scenario: ScenarioConfig, prediction: PredictionConfig,
                 aggressiveness: AggressivenessConfig) -> EpisodeContext:
    """What ``planner`` is told about episode ``spec`` before step 0."""
    told = spec.q_a if planner.requires_aggressiveness else None
    built = None
    if planner.requires_prediction:
        from spap.prediction.model import build_prediction

        built = build_prediction(spec, scenario, prediction, aggressiveness, told_q_a=told)
    return EpisodeContext(seed=spec.seed, episode=spec.episode, prediction=built, told_q_a=told)


def run_episode(spec: EpisodeSpec, planner: Planner, simulator: Simulator, scenario: ScenarioConfig,
                context: EpisodeContext, keep_trace: bool = False, on_step: StepHook | None = None) -> EpisodeResult:
    """Simulate ``spec`` with ``planner`` for ``scenario.n_steps`` control steps."""
    clock = time.perf_counter()
    driver = SurroundingDriver(spec, scenario)
    planner.reset(context)
    state = simulator.reset(spec)
    n = scenario.n_steps
    trace = {name: np.zeros(n + 1) for name in TRACE_FIELDS}
    _store(trace, 0, state, 0.0, scenario)
    for k in range(n):
        wanted = planner.plan(state)
        ego_accel = bounded_accel(state.ego_v, wanted, scenario.step_s, scenario.speed_limit_mps)
        if on_step is not None:
            on_step(state, ego_accel, planner)
        s_accel, s_lane_cmd = driver.act(state)
        s_accel = bounded_accel(state.s_v, s_accel, scenario.step_s)
        state = simulator.step(ego_accel, s_accel, s_lane_cmd)
        trace["ego_accel"][k] = ego_accel
        _store(trace, k + 1, state, (k + 1) * scenario.step_s, scenario)
    if on_step is not None:
        on_step(state, float("nan"), planner)
    metrics = _metrics(spec, planner, trace, scenario)
    metrics["step_time_mean_s"] = (time.perf_counter() - clock) / n  # planner, driver and simulator
    return EpisodeResult(metrics=metrics, trace=trace if keep_trace else {})


def _store(trace: dict[str, np.ndarray], k: int, state: State, time_s: float, scenario: ScenarioConfig) -> None:
    unsafe = is_unsafe(state, scenario.min_gap_m)
    if state.collision and not unsafe:
        raise RuntimeError(f"SUMO reports a collision at step {k} that Eq. 6 calls safe: {state}")
    trace["time_s"][k] = time_s
    trace["ego_d"][k] = state.ego_d
    trace["ego_v"][k] = state.ego_v
    trace["s_d"][k] = state.s_d
    trace["s_v"][k] = state.s_v
    trace["s_lane"][k] = state.s_lane
    trace["s_indicating"][k] = state.s_indicating_right
    trace["unsafe"][k] = unsafe
    trace["collision"][k] = state.collision


def _metrics(spec: EpisodeSpec, planner: Planner, trace: dict[str, np.ndarray], scenario: ScenarioConfig) -> dict[str, Any]:
    unsafe = trace["unsafe"].astype(bool)
    same_lane = trace["s_lane"] == EGO_LANE
    gaps = np.abs(trace["s_d"] - trace["ego_d"])[same_lane]
    times = planner.decision_times_s
    return {
        "episode": spec.episode,
        "planner": planner.display_name,
        "route": spec.route,
        "q_a": spec.q_a,
        "p1": spec.route_probs[0],
        "p2": spec.route_probs[1],
        "p3": spec.route_probs[2],
        "safe": bool(not unsafe.any()),
        "unsafe_steps": int(unsafe.sum()),
        "first_unsafe_step": int(np.argmax(unsafe)) if unsafe.any() else -1,
        "collision_steps": int(trace["collision"].sum()),
        "min_gap_m": float(gaps.min()) if gaps.size else float("nan"),
        "average_speed": float(trace["ego_v"][1:].mean()),
        "final_speed": float(trace["ego_v"][-1]),
        "plan_time_mean_s": float(times.mean()),
        "plan_time_max_s": float(times.max()),
        "fallback_steps": planner.fallback_steps,
        "lc1_m": spec.lane_change_points_m[0],
        "lc2_m": spec.lane_change_points_m[1],
        "ego_v0_mps": spec.ego_v0_mps,
        "s_gap0_m": spec.s_d0_m - spec.ego_d0_m,
        "s_v0_mps": spec.s_v0_mps,
    }
