"""A pure-Python simulator with SUMO's ballistic update: fast unit tests, and a cross-check of SUMO."""

from __future__ import annotations

from spap.network import diverge_position_m
from spap.scenario.lanes import EGO_LANE, RAMP_LANE, RAMP_ROUTE, S_START_LANE
from spap.scenario.spec import EpisodeSpec
from spap.sim.base import Simulator
from spap.sim.dynamics import ballistic_step


class KinematicSimulator(Simulator):
    """Same integration, lane changes and ramp exit as the SUMO network, without SUMO."""

    def start(self) -> None:
        self._diverge_m = diverge_position_m()

    def _place(self, spec: EpisodeSpec) -> None:
        self._route = spec.route
        self._ego = [spec.ego_d0_m, spec.ego_v0_mps]
        self._s = [spec.s_d0_m, spec.s_v0_mps]
        self._s_lane = S_START_LANE

    def _advance(self, ego_accel_mps2: float, s_accel_mps2: float, s_lane_cmd: int | None) -> None:
        dt = self.scenario.step_s
        self._ego = list(ballistic_step(self._ego[0], self._ego[1], ego_accel_mps2, dt))
        self._s = list(ballistic_step(self._s[0], self._s[1], s_accel_mps2, dt))
        if s_lane_cmd is not None:
            self._s_lane = s_lane_cmd
        if self._route == RAMP_ROUTE and self._s_lane == EGO_LANE and self._s[0] >= self._diverge_m:
            self._s_lane = RAMP_LANE

    def _read(self) -> tuple[float, float, int, float, float, int, bool]:
        overlap = abs(self._ego[0] - self._s[0]) < self.scenario.vehicle_length_m
        collision = overlap and self._s_lane == EGO_LANE
        return self._ego[0], self._ego[1], EGO_LANE, self._s[0], self._s[1], self._s_lane, collision

    def close(self) -> None:
        pass
