"""Trajectories over a planning horizon, shared by SPAP and MPC.

Horizon steps are tau = 0..H (tau = 0 is now). The ego applies action ``a`` at
tau = 0 and then a constant follow-up acceleration ``f`` (speed kept in
[0, v_max] as the simulator does); S follows its known speed keeping. S is in
the ego's lane at tau iff it was commanded there at tau - 1, i.e. iff
d_S(tau - 1) >= d_lc^2, and route 3 leaves at the first tau with
d_S(tau) >= diverge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spap.config.schema import ScenarioConfig
from spap.errors import ConfigError
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.surrounding import s_accel_mps2
from spap.sim.dynamics import ballistic_step, bounded_accel


def action_grid(a_min: float, a_max: float, step: float) -> np.ndarray:
    """(A,) accelerations a_min, a_min + step, ..., a_max [m/s^2] (paper Alg. 1, lines 5-6 and 20)."""
    count = int(round((a_max - a_min) / step)) + 1
    grid = a_min + step * np.arange(count)
    if not np.isclose(grid[-1], a_max):
        raise ConfigError("planner.accel_step_mps2", step, f"a step that divides [a_min, a_max] = [{a_min}, {a_max}]")
    grid[-1] = a_max
    return grid


def s_trajectory(s_d_m: float, s_v_mps: float, scenario: ScenarioConfig, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(H+1,) positions [m] and speeds [m/s] of S under its speed keeping, tau = 0..H."""
    d, v = [float(s_d_m)], [float(s_v_mps)]
    dt = scenario.step_s
    for _ in range(steps):
        accel = bounded_accel(v[-1], s_accel_mps2(v[-1], scenario), dt)
        nd, nv = ballistic_step(d[-1], v[-1], accel, dt)
        d.append(nd)
        v.append(nv)
    return np.array(d), np.array(v)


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
    """Ego trajectories for every (action, follow-up) pair from any speed; the grids are built once.

    Positions use sum_{j<=tau} (v_{j-1} + v_j) dt / 2 = dt (V(tau) - v_tau / 2 + v_0 / 2) with V the
    running sum of speeds, in closed form: the ramp's arithmetic series up to the step where it
    reaches its bound, the bound afterwards.
    """

    def __init__(self, actions: np.ndarray, followups: np.ndarray, scenario: ScenarioConfig, steps: int) -> None:
        self.actions, self.followups, self.steps = actions, followups, steps
        self.dt, self.v_max = scenario.step_s, scenario.speed_limit_mps
        f = followups[None, None, :]  # (1, 1, F)
        self._tau = np.arange(1, steps + 1, dtype=float)[:, None, None]  # (H, 1, 1)
        self._ramp = f * self.dt * (self._tau - 1.0)  # (H, 1, F) speed gained since tau = 1
        self._bound = np.where(f > 0, self.v_max, 0.0)  # (1, 1, F) the speed a follow-up ends at
        self._half_f_dt = 0.5 * f * self.dt  # (1, 1, F)
        self._holds = f == 0  # (1, 1, F) follow-ups that never reach a bound
        self._divisor = np.where(self._holds, 1.0, f * self.dt)  # (1, 1, F) speed change per step

    def __call__(self, v0_mps: float) -> EgoRollouts:
        dt, steps = self.dt, float(self.steps)
        v1 = np.minimum(np.maximum(v0_mps + self.actions * dt, 0.0), self.v_max)[None, :, None]  # (1, A, 1)
        speeds = np.minimum(np.maximum(v1 + self._ramp, 0.0), self.v_max)  # (H, A, F)
        ramp_steps = np.where(self._holds, steps, np.ceil((self._bound - v1) / self._divisor))  # (1, A, F)
        on_ramp = np.minimum(self._tau, np.minimum(np.maximum(ramp_steps, 0.0), steps))  # (H, A, F)
        summed = on_ramp * (v1 + self._half_f_dt * (on_ramp - 1.0)) + (self._tau - on_ramp) * self._bound
        positions = dt * (summed - 0.5 * speeds + 0.5 * v0_mps)
        return EgoRollouts(self.actions, self.followups, positions, speeds, summed[-1])


def ego_rollouts(v0_mps: float, actions: np.ndarray, followups: np.ndarray, scenario: ScenarioConfig,
                 steps: int) -> EgoRollouts:
    """One-off ``EgoRolloutModel(actions, followups, scenario, steps)(v0_mps)``."""
    return EgoRolloutModel(actions, followups, scenario, steps)(v0_mps)


def plan_path(d0_m: float, v0_mps: float, accels_mps2: np.ndarray, step_s: float) -> np.ndarray:
    """(H,) positions [m] at tau = 1..H of a plan of step accelerations (ballistic update)."""
    speeds = v0_mps + step_s * np.cumsum(accels_mps2)
    previous = np.concatenate([[v0_mps], speeds[:-1]])
    return d0_m + np.cumsum(0.5 * (previous + speeds) * step_s)


def entry_steps(s_positions_m: np.ndarray, entry_points_m: np.ndarray) -> np.ndarray:
    """First horizon step tau >= 1 with S in the ego's lane for each entry point d_lc^2 (H+1 = beyond)."""
    return 1 + np.searchsorted(s_positions_m, entry_points_m, side="left")


def exit_step(s_positions_m: np.ndarray, diverge_m: float) -> int:
    """First tau at which a route-3 S is on the ramp (H+1 = beyond the horizon)."""
    steps = len(s_positions_m) - 1
    return int(min(np.searchsorted(s_positions_m, diverge_m, side="left"), steps + 1))


@dataclass(frozen=True)
class ConflictWindow:
    """Horizon steps [start, stop) where S may be in the ego's lane, of a horizon of ``steps``.

    ``stop = steps + 1`` means the conflict may go on past the horizon: such a window is never
    empty, even when it starts past the horizon too.
    """

    start: int
    stop: int
    steps: int

    @classmethod
    def none(cls, steps: int) -> "ConflictWindow":
        """No feasible route can put S in the ego's lane."""
        return cls(0, 0, steps)

    @property
    def beyond_horizon(self) -> bool:
        return self.stop > self.steps

    @property
    def empty(self) -> bool:
        return self.start >= self.stop and not self.beyond_horizon

    def horizon_steps(self) -> tuple[int, int]:
        """(first, last), 1-based and inclusive: the window's steps inside the horizon. A window that
        starts past the horizon is judged at the horizon's last step."""
        return min(self.start, self.steps), self.steps if self.beyond_horizon else self.stop - 1


def union_window(adapted: AdaptedPrediction, s_positions_m: np.ndarray, diverge_m: float) -> ConflictWindow:
    """The union over every feasible route and parameter of S's steps in the ego's lane (Traj, Alg. 2)."""
    steps = len(s_positions_m) - 1
    routes = adapted.conflict_routes
    if not routes.any():
        return ConflictWindow.none(steps)
    start = 1 if adapted.in_ego_lane else int(min(entry_steps(s_positions_m, np.array([adapted.entry_low_m]))[0], steps + 1))
    stop = steps + 1 if routes[1] else exit_step(s_positions_m, diverge_m)
    return ConflictWindow(start, stop, steps)
