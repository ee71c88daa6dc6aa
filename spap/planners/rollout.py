"""Trajectories over a planning horizon, shared by SPAP and MPC.

Horizon steps are tau = 0..H (tau = 0 is now). The ego applies action ``a`` at
tau = 0 and then a constant follow-up acceleration ``f`` (speed kept in
[0, v_max] as the simulator does); S follows its speed keeping, known or with its parameters in a
box (``s_envelope``: the box's corner trajectories bound every other). S is in
the ego's lane at tau iff it was commanded there at tau - 1, i.e. iff
d_S(tau - 1) >= d_lc^2, and route 3 leaves at the first tau with
d_S(tau) >= diverge.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from spap.config.schema import ScenarioConfig
from spap.errors import ConfigError
from spap.planners.kernels import ego_rollouts, s_path
from spap.scenario.speed_box import SpeedBox


def action_grid(a_min: float, a_max: float, step: float) -> np.ndarray:
    """(A,) accelerations a_min, a_min + step, ..., a_max [m/s^2] (paper Alg. 1, lines 5-6 and 20)."""
    count = int(round((a_max - a_min) / step)) + 1
    grid = a_min + step * np.arange(count)
    if not np.isclose(grid[-1], a_max):
        raise ConfigError(
            "planner.accel_step_mps2",
            step,
            f"a step that divides [a_min, a_max] = [{a_min}, {a_max}]",
        )
    grid[-1] = a_max
    return grid


def s_trajectory(
    s_d_m: float, s_v_mps: float, scenario: ScenarioConfig, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """(H+1,) positions [m] and speeds [m/s] of S under its speed keeping with the scenario's fixed
    parameters, tau = 0..H (``s_envelope`` over a parameter box).

    Bit-identical to stepping ``s_accel_mps2`` / ``bounded_accel`` / ``ballistic_step`` (compiled loop).
    """
    return _s_path_with(
        s_d_m, s_v_mps, scenario.s_speed_gain_per_s, scenario.s_accel_max_mps2, scenario, steps
    )


class SEnvelope(NamedTuple):
    """(H+1,) each, tau = 0..H: the lowest and highest positions [m] and the speeds [m/s] of those two
    trajectories of S over its parameter box (the box's corners, ``SpeedBox.corners``). With a point box both
    sides are the same arrays."""

    d_low_m: np.ndarray
    v_low_mps: np.ndarray
    d_high_m: np.ndarray
    v_high_mps: np.ndarray

    @property
    def is_path(self) -> bool:
        """Whether S's motion is known (one trajectory)."""
        return self.d_low_m is self.d_high_m


def known_speed_law(box: SpeedBox | None, scenario: ScenarioConfig) -> tuple[float, float] | None:
    """S's (gain [1/s], maximum acceleration [m/s^2]) when ``box`` fixes them (None: the scenario's), else
    None (S's motion is then an envelope)."""
    if box is None:
        return scenario.s_speed_gain_per_s, scenario.s_accel_max_mps2
    return (box.gain_low_per_s, box.accel_max_low_mps2) if box.is_point else None


def s_envelope(
    s_d_m: float, s_v_mps: float, box: SpeedBox | None, scenario: ScenarioConfig, steps: int
) -> SEnvelope:
    """S's envelope over ``box`` (None: the scenario's fixed parameters) from its state, tau = 0..H; one
    trajectory (``s_trajectory``'s, bit for bit) when the box is a point."""
    law = known_speed_law(box, scenario)
    if law is not None:
        d, v = _s_path_with(s_d_m, s_v_mps, *law, scenario, steps)
        return SEnvelope(d, v, d, v)
    assert box is not None
    low, high = box.corners(float(s_v_mps), scenario.desired_speed)
    return SEnvelope(
        *_s_path_with(s_d_m, s_v_mps, *low, scenario, steps),
        *_s_path_with(s_d_m, s_v_mps, *high, scenario, steps),
    )


def _s_path_with(
    s_d_m: float,
    s_v_mps: float,
    gain_per_s: float,
    accel_max_mps2: float,
    scenario: ScenarioConfig,
    steps: int,
) -> tuple[np.ndarray, np.ndarray]:
    return s_path(
        float(s_d_m),
        float(s_v_mps),
        float(gain_per_s),
        scenario.desired_speed,
        scenario.s_accel_min_mps2,
        float(accel_max_mps2),
        scenario.step_s,
        steps,
    )


@dataclass(frozen=True)
class EgoRollouts:
    """Ego trajectories for every (action, follow-up) pair.

    positions_m: (H, A, F) d_E(tau) - d_E(0) for tau = 1..H (time-major: fast accumulation).
    speeds_mps: (H, A, F) v_E(tau) for tau = 1..H.
    reward: (A, F) sum over tau = 1..H of J = v_E (paper: J(t) = v_E(t)).
    """

    actions: np.ndarray
    followups: np.ndarray
    positions_m: np.ndarray
    speeds_mps: np.ndarray
    reward: np.ndarray


class EgoRolloutModel:
    """Ego trajectories for every (action, follow-up) pair from any speed.

    Positions use sum_{j<=tau} (v_{j-1} + v_j) dt / 2 = dt (V(tau) - v_tau / 2 + v_0 / 2) with V the
    running sum of speeds, in closed form (``spap.planners.kernels.ego_rollouts``).
    """

    def __init__(
        self, actions: np.ndarray, followups: np.ndarray, scenario: ScenarioConfig, steps: int
    ) -> None:
        self.actions = np.ascontiguousarray(actions, dtype=float)
        self.followups = np.ascontiguousarray(followups, dtype=float)
        self.steps, self.dt, self.v_max = steps, scenario.step_s, scenario.speed_limit_mps

    def __call__(self, v0_mps: float) -> EgoRollouts:
        positions, speeds, summed = ego_rollouts(
            float(v0_mps), self.actions, self.followups, self.dt, self.v_max, self.steps
        )
        return EgoRollouts(self.actions, self.followups, positions, speeds, summed)


def plan_path(d0_m: float, v0_mps: float, accels_mps2: np.ndarray, step_s: float) -> np.ndarray:
    """(H,) positions [m] at tau = 1..H of a plan of step accelerations (ballistic update)."""
    speeds = v0_mps + step_s * np.cumsum(accels_mps2)
    previous = np.concatenate([[v0_mps], speeds[:-1]])
    positions: np.ndarray = d0_m + np.cumsum(0.5 * (previous + speeds) * step_s)
    return positions


def entry_steps(s_positions_m: np.ndarray, entry_points_m: np.ndarray) -> np.ndarray:
    """First horizon step tau >= 1 with S in the ego's lane for each entry point d_lc^2 (H+1 = beyond)."""
    return 1 + np.searchsorted(s_positions_m, entry_points_m, side="left")
