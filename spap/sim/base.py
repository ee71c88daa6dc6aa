"""The small interface every simulator implements; planners never see it."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

from spap.config.schema import ScenarioConfig
from spap.scenario.lanes import EGO_LANE, S_START_LANE
from spap.scenario.spec import EpisodeSpec
from spap.scenario.state import State, VehicleState
from spap.scenario.vehicle import indicates_right

# a surrounding vehicle's commands for one step: acceleration [m/s^2], lane to change to or None
VehicleCommand = tuple[float, int | None]


class Simulator(ABC):
    """``start()`` once per process, ``reset(spec)`` per episode, ``step`` per control step."""

    def __init__(self, scenario: ScenarioConfig) -> None:
        self.scenario = scenario
        self._spec: EpisodeSpec | None = None
        self._step = 0

    @abstractmethod
    def start(self) -> None:
        """Start the simulator (idempotent)."""

    @abstractmethod
    def _place(self, spec: EpisodeSpec) -> None:
        """Put E in lane 2 and every surrounding vehicle in lane 0 at their start positions and speeds."""

    @abstractmethod
    def _advance(
        self,
        ego_accel_mps2: float,
        s_accel_mps2: float,
        s_lane_cmd: int | None,
        others: Sequence[VehicleCommand],
    ) -> None:
        """Apply the commands of E, S and vehicles 2..K (``others``) for one step and integrate."""

    @abstractmethod
    def _read(self) -> tuple[float, float, int, float, float, int, bool]:
        """(ego_d, ego_v, ego_lane, s_d, s_v, s_lane, collision of E with any vehicle) of the current step."""

    @abstractmethod
    def _read_others(self) -> tuple[tuple[float, float, int], ...]:
        """(d, v, lane) of vehicles 2..K at the current step (empty with one surrounding vehicle)."""

    @abstractmethod
    def close(self) -> None:
        """Release the simulator; safe to call twice."""

    def reset(self, spec: EpisodeSpec) -> State:
        """Begin episode ``spec``; return its initial state."""
        self.start()
        self._spec = spec
        self._step = 0
        self._place(spec)
        state = self._snapshot()
        lanes = [v.lane for v in state.vehicles]
        if state.ego_lane != EGO_LANE or any(lane != S_START_LANE for lane in lanes):
            raise RuntimeError(
                f"vehicles inserted in lanes {state.ego_lane}, {lanes}, "
                f"expected {EGO_LANE}, {S_START_LANE} for every surrounding vehicle"
            )
        return state

    def step(
        self,
        ego_accel_mps2: float,
        s_accel_mps2: float,
        s_lane_cmd: int | None,
        others: Sequence[VehicleCommand] = (),
    ) -> State:
        """Advance one step with E's, S's and vehicles 2..K's commands (accelerations already speed-bounded)."""
        self._advance(ego_accel_mps2, s_accel_mps2, s_lane_cmd, others)
        self._step += 1
        return self._snapshot()

    def _snapshot(self) -> State:
        spec = self._spec
        assert spec is not None, "reset() before step()"
        ego_d, ego_v, ego_lane, s_d, s_v, s_lane, collision = self._read()
        others: tuple[VehicleState, ...] = ()
        if spec.traffic:
            others = tuple(
                VehicleState(d, v, lane, indicates_right(vehicle.lc0_m, d, lane))
                for vehicle, (d, v, lane) in zip(spec.traffic, self._read_others())
            )
        return State(  # positional: a named tuple builds faster so, once per step
            self._step,
            ego_d,
            ego_v,
            ego_lane,
            s_d,
            s_v,
            s_lane,
            indicates_right(spec.lc0_m, s_d, s_lane),
            collision,
            others,
        )

    def __enter__(self) -> Simulator:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
