"""SUMO through libsumo: one simulation per process, reused across episodes.

libsumo is imported in ``start()``, not at module import, so that importing
spap never needs SUMO. Our code commands both vehicles every step: speed mode
0 with ``setAcceleration`` applies the acceleration exactly (ballistic
update), lane-change mode 0 with ``changeLane`` executes the commanded changes,
and SUMO integrates, moves route-3 vehicles onto the ramp edge and reports
collisions (``--collision.action warn`` keeps both vehicles in the network).
"""

from __future__ import annotations

import contextlib
import io
import warnings
from collections.abc import Sequence
from typing import Any

from spap.config.schema import ScenarioConfig
from spap.errors import SimulationError
from spap.network import NET_FILE, ROUTE_EDGES
from spap.scenario.lanes import EGO_LANE, S_START_LANE, paper_lane, sumo_lane_index
from spap.scenario.spec import EpisodeSpec
from spap.sim.base import Simulator, VehicleCommand

VEHICLE_TYPE = "car"
_MAX_SPEED_MPS = 60.0  # SUMO's own cap, above anything we command
_ACCEL_LIMIT_MPS2 = 50.0  # vType limits far above the commanded ones: never binding


def import_libsumo() -> Any:
    """Import libsumo without its pyarrow-version notice (harmless: it bundles its own arrow).

    The notice is a ``print`` at import time, so stdout is captured while importing.
    """
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        import libsumo

    return libsumo


def sumo_number(value: float) -> str:
    """A float as SUMO parses it: exact round-trip ``repr``, with subnormal noise (< 1e-12) as 0."""
    return repr(0.0 if abs(value) < 1e-12 else float(value))


class PaperLanes(dict[str, int]):
    """SUMO lane id ("<edge>_<index>") -> paper lane, each id worked out once, when first seen."""

    def __missing__(self, lane_id: str) -> int:
        edge, index = lane_id.rsplit("_", 1)
        lane = self[lane_id] = paper_lane(edge, int(index))
        return lane


