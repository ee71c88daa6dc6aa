"""What an episode with several surrounding vehicles adds to its trace and its row (``scenario.vehicles`` > 1).

Vehicle 1 is S: the row's columns that describe S (route, q_a, p1..p3, lc1_m, ...) are vehicle 1's; Eq. 6 and
``min_gap_m`` are against every vehicle. The row adds:

- ``vehicles``: K;
- ``routes``: each vehicle's route, in order (e.g. "2 1 3");
- ``min_gap_vehicle``: the vehicle (1..K) that set ``min_gap_m`` (0: none was in the ego's lane);
- ``first_unsafe_vehicle``: the vehicle within d_m of the ego at the first unsafe step (0: safe);
- ``s_conflict_steps``: steps where two surrounding vehicles were within d_m of each other in one lane (the
  scenario keeps them apart, ``spap.scenario.traffic``: never more than 0).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from spap.scenario.lanes import EGO_LANE
from spap.scenario.spec import EpisodeSpec
from spap.scenario.state import State
from spap.scenario.traffic import conflict_steps

# (n + 1, K - 1) arrays of vehicles 2..K in the trace
OTHER_FIELDS = ("others_d", "others_v", "others_lane")
TRAFFIC_COLUMNS = (
    "vehicles",
    "routes",
    "min_gap_vehicle",
    "first_unsafe_vehicle",
    "s_conflict_steps",
)


def add_trace_fields(trace: dict[str, np.ndarray], spec: EpisodeSpec, steps: int) -> None:
    """Room in ``trace`` for vehicles 2..K at steps 0..``steps``."""
    for name in OTHER_FIELDS:
        trace[name] = np.zeros((steps + 1, len(spec.traffic)))


def store_others(trace: dict[str, np.ndarray], k: int, state: State) -> None:
    """Vehicles 2..K of ``state`` into row ``k`` of the trace."""
    for j, other in enumerate(state.others):
        trace["others_d"][k, j] = other.d_m
        trace["others_v"][k, j] = other.v_mps
        trace["others_lane"][k, j] = other.lane


def vehicle_columns(trace: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(n + 1, K) positions [m] and lanes of every surrounding vehicle, S first."""
    d = np.column_stack([trace["s_d"], trace["others_d"]])
    lanes = np.column_stack([trace["s_lane"], trace["others_lane"]])
    return d, lanes


def traffic_metrics(
    spec: EpisodeSpec, trace: dict[str, np.ndarray], min_gap_m: float
) -> dict[str, Any]:
    """The row's traffic columns (module docstring) and ``min_gap_m`` against every vehicle."""
    d, lanes = vehicle_columns(trace)
    gaps = np.where(lanes == EGO_LANE, np.abs(d - trace["ego_d"][:, None]), np.inf)  # (n + 1, K)
    nearest = np.unravel_index(np.argmin(gaps), gaps.shape)
    in_lane = bool(np.isfinite(gaps[nearest]))
    unsafe = trace["unsafe"].astype(bool)
    first_unsafe_vehicle = 0
    if unsafe.any():
        step = int(np.argmax(unsafe))
        first_unsafe_vehicle = int(np.argmin(gaps[step])) + 1
    return {
        "min_gap_m": float(gaps[nearest]) if in_lane else float("nan"),
        "vehicles": len(spec.vehicles),
        "routes": " ".join(str(v.route) for v in spec.vehicles),
        "min_gap_vehicle": int(nearest[1]) + 1 if in_lane else 0,
        "first_unsafe_vehicle": first_unsafe_vehicle,
        "s_conflict_steps": int(conflict_steps(d, lanes, min_gap_m).sum()),
    }
