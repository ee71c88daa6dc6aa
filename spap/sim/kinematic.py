"""A pure-Python simulator with SUMO's ballistic update: fast unit tests, and a cross-check of SUMO."""

from __future__ import annotations

from collections.abc import Sequence

from spap.network import diverge_position_m
from spap.scenario.lanes import EGO_LANE, S_START_LANE
from spap.scenario.spec import EpisodeSpec
from spap.scenario.vehicle import lane_after_step
from spap.sim.base import Simulator, VehicleCommand
from spap.sim.dynamics import ballistic_step


class KinematicSimulator(Simulator):
    """Same integration, lane changes and ramp exit as the SUMO network, without SUMO."""

    def start(self) -> None:
        self._diverge_m = diverge_position_m()

    def _place(self, spec: EpisodeSpec) -> None:
        self._ego = (spec.ego_d0_m, spec.ego_v0_mps)
        self._routes = [vehicle.route for vehicle in spec.vehicles]
        # (d, v) and lane of every surrounding vehicle, S first
        self._motion = [(v.d0_m, v.v0_mps) for v in spec.vehicles]
        self._lanes = [S_START_LANE] * len(spec.vehicles)

    def _advance(
        self,
        ego_accel_mps2: float,
        s_accel_mps2: float,
        s_lane_cmd: int | None,
        others: Sequence[VehicleCommand],
    ) -> None:
        dt = self.scenario.step_s
        self._ego = ballistic_step(self._ego[0], self._ego[1], ego_accel_mps2, dt)
        commands = [(s_accel_mps2, s_lane_cmd), *others]
        for j, (route, (accel, lane_cmd)) in enumerate(zip(self._routes, commands)):
            d, v = ballistic_step(*self._motion[j], accel, dt)
            self._motion[j] = (d, v)
            lane = self._lanes[j] if lane_cmd is None else lane_cmd
            self._lanes[j] = lane_after_step(route, lane, d, self._diverge_m)

    def _read(self) -> tuple[float, float, int, float, float, int, bool]:
        ego_d = self._ego[0]
        collision = any(
            lane == EGO_LANE and abs(ego_d - d) < self.scenario.vehicle_length_m
            for (d, _), lane in zip(self._motion, self._lanes)
        )
        (s_d, s_v), s_lane = self._motion[0], self._lanes[0]
        return ego_d, self._ego[1], EGO_LANE, s_d, s_v, s_lane, collision

    def _read_others(self) -> tuple[tuple[float, float, int], ...]:
        return tuple((d, v, lane) for (d, v), lane in zip(self._motion[1:], self._lanes[1:]))

    def close(self) -> None:
        pass
