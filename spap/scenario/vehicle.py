"""One surrounding vehicle of the paper's kind: what an episode draws for it, and the laws its driver follows.

Longitudinal (paper: "maintain v_d under an acceleration function phi(w)"):
``a = clip(k (v_d - v), a_S_min, a_S_max)``, our choice of phi, with the vehicle's k and a_S_max.
Lateral: the vehicle indicates right from d_lc^0; when its position has reached d_lc^1 (and, on routes 2
and 3, d_lc^2) it is commanded one lane to the right; the change shows in the next state. Route 3 then
leaves by the ramp edge at the diverge point. The driver looks at no other car (the paper's model).
"""

from __future__ import annotations

from dataclasses import dataclass

from spap.config.schema import ScenarioConfig
from spap.scenario.lanes import (
    EGO_LANE,
    HIGHWAY_LANES,
    ONE_CHANGE_ROUTE,
    RAMP_LANE,
    RAMP_ROUTE,
    S_START_LANE,
)


@dataclass(frozen=True)
class SurroundingSpec:
    """Everything drawn for one surrounding vehicle of an episode."""

    route_probs: tuple[float, float, float]  # (p1, p2, p3) of its route
    route: int  # 1, 2 or 3
    q_a: float  # [-] its aggressiveness
    lc_gaps_m: tuple[float, float]  # [m] (d_lc^1 - d_lc^0, d_lc^2 - d_lc^1)
    lc0_m: float  # [m] d_lc^0: it indicates right from here
    d0_m: float  # [m] its start position
    v0_mps: float  # [m/s] its start speed
    speed_gain_per_s: float  # [1/s] k of its speed keeping
    accel_max_mps2: float  # [m/s^2] its a_max

    @property
    def lane_change_points_m(self) -> tuple[float, float]:
        """[m] (d_lc^1, d_lc^2); route 1 makes only the first change."""
        first = self.lc0_m + self.lc_gaps_m[0]
        return first, first + self.lc_gaps_m[1]

    @property
    def lane_change_targets_m(self) -> tuple[float, ...]:
        """[m] the change points its route makes: d_lc^1 on route 1, d_lc^1 and d_lc^2 on routes 2 and 3."""
        return self.lane_change_points_m[: lane_changes_of_route(self.route)]


def s_accel_mps2(
    speed_mps: float, scenario: ScenarioConfig, gain_per_s: float, accel_max_mps2: float
) -> float:
    """[m/s^2] the speed law at ``speed_mps`` with gain k and maximum ``accel_max_mps2``; plain floats, so the
    planners' model is bit-identical."""
    raw = gain_per_s * (scenario.desired_speed - speed_mps)
    low = scenario.s_accel_min_mps2
    accel = low if raw < low else raw  # min(max(raw, low), a_max), as bounded_accel writes it
    return accel_max_mps2 if accel > accel_max_mps2 else accel


def lane_changes_of_route(route: int) -> int:
    """Number of lane changes on the highway: 1 on route 1, 2 on routes 2 and 3."""
    if route not in (1, 2, 3):
        raise ValueError(f"route must be 1, 2 or 3, got {route}")
    return 1 if route == ONE_CHANGE_ROUTE else 2


def lane_command(targets_m: tuple[float, ...], d_m: float, lane: int) -> int | None:
    """The lane to change to at position ``d_m`` in ``lane`` (None: stay), one change per step."""
    wanted = S_START_LANE
    # a loop, not sum() over a generator: this runs every step for every vehicle
    for point in targets_m:
        if d_m >= point:
            wanted += 1
    return lane + 1 if lane < wanted < HIGHWAY_LANES else None


def lane_after_step(route: int, lane: int, d_m: float, diverge_m: float) -> int:
    """The lane after a step ending at ``d_m``: a route-3 vehicle in the ego's lane past the diverge point is
    on the ramp (SUMO's move onto the ramp edge)."""
    return RAMP_LANE if route == RAMP_ROUTE and lane == EGO_LANE and d_m >= diverge_m else lane


def indicates_right(lc0_m: float, d_m: float, lane: int) -> bool:
    """A vehicle signals a right turn from d_lc^0 for as long as it is on the highway.

    Our choice: the indicator says "right" but not how many lanes, so it does not reveal the route (only
    IDM2 reads it).
    """
    return d_m >= lc0_m and lane < HIGHWAY_LANES
