"""The surrounding vehicles' drivers: each its own speed law and route (``spap.scenario.vehicle``).

Vehicle 1 (S, the paper's one surrounding vehicle) may be stressed: with ``stress.s_brake_mps2`` > 0, S brakes
that hard for ``s_brake_duration_s`` once per episode, from a step drawn from the episode's brake stream
(outside its speed law: the prediction does not know it).
"""

from __future__ import annotations

from spap.config.schema import ScenarioConfig, StressConfig
from spap.scenario.spec import NO_STRESS, S_BRAKE_STREAM, EpisodeSpec, episode_rng
from spap.scenario.state import State
from spap.scenario.vehicle import SurroundingSpec, lane_command, s_accel_mps2


class VehicleDriver:
    """One surrounding vehicle's commands: acceleration and lane-change requests."""

    def __init__(self, vehicle: SurroundingSpec, scenario: ScenarioConfig) -> None:
        self._scenario = scenario
        self._gain_per_s, self._accel_max_mps2 = vehicle.speed_gain_per_s, vehicle.accel_max_mps2
        self._targets_m = vehicle.lane_change_targets_m

    def command(self, d_m: float, v_mps: float, lane: int) -> tuple[float, int | None]:
        """(acceleration [m/s^2], lane to change to or None) at position ``d_m``, speed ``v_mps`` in ``lane``."""
        accel = s_accel_mps2(v_mps, self._scenario, self._gain_per_s, self._accel_max_mps2)
        return accel, lane_command(self._targets_m, d_m, lane)


class SurroundingDriver(VehicleDriver):
    """S's (vehicle 1's) commands for one episode, with ``stress``'s braking against its speed law."""

    def __init__(
        self, spec: EpisodeSpec, scenario: ScenarioConfig, stress: StressConfig = NO_STRESS
    ) -> None:
        super().__init__(spec.vehicles[0], scenario)
        self.brake_steps = brake_window(spec, scenario, stress)  # [first, stop) steps; (0, 0): none
        self._brake_mps2 = -stress.s_brake_mps2

    @property
    def brakes(self) -> bool:
        """Whether S brakes against its speed law in this episode."""
        return self.brake_steps[0] < self.brake_steps[1]

    def act(self, state: State) -> tuple[float, int | None]:
        """(acceleration [m/s^2], lane to change to or None) for this step."""
        first, stop = self.brake_steps
        if first <= state.step < stop:
            return self._brake_mps2, lane_command(self._targets_m, state.s_d, state.s_lane)
        return self.command(state.s_d, state.s_v, state.s_lane)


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
