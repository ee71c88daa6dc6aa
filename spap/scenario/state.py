"""Frozen per-step snapshot of both vehicles, read once per step from the simulator."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class State:
    """System state S(t) of the paper plus what the simulator reports.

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
    collision: bool = False  # SUMO reported a collision between E and S in this step

    @property
    def gap_m(self) -> float:
        """[m] d_S - d_E (positive: S ahead)."""
        return self.s_d - self.ego_d

    def is_unsafe(self, min_gap_m: float) -> bool:
        """Paper Eq. 6 violated at this step: same lane and |d_E - d_S| < d_m."""
        return self.ego_lane == self.s_lane and abs(self.gap_m) < min_gap_m
