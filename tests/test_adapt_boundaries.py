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


def test_no_first_change_is_seen_while_s_stays_in_lane_0() -> None:
    """The first change is recorded when S's lane goes from 0 to 1, and only then."""
    tracker = PredictionTracker(PRIOR)
    in_lane_0 = [tracker.update(_state(k, 150.0 + 5.0 * k, 0)) for k in range(5)]
    assert all(a.first_change_m is None for a in in_lane_0)
    moved = tracker.update(_state(5, 177.5, 1))
    assert moved.first_change_m == (165.0, 170.0)


def test_s_still_in_lane_0_after_passing_the_latest_first_change_point_is_inconsistent() -> None:
    """A change is commanded once d_S >= d_lc^1 and shows in the next state, so S seen in lane 0 one step
    after it was exactly at the latest point the prediction allows (lc0 + the gap's upper bound) should
    have changed: no route explains it. Just short of that point, it still may."""
    latest_m = PRIOR.lc0_m + PRIOR.gap.high_m
    for before_m, consistent in ((latest_m, False), (np.nextafter(latest_m, 0.0), True)):
        tracker = PredictionTracker(PRIOR)
        tracker.update(_state(0, before_m, 0))
        assert tracker.update(_state(1, before_m + 2.5, 0)).consistent is consistent


def test_route_1_explains_a_first_change_touching_the_support_not_one_past_it() -> None:
    """In lane 1, a first change seen in (170, 175] meets the support [175, 225] in its one point 175 m: route 1
    still explains it. One seen in (230, 235], wholly past 225 m, cannot be route 1's first change."""
    touching = PredictionTracker(PRIOR)
    history = [(165.0, 0), (170.0, 0), (175.0, 0), (180.0, 1)]
    last = [touching.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)][-1]
    assert last.first_change_m == (170.0, 175.0) and bool(last.feasible[0])
    past = PredictionTracker(PRIOR)
    history = [(225.0, 0), (230.0, 0), (235.0, 0), (240.0, 1)]
    last = [past.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)][-1]
    assert last.first_change_m == (230.0, 235.0) and not bool(last.feasible[0])


def test_the_second_gap_is_the_one_of_the_interval_asked_for() -> None:
    """With the gaps sharing q_a, the second gap depends on where the first change was seen; Adapt keeps
    the last one it built, and builds a new one for another interval."""
    import dataclasses

    shared = dataclasses.replace(PRIOR, shared_q_eq8=(-15.0, 50.0, 10.0, -1.0, 1.0))
    tracker = PredictionTracker(shared)
    for low_m, high_m in ((180.0, 182.5), (180.0, 182.5), (210.0, 212.5)):
        expected = shared.second_gap(low_m - shared.lc0_m, high_m - shared.lc0_m)
        assert tracker._second_gap(low_m, high_m) == expected


@pytest.mark.parametrize(
    "history",
    [
        [(100.0, 0), (105.0, 0)],  # the first change still to come
        [(175.0, 0), (180.0, 0), (185.0, 0), (190.0, 1), (195.0, 1)],  # seen in (180, 185]
    ],
    ids=["pending", "seen"],
)
def test_the_lowest_entry_point_bounds_every_draw_and_the_lowest_draw_reaches_it(history) -> None:  # type: ignore[no-untyped-def]
    """SPAP skips a step's draws when ``lowest_entry_m`` lies past its reward horizon: no draw may fall below
    it, and it is no lower than it must be: the draw at the lowest quantiles (uniforms 0, 0; the history's
    truncation does not bind here) is exactly it."""
    tracker = PredictionTracker(PRIOR)
    adapted = [tracker.update(_state(k, d, lane)) for k, (d, lane) in enumerate(history)][-1]
    assert adapted.entry_is_uncertain
    lowest = tracker.lowest_entry_m(adapted)
    draws = tracker.sample_entry_points(adapted, np.random.default_rng(3).random((2000, 2)))
    assert draws.min() >= lowest
    assert tracker.sample_entry_points(adapted, np.zeros((1, 2)))[0] == lowest
    # the first change's lowest point, then the second gap's (the prior's here)
    first_low = PRIOR.lc0_m + PRIOR.gap.low_m if history[-1][1] == 0 else 180.0
    assert lowest == pytest.approx(first_low + PRIOR.gap.low_m)