class SumoSimulator(Simulator):
    """The scenario in SUMO. ``close()`` is safe to call twice."""

    def __init__(self, scenario: ScenarioConfig, seed: int = 0) -> None:
        super().__init__(scenario)
        self._seed = seed
        self._sumo: Any = None
        # E's, S's and vehicles 2..K's SUMO ids (none between episodes)
        self._ids: tuple[str, ...] = ()
        self._count = 0

    def start(self) -> None:
        if self._sumo is not None:
            return
        sumo = import_libsumo()
        # stderr noise from SUMO is silenced; its errors still raise.
        args = [
            "sumo",
            "-n",
            str(NET_FILE),
            "--step-length",
            str(self.scenario.step_s),
            "--step-method.ballistic",
            "true",
            "--collision.action",
            "warn",
            "--collision.mingap-factor",
            "0",
            "--insertion-checks",
            "none",
            "--no-step-log",
            "true",
            "--no-warnings",
            "true",
            "--seed",
            str(self._seed),
            "--default.action-step-length",
            str(self.scenario.step_s),
        ]
        try:
            sumo.start(args)
        except Exception as exc:  # libsumo errors do not pickle
            raise SimulationError(f"SUMO failed to start: {exc}") from None
        vt = sumo.vehicletype
        vt.copy("DEFAULT_VEHTYPE", VEHICLE_TYPE)
        vt.setLength(VEHICLE_TYPE, self.scenario.vehicle_length_m)
        vt.setMinGap(VEHICLE_TYPE, 0.0)
        vt.setMaxSpeed(VEHICLE_TYPE, _MAX_SPEED_MPS)
        vt.setAccel(VEHICLE_TYPE, _ACCEL_LIMIT_MPS2)
        vt.setDecel(VEHICLE_TYPE, _ACCEL_LIMIT_MPS2)
        vt.setEmergencyDecel(VEHICLE_TYPE, _ACCEL_LIMIT_MPS2)
        vt.setImperfection(VEHICLE_TYPE, 0.0)
        for route, edges in ROUTE_EDGES.items():
            sumo.route.add(f"route{route}", list(edges))
        self._sumo = sumo
        # The functions every step calls, looked up once: libsumo's compiled entry points, which its Python
        # wrappers (``vehicle.setAcceleration`` and the rest) call with the same arguments; its
        # ``simulationStep`` is ``simulation_step`` and then traci's step listeners, of which spap registers none.
        compiled = sumo._libsumo
        self._set_accel = compiled.vehicle_setAcceleration
        self._change_lane = compiled.vehicle_changeLane
        self._get_distance = compiled.vehicle_getDistance
        self._get_speed = compiled.vehicle_getSpeed
        self._get_lane_id = compiled.vehicle_getLaneID
        self._simulation_step = compiled.simulation_step
        self._get_collisions = compiled.simulation_getCollisions
        self._paper_lanes = PaperLanes()

    def _add_vehicles(self, spec: EpisodeSpec, ids: tuple[str, ...]) -> None:
        """Add E and every surrounding vehicle of ``spec`` under ``ids`` (E first; departing at the next step),
        all with speed and lane-change modes off."""
        vehicle = self._sumo.vehicle
        vehicle.add(
            ids[0],
            "route1",
            typeID=VEHICLE_TYPE,
            depart="now",
            departLane=str(sumo_lane_index(EGO_LANE)),
            departPos=sumo_number(spec.ego_d0_m),
            departSpeed=sumo_number(spec.ego_v0_mps),
        )
        for name, surrounding in zip(ids[1:], spec.vehicles):
            vehicle.add(
                name,
                f"route{surrounding.route}",
                typeID=VEHICLE_TYPE,
                depart="now",
                departLane=str(sumo_lane_index(S_START_LANE)),
                departPos=sumo_number(surrounding.d0_m),
                departSpeed=sumo_number(surrounding.v0_mps),
            )
        for name in ids:
            vehicle.setSpeedMode(name, 0)
            vehicle.setLaneChangeMode(name, 0)

    def _new_ids(self, spec: EpisodeSpec) -> tuple[str, ...]:
        """Fresh SUMO ids of E and the surrounding vehicles of ``spec`` (E first; S is ``s.<n>``)."""
        self._count += 1
        n = self._count
        return (f"ego.{n}", f"s.{n}", *(f"s{j}.{n}" for j in range(2, len(spec.vehicles) + 1)))

    def _place(self, spec: EpisodeSpec) -> None:
        sumo = self._sumo
        try:
            self._remove_vehicles()
            ids = self._new_ids(spec)
            self._add_vehicles(spec, ids)
            self._ids = ids
            self._collisions_seen: set[tuple] = set()
            self._depart_m = (spec.ego_d0_m, *(v.d0_m for v in spec.vehicles))
            sumo.simulationStep()  # inserts every vehicle at its exact position; nobody moves
            present = set(sumo.vehicle.getIDList())
        except SimulationError:
            raise
        except Exception as exc:
            raise SimulationError(f"SUMO failed to insert episode {spec.episode}: {exc}") from None
        if not set(ids) <= present:
            raise SimulationError(
                f"SUMO did not insert every vehicle of episode {spec.episode} (got {sorted(present)})"
            )

    def bare_episode(self, spec: EpisodeSpec) -> int:
        """What any episode of ``spec`` makes SUMO do, and none of spap's own work: add E and the surrounding
        vehicles (modes off), then each control step a ``setAcceleration`` (zero) per vehicle,
        ``simulationStep``, one getter each of every vehicle's distance, speed, road and lane index, and
        ``getCollisions``, and remove them. The bench's yardstick for the cost of our code around SUMO
        (``_read`` asks for the lane id instead of road and index: one getter fewer). Returns the steps
        run."""
        self.start()
        sumo, vehicle, step_s = self._sumo, self._sumo.vehicle, self.scenario.step_s
        self._remove_vehicles()
        ids = self._new_ids(spec)
        try:
            self._add_vehicles(spec, ids)
            sumo.simulationStep()
            for _ in range(self.scenario.n_steps):
                for name in ids:
                    vehicle.setAcceleration(name, 0.0, step_s)
                sumo.simulationStep()
                for name in ids:
                    vehicle.getDistance(name)
                    vehicle.getSpeed(name)
                    vehicle.getRoadID(name)
                    vehicle.getLaneIndex(name)
                sumo.simulation.getCollisions()
            for name in ids:
                vehicle.remove(name)
        except Exception as exc:
            raise SimulationError(f"SUMO failed in a bare episode {spec.episode}: {exc}") from None
        return self.scenario.n_steps

    def _advance(
        self,
        ego_accel_mps2: float,
        s_accel_mps2: float,
        s_lane_cmd: int | None,
        others: Sequence[VehicleCommand],
    ) -> None:
        ids, step_s, set_accel = self._ids, self.scenario.step_s, self._set_accel
        try:
            set_accel(ids[0], ego_accel_mps2, step_s)
            set_accel(ids[1], s_accel_mps2, step_s)
            if s_lane_cmd is not None:
                self._change_lane(ids[1], sumo_lane_index(s_lane_cmd), step_s)
            if others:
                for name, (accel, lane_cmd) in zip(ids[2:], others):
                    set_accel(name, accel, step_s)
                    if lane_cmd is not None:
                        self._change_lane(name, sumo_lane_index(lane_cmd), step_s)
            self._simulation_step(0.0)  # 0: one step
        except Exception as exc:
            raise SimulationError(f"SUMO step {self._step} failed: {exc}") from None

    def _read(self) -> tuple[float, float, int, float, float, int, bool]:
        ego, surrounding = self._ids[0], self._ids[1]
        distance, speed, lane_id = self._get_distance, self._get_speed, self._get_lane_id
        try:
            ego_d = self._depart_m[0] + distance(ego)
            s_d = self._depart_m[1] + distance(surrounding)
            ego_lane = self._paper_lanes[lane_id(ego)]
            s_lane = self._paper_lanes[lane_id(surrounding)]
            collisions = self._get_collisions()
            collision = bool(collisions) and self._new_collision(ego, collisions)
            return ego_d, speed(ego), ego_lane, s_d, speed(surrounding), s_lane, collision
        except Exception as exc:
            raise SimulationError(f"SUMO state read failed at step {self._step}: {exc}") from None

    def _read_others(self) -> tuple[tuple[float, float, int], ...]:
        distance, speed, lane_id = self._get_distance, self._get_speed, self._get_lane_id
        try:
            return tuple(
                (depart + distance(name), speed(name), self._paper_lanes[lane_id(name)])
                for name, depart in zip(self._ids[2:], self._depart_m[2:])
            )
        except Exception as exc:
            raise SimulationError(f"SUMO state read failed at step {self._step}: {exc}") from None

    def _new_collision(self, ego: str, collisions: Sequence[Any]) -> bool:
        """Whether ``collisions`` (SUMO's of this step) hold one of the ego with a surrounding vehicle that
        SUMO had not reported before.

        SUMO (1.28, ``collision.action warn``) may list a past collision again on later steps with the
        same position and speeds; such a repeat is not a new collision.
        """
        found = False
        for c in collisions:
            if ego not in (c.collider, c.victim):
                continue
            key = (c.collider, c.victim, c.type, c.lane, c.pos, c.colliderSpeed, c.victimSpeed)
            if key not in self._collisions_seen:
                self._collisions_seen.add(key)
                found = True
        return found

    def _remove_vehicles(self) -> None:
        if not self._ids:
            return
        present = set(self._sumo.vehicle.getIDList())
        for vehicle in self._ids:
            if vehicle in present:
                self._sumo.vehicle.remove(vehicle)
        self._ids = ()

    def close(self) -> None:
        if self._sumo is None:
            return
        try:
            self._sumo.close()
        finally:
            self._sumo = None
            self._ids = ()
