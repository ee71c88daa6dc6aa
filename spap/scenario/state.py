"""Frozen per-step snapshot of the ego and the surrounding vehicles, read once per step from the simulator."""

from __future__ import annotations

from typing import Any, NamedTuple


class VehicleState(NamedTuple):
    """One surrounding vehicle at a step: position [m], speed [m/s], paper lane, right indicator."""

    d_m: float
    v_mps: float
    lane: int
    indicating_right: bool


class State(NamedTuple):
    """System state S(t) of the paper plus what the simulator reports; immutable (a named tuple: read
    once per step, so it must be cheap to build; ``_replace`` makes a changed copy).

    Positions are front-bumper distances along the road from its start [m];
    lanes are paper ids (0..2 highway from the left, 3 the off-ramp).
    """

    step: int  # [-] steps since the episode start
    ego_d: float  # [m] d_E
    ego_v: float  # [m/s] v_E
    ego_lane: int  # [-] l_E
    s_d: float  # [m] d_S
    s_v: float  # [m/s] v_S
    s_lane: int  # [-] l_S
    s_indicating_right: bool  # S's right indicator
    collision: bool = (
        False  # SUMO reported a collision between E and a surrounding vehicle in this step
    )
    others: tuple[
        VehicleState, ...
    ] = ()  # surrounding vehicles 2..K (scenario.vehicles > 1), in order

    @property
    def gap_m(self) -> float:
        """[m] d_S - d_E (positive: S ahead)."""
        return self.s_d - self.ego_d

    @property
    def vehicles(self) -> tuple[VehicleState, ...]:
        """Every surrounding vehicle, S (vehicle 1) first."""
        return (
            VehicleState(self.s_d, self.s_v, self.s_lane, self.s_indicating_right),
            *self.others,
        )

    def with_s(self, vehicle: VehicleState) -> State:
        """This state with ``vehicle`` in S's place and no others: what reasoning about one vehicle reads
        (its Adapt, its SafetyEval)."""
        return State(  # positional: a third of ``_replace``'s cost, once per vehicle and decision
            self.step,
            self.ego_d,
            self.ego_v,
            self.ego_lane,
            vehicle.d_m,
            vehicle.v_mps,
            vehicle.lane,
            vehicle.indicating_right,
            self.collision,
        )

    def is_unsafe(self, min_gap_m: float) -> bool:
        """Paper Eq. 6 violated at this step against some surrounding vehicle (``eq6_unsafe``)."""
        if eq6_unsafe(self.ego_lane, self.ego_d, self.s_lane, self.s_d, min_gap_m):
            return True
        if not self.others:
            return False
        return any(
            eq6_unsafe(self.ego_lane, self.ego_d, o.lane, o.d_m, min_gap_m) for o in self.others
        )


def eq6_unsafe(ego_lane: Any, ego_d_m: Any, lane: Any, d_m: Any, min_gap_m: float) -> Any:
    """Paper Eq. 6 against one vehicle: in the ego's lane with |d_E - d| < d_m. On numbers a bool, on arrays
    (an episode's steps) an array of them."""
    return (lane == ego_lane) & (abs(d_m - ego_d_m) < min_gap_m)
