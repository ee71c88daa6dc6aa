"""Hypothesis helpers shared by the tests of SPAP's decision: what Adapt may hand a planner."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.state import State


def adapted_prediction(
    draw,
    state: State,
    entry_low_m: float,  # type: ignore[no-untyped-def]
    entries_m: np.ndarray,
) -> AdaptedPrediction:
    """Any routes feasible (route 1 not once S is in the ego's lane), any p' over them, consistent or not."""
    feasible = np.array(draw(st.lists(st.booleans(), min_size=3, max_size=3)))
    if state.s_lane == 2:
        feasible[0] = False
    if not feasible.any():
        feasible[1] = True
    # a feasible route may have p' = 0 (a configured route_probs with a zero): SafetyEval still counts it
    shares = st.one_of(st.floats(0.01, 1), st.just(0.0))
    probs = np.array(draw(st.lists(shares, min_size=3, max_size=3))) * feasible
    if probs.sum() == 0:
        probs[np.flatnonzero(feasible)[0]] = 1.0
    return AdaptedPrediction(
        probs=probs / probs.sum(),
        feasible=feasible,
        in_ego_lane=state.s_lane == 2,
        entry_low_m=entry_low_m,
        entry_high_m=float(entries_m.max()),
        consistent=draw(st.booleans()) or state.s_lane == 2,
        first_change_m=None,
        previous_s_d_m=state.s_d - 2.5,
    )
