"""Adapt at the edges of the prediction's support: a first lane change seen in an interval that reaches
below the earliest point the prediction allows is clipped to the support."""

from __future__ import annotations

import numpy as np
import pytest

from spap.prediction.adapt import PredictionTracker
from spap.prediction.gaps import GapDistribution
from spap.prediction.model import Prediction
from spap.scenario.state import State

# lc0 = 150 m and gaps in [25, 75] m: the first change at 175 m or later
PRIOR = Prediction(
    np.array([0.5, 0.3, 0.2]), GapDistribution.from_eq8(-15.0, 50.0, 10.0, -1.0, 1.0), 150.0, 350.0
)


def _state(k: int, s_d_m: float, lane: int) -> State:
    return State(
        step=k, ego_d=100.0, ego_v=25.0, ego_lane=2, s_d=s_d_m, s_v=25.0, s_lane=lane,
        s_indicating_right=True,
    )  # fmt: skip


def test_a_first_change_seen_straddling_the_earliest_point_is_clipped_to_it() -> None:
    """S last seen in lane 0 at 172.5 and 177.5 m, then in lane 1: the change lies in (172.5, 177.5],
    and the prediction allows it from 175 m on, so the second change (25 m or more later) is at 200 m
    or later, not 197.5 m."""
    gap_low_m = PRIOR.gap.low_m
    assert PRIOR.lc0_m + gap_low_m == pytest.approx(175.0)
    tracker = PredictionTracker(PRIOR)
    history = [(162.5, 0), (167.5, 0), (172.5, 0), (177.5, 0), (182.5, 1)]
    adapted = [tracker.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)]
    seen = adapted[-1]
    assert seen.first_change_m == (172.5, 177.5)  # what was observed, unclipped
    assert seen.consistent and seen.entry_low_m == pytest.approx(175.0 + gap_low_m)
