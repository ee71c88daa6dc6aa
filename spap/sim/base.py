"""The small interface every simulator implements; planners never see it."""

from __future__ import annotations

from abc import ABC, abstractmethod

from spap.config.schema import ScenarioConfig
from spap.scenario.lanes import EGO_LANE, S_START_LANE
from spap.scenario.spec import EpisodeSpec
from spap.scenario.state import State
from spap.scenario.surrounding import indicating_right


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
        """Put E in lane 2 and S in lane 0 at their start positions and speeds."""

    @abstractmethod
    def _advance(self, ego_accel_mps2: float, s_accel_mps2: float, s_lane_cmd: int | None) -> None:
        """Apply the commands for one step and integrate."""

    @abstractmethod
    def _read(self) -> tuple[float, float, int, float, float, int, bool]:
        """(ego_d, ego_v, ego_lane, s_d, s_v, s_lane, collision) of the current step."""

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
        if state.ego_lane != EGO_LANE or state.s_lane != S_START_LANE:
            raise RuntimeError(
                f"vehicles inserted in lanes {state.ego_lane}, {state.s_lane}, "
                f"expected {EGO_LANE}, {S_START_LANE}"
            )
        return state

    def step(self, ego_accel_mps2: float, s_accel_mps2: float, s_lane_cmd: int | None) -> State:
        """Advance one step with E's and S's commands (accelerations already speed-bounded)."""
        self._advance(ego_accel_mps2, s_accel_mps2, s_lane_cmd)
        self._step += 1
        return self._snapshot()

    def _snapshot(self) -> State:
        assert self._spec is not None, "reset() before step()"
        ego_d, ego_v, ego_lane, s_d, s_v, s_lane, collision = self._read()
        return State(
            step=self._step,
            ego_d=ego_d,
            ego_v=ego_v,
            ego_lane=ego_lane,
            s_d=s_d,
            s_v=s_v,
            s_lane=s_lane,
            s_indicating_right=indicating_right(self._spec, s_d, s_lane),
            collision=collision,
        )

    def __enter__(self) -> Simulator:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
