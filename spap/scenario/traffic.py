"""Traffic: where surrounding vehicles 2..K start, so that no two of them ever conflict.

The paper's driver looks at no other car, so nothing in the simulation keeps two surrounding vehicles apart.
Their motion does not depend on the ego or on each other: each vehicle's path over the episode is fixed by
its draws (``modelled_path``: its speed law, its lane changes and the ramp, as the simulator moves it). A
vehicle's start is drawn again (from its own stream) until its path keeps ``min_gap_m +
traffic_clearance_m`` from every earlier vehicle's in a shared lane at every step (``paths_conflict``);
the simulator's run then counts the steps where two are within ``min_gap_m`` (``conflict_steps``), which
the tests hold at zero.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numba import njit

from spap.config.schema import ScenarioConfig
from spap.errors import ConfigError
from spap.network import diverge_position_m
from spap.scenario.lanes import EGO_LANE, HIGHWAY_LANES, RAMP_LANE, RAMP_ROUTE, S_START_LANE
from spap.scenario.vehicle import SurroundingSpec


class VehiclePath(NamedTuple):
    """(n + 1,) positions [m] and paper lanes of one surrounding vehicle at steps 0..n."""

    d_m: np.ndarray
    lane: np.ndarray


def modelled_path(vehicle: SurroundingSpec, scenario: ScenarioConfig) -> VehiclePath:
    """The vehicle's path as its driver commands it and the simulator integrates it (no other car acts on
    it): the speed law, one lane change per step showing in the next state, the ramp past the diverge point."""
    d, lanes = vehicle_path(
        float(vehicle.d0_m),
        float(vehicle.v0_mps),
        float(vehicle.speed_gain_per_s),
        scenario.desired_speed,
        scenario.s_accel_min_mps2,
        float(vehicle.accel_max_mps2),
        scenario.step_s,
        scenario.n_steps,
        np.array(vehicle.lane_change_targets_m),
        vehicle.route == RAMP_ROUTE,
        diverge_position_m(),
    )
    return VehiclePath(d, lanes)


@njit(cache=True)
def vehicle_path(
    d0_m: float,
    v0_mps: float,
    gain_per_s: float,
    desired_mps: float,
    accel_min_mps2: float,
    accel_max_mps2: float,
    step_s: float,
    steps: int,
    targets_m: np.ndarray,
    ramp: bool,
    diverge_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(steps + 1,) positions [m] and paper lanes, step by step as the episode moves a vehicle: the speed law
    (``vehicle.s_accel_mps2``, speeds kept >= 0, SUMO's ballistic update: the arithmetic of the planners'
    ``kernels.s_path``), a lane change towards the targets passed (``vehicle.lane_command``) and the ramp
    (``vehicle.lane_after_step``, if ``ramp``)."""
    d = np.empty(steps + 1)
    lanes = np.empty(steps + 1, dtype=np.int64)
    v, lane = v0_mps, S_START_LANE
    d[0], lanes[0] = d0_m, lane
    for k in range(steps):
        accel = min(max(gain_per_s * (desired_mps - v), accel_min_mps2), accel_max_mps2)
        accel = max(accel, -v / step_s)
        wanted = S_START_LANE
        for point in targets_m:
            wanted += d[k] >= point
        if lane < wanted < HIGHWAY_LANES:
            lane += 1
        d[k + 1] = d[k] + v * step_s + 0.5 * accel * step_s * step_s
        v = v + accel * step_s
        if ramp and lane == EGO_LANE and d[k + 1] >= diverge_m:
            lane = RAMP_LANE
        lanes[k + 1] = lane
    return d, lanes


def drivable(vehicle: SurroundingSpec, scenario: ScenarioConfig) -> bool:
    """Whether the vehicle's route can be driven from its start: on route 3 it must be in lane 2 before the
    ramp (S's starts make sure of it, ``ScenarioConfig``; vehicles 2..K may start farther ahead)."""
    return vehicle.route != RAMP_ROUTE or scenario.changes_before_ramp(
        vehicle.lane_change_points_m[1]
    )


def too_close(
    d_a_m: np.ndarray, lane_a: np.ndarray, d_b_m: np.ndarray, lane_b: np.ndarray, limit_m: float
) -> np.ndarray:
    """Per step, whether two vehicles share a lane less than ``limit_m`` apart."""
    close: np.ndarray = (lane_a == lane_b) & (np.abs(d_a_m - d_b_m) < limit_m)
    return close


def conflict_steps(d_m: np.ndarray, lanes: np.ndarray, limit_m: float) -> np.ndarray:
    """(n + 1,) bool: steps where two of the vehicles (columns of the (n + 1, K) ``d_m`` and ``lanes``) share a
    lane less than ``limit_m`` apart."""
    found = np.zeros(len(d_m), dtype=bool)
    for i in range(d_m.shape[1]):
        for j in range(i + 1, d_m.shape[1]):
            found |= too_close(d_m[:, i], lanes[:, i], d_m[:, j], lanes[:, j], limit_m)
    return found


def paths_conflict(a: VehiclePath, b: VehiclePath, limit_m: float) -> bool:
    """Whether the two paths share a lane less than ``limit_m`` apart at some step."""
    return bool(too_close(a.d_m, a.lane, b.d_m, b.lane, limit_m).any())


def place_vehicle(
    number: int,
    episode: int,
    draw: Callable[[], SurroundingSpec],
    earlier: list[VehiclePath],
    scenario: ScenarioConfig,
) -> tuple[SurroundingSpec, VehiclePath]:
    """Vehicle ``number`` as the first of ``draw``'s tries (each a new start) from which its route can be driven
    and whose path keeps clear of every ``earlier`` path; a ConfigError after ``scenario.traffic_draws_max``
    tries."""
    limit_m = scenario.min_gap_m + scenario.traffic_clearance_m
    for _ in range(scenario.traffic_draws_max):
        vehicle = draw()
        if not drivable(vehicle, scenario):
            continue
        path = modelled_path(vehicle, scenario)
        if not any(paths_conflict(path, other, limit_m) for other in earlier):
            return vehicle, path
    raise ConfigError(
        "scenario.traffic_gap0_m",
        list(scenario.traffic_gap0_m),
        f"starts with room for {scenario.vehicles} vehicles: in episode {episode}, "
        f"{scenario.traffic_draws_max} starts of vehicle {number} all came within "
        f"{limit_m:g} m of an earlier one (widen the range or lower scenario.vehicles)",
    )
