"""The surrounding vehicle S: speed keeping towards v_d and its route's lane changes.

Longitudinal (paper: "maintain v_d under an acceleration function phi(w)"):
``a_S = clip(k (v_d - v_S), a_S_min, a_S_max)``, our choice of phi, with the episode's k and a_S_max
(fixed, or drawn from a box with ``scenario=uncertain_speed``).
Lateral: S indicates right from d_lc^0; when its position has reached d_lc^1
(and, on routes 2 and 3, d_lc^2) it is commanded one lane to the right; the
change shows in the next state. Route 3 then leaves by the ramp edge, which
SUMO does on its own at the diverge point.
With ``stress.s_brake_mps2`` > 0, S brakes that hard for ``s_brake_duration_s`` once per episode, from a step
drawn from the episode's brake stream (outside its speed law: the prediction does not know it).
"""

from __future__ import annotations

from spap.config.schema import ScenarioConfig, StressConfig
from spap.scenario.lanes import HIGHWAY_LANES, ONE_CHANGE_ROUTE, S_START_LANE
from spap.scenario.spec import NO_STRESS, S_BRAKE_STREAM, EpisodeSpec, episode_rng
from spap.scenario.state import State


def s_accel_mps2(
    speed_mps: float, scenario: ScenarioConfig, gain_per_s: float, accel_max_mps2: float
) -> float:
    """[m/s^2] S's acceleration at ``speed_mps`` with gain k and maximum ``accel_max_mps2``; plain floats, so the
    planners' model is bit-identical."""
    raw = gain_per_s * (scenario.desired_speed - speed_mps)
    return min(max(raw, scenario.s_accel_min_mps2), accel_max_mps2)


def lane_changes_of_route(route: int) -> int:
    """Number of lane changes on the highway: 1 on route 1, 2 on routes 2 and 3."""
    if route not in (1, 2, 3):
        raise ValueError(f"route must be 1, 2 or 3, got {route}")
    return 1 if route == ONE_CHANGE_ROUTE else 2


class SurroundingDriver:
    """S's commands for one episode: acceleration and lane-change requests."""

    def __init__(
        self, spec: EpisodeSpec, scenario: ScenarioConfig, stress: StressConfig = NO_STRESS
    ) -> None:
        self._scenario = scenario
        self._gain_per_s, self._accel_max_mps2 = spec.s_speed_gain_per_s, spec.s_accel_max_mps2
        points = spec.lane_change_points_m
        self._targets_m = points[: lane_changes_of_route(spec.route)]
        self.brake_steps = brake_window(spec, scenario, stress)  # [first, stop) steps; (0, 0): none
        self._brake_mps2 = -stress.s_brake_mps2

    @property
    def brakes(self) -> bool:
        """Whether S brakes against its speed law in this episode."""
        return self.brake_steps[0] < self.brake_steps[1]

    def target_lane(self, s_d_m: float) -> int:
        """Paper lane S wants to be in once it has reached ``s_d_m``."""
        passed = sum(1 for point in self._targets_m if s_d_m >= point)
        return S_START_LANE + passed

    def act(self, state: State) -> tuple[float, int | None]:
        """(acceleration [m/s^2], lane to change to or None) for this step."""
        first, stop = self.brake_steps
        accel = (
            self._brake_mps2
            if first <= state.step < stop
            else s_accel_mps2(state.s_v, self._scenario, self._gain_per_s, self._accel_max_mps2)
        )
        wanted = self.target_lane(state.s_d)
        if state.s_lane < wanted < HIGHWAY_LANES:
            return accel, state.s_lane + 1
        return accel, None


def brake_window(
    spec: EpisodeSpec, scenario: ScenarioConfig, stress: StressConfig
) -> tuple[int, int]:
    """[first, stop) control steps in which S brakes at ``stress.s_brake_mps2``: a start drawn uniformly from
    those that let the whole brake fit in the episode; (0, 0) when S does not brake."""
    if stress.s_brake_mps2 <= 0:
        return 0, 0
    steps = round(stress.s_brake_duration_s / scenario.step_s)
    rng = episode_rng(spec.seed, spec.episode, S_BRAKE_STREAM)
    first = int(rng.integers(0, scenario.n_steps - steps + 1))
    return first, first + steps


def indicating_right(spec: EpisodeSpec, s_d_m: float, s_lane: int) -> bool:
    """S signals a right turn from d_lc^0 for as long as it is on the highway.

    Our choice: the indicator says "right" but not how many lanes, so it does
    not reveal the route (only IDM2 reads it).
    """
    return s_d_m >= spec.lc0_m and s_lane < HIGHWAY_LANES
