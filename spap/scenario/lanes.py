"""Lanes and routes, and the one place where paper lane ids meet SUMO lane indices.

The paper numbers lanes 0..3 from the **leftmost**: 0-2 are highway lanes and
3 is the off-ramp. SUMO numbers the lanes of an edge from the **rightmost**
(index 0). The ramp is its own one-lane edge.
"""

from __future__ import annotations

HIGHWAY_LANES = 3  # paper lanes 0, 1, 2
RAMP_LANE = 3  # paper id of the off-ramp
EGO_LANE = 2  # our reading: the ego drives in the rightmost highway lane (docs/scenario.md)
S_START_LANE = 0  # our reading: S starts in the leftmost lane
MIDDLE_LANE = 1  # between S's start and the ego's lane: where route 1 ends
ONE_CHANGE_ROUTE = 1  # route 1: one lane change (paper Sec. II)
RAMP_ROUTE = 3  # route 3: two lane changes, then the off-ramp
RAMP_EDGE = "ramp"


def paper_lane(road_id: str, sumo_lane_index: int) -> int:
    """Paper lane id of a vehicle on ``road_id`` at SUMO index ``sumo_lane_index``."""
    if road_id == RAMP_EDGE:
        return RAMP_LANE
    if not 0 <= sumo_lane_index < HIGHWAY_LANES:
        raise ValueError(f"SUMO lane index {sumo_lane_index} is not a highway lane of {road_id!r}")
    return HIGHWAY_LANES - 1 - sumo_lane_index


def sumo_lane_index(lane: int) -> int:
    """SUMO lane index on a highway edge of paper lane ``lane`` (0..2)."""
    if not 0 <= lane < HIGHWAY_LANES:
        raise ValueError(f"paper lane {lane} is not a highway lane (0..{HIGHWAY_LANES - 1})")
    return HIGHWAY_LANES - 1 - lane
