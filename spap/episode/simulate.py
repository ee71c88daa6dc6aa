"""Simulate one episode: the planner and S's driver command, the simulator integrates, metrics are taken.

``simulate_episode`` is the one way from a config to an episode's metrics (sweeps, replay, timing and
Table II's sampling check all use it): draw episode K of the seed, tell the planner what it may know,
run, and optionally record it for rerun and call a hook every step.

Safety (paper Eq. 6) is ``State.is_unsafe``. SUMO's own collision report is cross-checked: a
collision on a step we call safe is a bug and raises, but where a vehicle straddles the diverge point (its
front on the ramp, its rear still beside the ego's lane; only ever seen with S braking against its speed
law under ``stress``): there the collision counts as unsafe.

With several surrounding vehicles (``scenario.vehicles`` > 1, docs/traffic.md) each has its own driver, and
the row adds the columns of ``spap.episode.traffic``.

Under ``stress`` (docs/stress.md) the planner sees S through ``Observer`` and its accelerations are applied
through ``Actuator``; S's driver may brake against its speed law. The metrics always use the true state.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from spap.config.schema import (
    AggressivenessConfig,
    PredictionConfig,
    ScenarioConfig,
    StressConfig,
)
from spap.episode.observation import Observer
from spap.episode.recording import EpisodeRecorder
from spap.episode.traffic import add_trace_fields, store_others, traffic_metrics
from spap.errors import SimulationError
from spap.network import diverge_position_m
from spap.planners.base import EpisodeContext, Planner
from spap.prediction.model import Q_RANGE, build_prediction
from spap.scenario.lanes import EGO_LANE, RAMP_LANE
from spap.scenario.spec import NO_STRESS, EpisodeSpec, sample_episode
from spap.scenario.state import State, eq6_unsafe
from spap.scenario.surrounding import SurroundingDriver, VehicleDriver
from spap.sim.actuation import Actuator
from spap.sim.base import Simulator
from spap.sim.dynamics import bounded_accel

StepHook = Callable[
    [State, float, Planner], None
]  # (state, commanded ego acceleration or NaN after the last step, planner)

# wall times: differ between runs
TIMING_COLUMNS = ("plan_time_mean_s", "plan_time_max_s", "step_time_mean_s")
# [m/s^2] ours: a planner's acceleration this far outside [a_min, a_max] is clipped
ACCEL_TOLERANCE_MPS2 = 1e-6
# [m/s^2] ours: a change of acceleration between two steps counted as a jump (ride comfort)
ACCEL_JUMP_MPS2 = 4.0


class EpisodeSetting(Protocol):
    """What defines the episodes of a run (a SweepConfig or a sweep's frozen ChunkJob: read-only)."""

    @property
    def seed(self) -> int: ...
    @property
    def scenario(self) -> ScenarioConfig: ...
    @property
    def prediction(self) -> PredictionConfig: ...
    @property
    def aggressiveness(self) -> AggressivenessConfig: ...
    @property
    def stress(self) -> StressConfig: ...


@dataclass(frozen=True)
class EpisodeResult:
    """Metrics of one (episode, planner) pair, plus the per-step trace if asked for."""

    metrics: dict[str, Any]
    trace: dict[str, np.ndarray] = field(default_factory=dict)


def make_context(
    spec: EpisodeSpec, planner: Planner, scenario: ScenarioConfig, prediction: PredictionConfig
) -> EpisodeContext:
    """What ``planner`` is told about episode ``spec`` before step 0: a prediction of each surrounding vehicle
    if it requires one. A "+agg" planner is told each vehicle's q_a as its model allows it, clipped to [-1, 1]
    (it lies outside only under ``stress.q_a_excess``)."""
    told = [
        min(max(v.q_a, Q_RANGE[0]), Q_RANGE[1]) if planner.requires_aggressiveness else None
        for v in spec.vehicles
    ]
    if not planner.requires_prediction:
        return EpisodeContext(seed=spec.seed, episode=spec.episode, told_q_a=told[0])
    built = tuple(
        build_prediction(spec, scenario, prediction, told_q_a=told_j, vehicle=j)
        for j, told_j in enumerate(told, start=1)
    )
    return EpisodeContext(
        seed=spec.seed,
        episode=spec.episode,
        prediction=built[0],
        told_q_a=told[0],
        predictions=built if spec.traffic else (),
    )


def simulate_episode(
    setting: EpisodeSetting,
    episode: int,
    planner: Planner,
    simulator: Simulator,
    record_to: Path | None = None,
    on_step: StepHook | None = None,
    keep_trace: bool = False,
) -> EpisodeResult:
    """Episode ``episode`` of ``setting`` with ``planner``; with ``record_to``, also a rerun recording there."""
    spec = sample_episode(
        setting.seed, episode, setting.scenario, setting.aggressiveness, setting.stress
    )
    context = make_context(spec, planner, setting.scenario, setting.prediction)
    stress = setting.stress
    if record_to is None:
        return run_episode(
            spec, planner, simulator, setting.scenario, context, keep_trace, on_step, stress
        )
    with EpisodeRecorder(
        record_to, spec, planner.display_name, setting.scenario, stress=stress
    ) as recorder:
        hooks = [recorder.on_step] + ([on_step] if on_step is not None else [])

        def both(state: State, ego_accel: float, planner_: Planner) -> None:
            for hook in hooks:
                hook(state, ego_accel, planner_)

        return run_episode(
            spec, planner, simulator, setting.scenario, context, keep_trace, both, stress
        )


def run_episode(
    spec: EpisodeSpec,
    planner: Planner,
    simulator: Simulator,
    scenario: ScenarioConfig,
    context: EpisodeContext,
    keep_trace: bool = False,
    on_step: StepHook | None = None,
    stress: StressConfig = NO_STRESS,
) -> EpisodeResult:
    """Simulate ``spec`` with ``planner`` for ``scenario.n_steps`` control steps (an episode drawn elsewhere:
    the theorem's property test builds its own), under ``stress``'s perturbations if any."""
    clock = time.perf_counter()
    driver = SurroundingDriver(spec, scenario, stress)
    others = [VehicleDriver(vehicle, scenario) for vehicle in spec.traffic]  # vehicles 2..K
    planner.reset(context)
    state = simulator.reset(spec)
    n, step_s = scenario.n_steps, scenario.step_s
    observer = Observer(spec, stress, n) if stress.observes_noise else None
    actuator = Actuator(stress, scenario) if stress.bends_actuation else None
    # [m/s^2] outside these an asked acceleration is clipped and counted, never silently
    accel_min, accel_max = scenario.ego_accel_min_mps2, scenario.ego_accel_max_mps2
    asked_low, asked_high = accel_min - ACCEL_TOLERANCE_MPS2, accel_max + ACCEL_TOLERANCE_MPS2
    states = [state]  # the true state at every step (the trace is built from them at the end)
    applied: list[float] = []  # [m/s^2] the ego's acceleration from each step
    clipped = 0
    # looked up once: this loop runs every control step of every episode
    plan, act, advance, v_max = planner.plan, driver.act, simulator.step, scenario.speed_limit_mps
    keep_state, keep_accel = states.append, applied.append
    for _ in range(n):
        wanted = plan(state if observer is None else observer.observe(state))
        if not asked_low <= wanted <= asked_high:
            wanted = min(max(wanted, accel_min), accel_max)
            clipped += 1
        if actuator is not None:
            wanted = actuator.apply(wanted)
        ego_accel = bounded_accel(state.ego_v, wanted, step_s, v_max)
        if on_step is not None:
            on_step(state, ego_accel, planner)
        s_accel, s_lane_cmd = act(state)
        s_accel = bounded_accel(state.s_v, s_accel, step_s)
        commands = _commands(others, state, step_s) if others else ()
        state = advance(ego_accel, s_accel, s_lane_cmd, commands)
        if state.collision:  # a collision Eq. 6 calls safe stops the episode at its step
            _unsafe(state, scenario)
        keep_accel(ego_accel)
        keep_state(state)
    if on_step is not None:
        on_step(state, float("nan"), planner)
    trace = _trace(spec, states, applied, scenario)
    metrics = _metrics(spec, planner, trace)
    if others:
        metrics.update(traffic_metrics(spec, trace, scenario.min_gap_m))
    metrics.update(comfort(trace["ego_accel"][:n], scenario.step_s))
    # steps whose asked acceleration was outside [a_min, a_max]
    metrics["accel_clipped_steps"] = clipped
    # Theorem 3.1's assumption held for this episode: the truth inside the prediction's support (None: no prediction)
    # (S braking against its speed law leaves the prediction's support)
    metrics["prediction_conservative"] = (
        None
        if context.prediction is None
        else all(p.covers_vehicle(v) for p, v in zip(context.vehicle_predictions, spec.vehicles))
        and not driver.brakes
    )
    metrics["step_time_mean_s"] = (time.perf_counter() - clock) / n  # planner, driver and simulator
    return EpisodeResult(metrics=metrics, trace=trace if keep_trace else {})


def comfort(accel_mps2: np.ndarray, step_s: float) -> dict[str, float | int]:
    """Ride comfort of the applied accelerations of an episode's steps (ours, not in the paper): the largest
    and the mean absolute jerk, and the number of jumps of ACCEL_JUMP_MPS2 or more between consecutive steps."""
    change = np.abs(np.diff(accel_mps2))
    if not change.size:
        return {"max_abs_jerk_mps3": 0.0, "mean_abs_jerk_mps3": 0.0, "accel_jumps": 0}
    jerk = change / step_s
    return {  # a sum over the size is numpy's mean, without its wrapper's cost
        "max_abs_jerk_mps3": float(jerk.max()),
        "mean_abs_jerk_mps3": float(jerk.sum()) / jerk.size,
        "accel_jumps": int(np.count_nonzero(change >= ACCEL_JUMP_MPS2)),
    }


def differing_metrics(expected: dict[str, Any], got: dict[str, Any]) -> list[str]:
    """Keys of ``expected`` (an episode's row) whose value ``got`` does not reproduce exactly, wall times aside."""
    return [k for k, v in expected.items() if k not in TIMING_COLUMNS and not _same(v, got.get(k))]


def check_reproduced(expected: dict[str, Any], got: dict[str, Any]) -> None:
    """Raise if a re-simulated episode's metrics differ from its row in any non-timing column."""
    differing = differing_metrics(expected, got)
    if differing:
        raise SimulationError(
            f"re-simulating episode {expected.get('episode')} of {expected.get('planner')} gave other "
            f"{', '.join(differing)} than its row: the simulation is not deterministic"
        )


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and np.isnan(a):
        return isinstance(b, float) and np.isnan(b)
    return bool(a == b)


def _commands(
    drivers: list[VehicleDriver], state: State, step_s: float
) -> list[tuple[float, int | None]]:
    """Vehicles 2..K's commands at ``state``, accelerations speed-bounded as S's."""
    commands = []
    for driver, vehicle in zip(drivers, state.others):
        accel, lane = driver.command(vehicle.d_m, vehicle.v_mps, vehicle.lane)
        commands.append((bounded_accel(vehicle.v_mps, accel, step_s), lane))
    return commands


def straddles_the_diverge(state: State, vehicle_length_m: float) -> bool:
    """Whether a surrounding vehicle has its front on the ramp (paper lane 3) and its body still over the
    approach edge's end, within a vehicle length of the ego in lane 2: the one place a SUMO collision has no
    Eq. 6 counterpart (lane ids say it has left the ego's lane; its rear has not)."""
    diverge_m = diverge_position_m()
    return state.ego_lane == EGO_LANE and any(
        v.lane == RAMP_LANE
        and v.d_m - vehicle_length_m < diverge_m
        and abs(v.d_m - state.ego_d) < vehicle_length_m
        for v in state.vehicles
    )


def _unsafe(state: State, scenario: ScenarioConfig) -> bool:
    """Eq. 6 violated at ``state``, or SUMO's collision where a vehicle straddles the diverge point (the one
    place lane ids part from the road); any other collision that Eq. 6 calls safe is a bug and raises."""
    unsafe = state.is_unsafe(scenario.min_gap_m)
    if state.collision and not unsafe:
        if not straddles_the_diverge(state, scenario.vehicle_length_m):
            raise RuntimeError(
                f"SUMO reports a collision at step {state.step} that Eq. 6 calls safe: {state}"
            )
        return True
    return unsafe


def _trace(
    spec: EpisodeSpec, states: list[State], applied: list[float], scenario: ScenarioConfig
) -> dict[str, np.ndarray]:
    """The per-step trace of an episode's true states (time, E's and S's position, speed, lane, indicator,
    Eq. 6 and SUMO's collision), ``ego_accel`` (the acceleration applied from each step, 0 after the last)
    and, with several vehicles, vehicles 2..K (``spap.episode.traffic``)."""
    n = len(states) - 1
    # State's fields 1..8, one row each: ego_d, ego_v, ego_lane, s_d, s_v, s_lane, s_indicating_right, collision
    values = np.array(list(zip(*states))[1:9], dtype=float)
    trace = {
        "time_s": np.arange(n + 1) * scenario.step_s,
        "ego_d": values[0],
        "ego_v": values[1],
        "s_d": values[3],
        "s_v": values[4],
        "s_lane": values[5],
        "s_indicating": values[6],
        "collision": values[7],
        "ego_accel": np.array([*applied, 0.0]),
    }
    ego_lane, ego_d, gap_m = values[2], values[0], scenario.min_gap_m
    unsafe = eq6_unsafe(ego_lane, ego_d, trace["s_lane"], trace["s_d"], gap_m)
    if spec.traffic:
        add_trace_fields(trace, spec, n)
        for k, state in enumerate(states):
            store_others(trace, k, state)
        for j in range(len(spec.traffic)):
            unsafe |= eq6_unsafe(
                ego_lane, ego_d, trace["others_lane"][:, j], trace["others_d"][:, j], gap_m
            )
    for step in np.flatnonzero(
        trace["collision"].astype(bool) & ~unsafe
    ):  # collisions Eq. 6 calls safe
        unsafe[step] = _unsafe(states[int(step)], scenario)
    trace["unsafe"] = unsafe.astype(float)
    return trace


def _metrics(spec: EpisodeSpec, planner: Planner, trace: dict[str, np.ndarray]) -> dict[str, Any]:
    unsafe = trace["unsafe"].astype(bool)
    unsafe_steps = int(np.count_nonzero(unsafe))
    same_lane = trace["s_lane"] == EGO_LANE
    gaps = np.abs(trace["s_d"] - trace["ego_d"])[same_lane]
    times = planner.decision_times_s
    speeds = trace["ego_v"][1:]
    # each mean is a sum over the size, as numpy's mean is (without its wrapper's cost)
    return {
        "episode": spec.episode,
        "planner": planner.display_name,
        "route": spec.route,
        "q_a": spec.q_a,
        "p1": spec.route_probs[0],
        "p2": spec.route_probs[1],
        "p3": spec.route_probs[2],
        "safe": unsafe_steps == 0,
        "unsafe_steps": unsafe_steps,
        "first_unsafe_step": int(unsafe.argmax()) if unsafe_steps else -1,
        "collision_steps": int(np.count_nonzero(trace["collision"])),
        "min_gap_m": float(gaps.min()) if gaps.size else float("nan"),
        "average_speed": float(speeds.sum()) / speeds.size,
        "final_speed": float(trace["ego_v"][-1]),
        "plan_time_mean_s": float(times.sum()) / times.size,
        "plan_time_max_s": float(times.max()),
        "fallback_steps": planner.fallback_steps,
        "lc1_m": spec.lane_change_points_m[0],
        "lc2_m": spec.lane_change_points_m[1],
        "ego_v0_mps": spec.ego_v0_mps,
        "s_gap0_m": spec.s_d0_m - spec.ego_d0_m,
        "s_v0_mps": spec.s_v0_mps,
        "s_speed_gain_per_s": spec.s_speed_gain_per_s,
        "s_accel_max_mps2": spec.s_accel_max_mps2,
        # [m] d_S - d_E at the end: < 0, the ego ahead
        "final_gap_m": float(trace["s_d"][-1] - trace["ego_d"][-1]),
    }
