"""Adapt's arithmetic with numpy, as it was before it was compiled (``spap.prediction.adapt.adapt_numbers``): the
reference the compiled one must reproduce bit for bit."""

from __future__ import annotations

import numpy as np

from spap.prediction.adapt import PredictionTracker
from spap.scenario.lanes import EGO_LANE, MIDDLE_LANE, RAMP_LANE, S_START_LANE
from spap.scenario.state import State


def reference_adapt(tracker: PredictionTracker, state: State, x_prev: float):  # type: ignore[no-untyped-def]
    """(probs, feasible, entry_low, entry_high, consistent) of ``tracker`` adapting to ``state``."""
    p = tracker.prediction
    gap, lc0 = p.gap, p.lc0_m
    consistent = np.ones(3, dtype=bool)
    likelihood = np.ones(3)
    entry = (np.nan, np.nan)
    lane = state.s_lane
    if lane == S_START_LANE:
        first_low = max(lc0 + gap.low_m, x_prev)
        if x_prev >= lc0 + gap.high_m:
            consistent[:] = False
        entry = (first_low + gap.low_m, lc0 + 2 * gap.high_m)
    elif lane == MIDDLE_LANE:
        low, high = tracker._first_change_interval()
        if low > high:
            consistent[:] = False
        second = tracker._second_gap(low, high)
        nodes = low + (np.arange(5) + 0.5) / 5 * (high - low)
        no_second_yet = float(np.mean(second.survival(x_prev - nodes)))
        last_second = high + second.high_m
        consistent[1:] = x_prev < last_second
        likelihood[1:] = no_second_yet
        entry = (max(low + second.low_m, x_prev), last_second)
    elif lane == EGO_LANE:
        consistent[0] = False
        consistent[2] = state.s_d < p.diverge_m
    elif lane == RAMP_LANE:
        consistent[:2] = False
    feasible = consistent & (p.probs > 0)
    is_consistent = bool(feasible.any())
    if not is_consistent:
        feasible = np.array([False, True, False])
        entry = (-np.inf, np.inf) if lane != EGO_LANE else entry
    weights = p.probs * likelihood * feasible
    probs = weights / weights.sum() if weights.sum() > 0 else feasible / feasible.sum()
    return probs, feasible, entry[0], entry[1], is_consistent
