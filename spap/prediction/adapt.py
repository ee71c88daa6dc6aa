"""Adapt (paper Sec. III-C): condition the prediction on S's observed lane history.

S's lane at step k+1 reflects its position at step k (a change is commanded
once d_S(k) >= d_lc and shows in the next state). So at step k:

- no change yet into S's next lane means that lane's change point lies beyond
  d_S(k-1): the gap distribution is truncated there;
- a change seen between steps j-1 and j puts its point in (d_S(j-2), d_S(j-1)].

Routes inconsistent with the history drop out (route 1 once S is in lane 2;
routes 2 and 3 once S has stayed in lane 1 past the last possible second
change; route 3 once S is in lane 2 past the diverge point; routes 1 and 2 once
S is on the ramp), and the probabilities are renormalised by Bayes' rule with
the likelihood of "no second change yet". What a planner needs from the result
is where S may enter the ego's lane 2 (the union set's bound and samples) and
whether it leaves again by the ramp. With ``prediction.adapt_s_speed``, Adapt also narrows the box of S's
longitudinal parameters from its observed speed (``SpeedBox.narrowed``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from spap.prediction.gaps import GapDistribution, draw_entry_points, mean_survival_over
from spap.prediction.model import N_ROUTES, Prediction
from spap.scenario.lanes import EGO_LANE, MIDDLE_LANE, RAMP_LANE, S_START_LANE
from spap.scenario.speed_box import SpeedBox
from spap.scenario.state import State

_LIKELIHOOD_NODES = 5  # points averaging P(no change yet) over the first change's interval
_CONFLICT_ROUTES = np.array([False, True, True])  # routes 2 and 3 can put S in the ego's lane


class AdaptedPrediction(NamedTuple):
    """P conditioned on the history up to the current step.

    probs: (3,) renormalised p'_i, 0 for infeasible routes.
    feasible: (3,) bool, IsFeasible(r_i) for routes 1..3.
    in_ego_lane: S is in the ego's lane now.
    entry_low_m, entry_high_m: [m] support of the position d_lc^2 at which S is
        commanded into lane 2 (NaN when S is already there or cannot enter).
    consistent: False if no route of the prediction explains the history (a
        non-conservative prediction); the planner then treats S as entering now.
    """

    probs: np.ndarray
    feasible: np.ndarray
    in_ego_lane: bool
    entry_low_m: float
    entry_high_m: float
    consistent: bool
    first_change_m: tuple[float, float] | None  # (low, high] of d_lc^1 once seen
    previous_s_d_m: float  # d_S(k-1), -inf at step 0
    # S's (k, a_max) support after Adapt; None: the scenario's fixed parameters
    s_box: SpeedBox | None = None

    @property
    def conflict_routes(self) -> np.ndarray:
        """(3,) bool: feasible routes that can put S in the ego's lane (2 and 3)."""
        routes: np.ndarray = self.feasible & _CONFLICT_ROUTES
        return routes

    @property
    def entry_is_uncertain(self) -> bool:
        """Whether S's entry point is still open: S may enter the ego's lane and has not yet."""
        return (
            self.consistent and not self.in_ego_lane and bool(self.feasible[1] or self.feasible[2])
        )


class PredictionTracker:
    """Per-episode Adapt: feed every state in order, get the adapted prediction."""

    def __init__(self, prediction: Prediction) -> None:
        self.prediction = prediction
        self._previous_d = [-np.inf, -np.inf]  # d_S(k-1), d_S(k-2)
        self._previous_lane: int | None = None
        self._first_change: tuple[float, float] | None = None
        # (first-change interval, 2nd gap)
        self._second: tuple[tuple[float, float], GapDistribution] | None = None
        self._s_box = prediction.s_speed_box  # narrowed from S's speed when the prediction says so
        self._previous_s_v: float | None = None

    def update(self, state: State) -> AdaptedPrediction:
        """Adapt to ``state`` (the next state of the same episode)."""
        x_prev, x_prev2 = self._previous_d
        if (
            self.prediction.uses_first_change
            and self._previous_lane is not None
            and state.s_lane > self._previous_lane
            and self._previous_lane == S_START_LANE
        ):
            self._first_change = (x_prev2, x_prev)
        narrowing = self.prediction.s_speed_narrowing
        if narrowing is not None and self._s_box is not None and self._previous_s_v is not None:
            self._s_box = self._s_box.narrowed(self._previous_s_v, state.s_v, narrowing)
        adapted = self._adapt(state, x_prev)
        self._previous_d = [state.s_d, x_prev]
        self._previous_lane = state.s_lane
        self._previous_s_v = state.s_v
        return adapted

    def _adapt(self, state: State, x_prev: float) -> AdaptedPrediction:
        p, lane = self.prediction, state.s_lane
        second = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # unused outside the middle lane
        if lane == MIDDLE_LANE:
            low, high = self._first_change_interval()
            gap = self._second_gap(low, high)
            a, b = gap._widths
            second = (low, high, gap.low_m, a, b, gap.high_m)
        probs, feasible, entry_low, entry_high, consistent = adapt_numbers(
            lane,
            float(x_prev),
            float(state.s_d),
            p.prior_array,
            p.gap.low_m,
            p.gap.high_m,
            p.lc0_m,
            p.diverge_m,
            *second,
        )
        return AdaptedPrediction(  # positional (its fields' order): half the cost, every vehicle and step
            probs,
            feasible,
            lane == EGO_LANE,
            entry_low,
            entry_high,
            consistent,
            self._first_change,
            x_prev,
            self._s_box,
        )

    def _first_change_interval(self) -> tuple[float, float]:
        """(low, high] of d_lc^1, clipped to the prediction's support."""
        gap, lc0 = self.prediction.gap, self.prediction.lc0_m
        low, high = self._first_change if self._first_change is not None else (-np.inf, np.inf)
        return max(low, lc0 + gap.low_m), min(high, lc0 + gap.high_m)

    def _second_gap(self, low_m: float, high_m: float) -> GapDistribution:
        """The second gap once the first change is known to lie in [low, high] (``gap``, unless the gaps share
        q_a); built once per interval: Adapt and the sampling of a step ask for the same one."""
        if self._second is None or self._second[0] != (low_m, high_m):
            lc0 = self.prediction.lc0_m
            self._second = ((low_m, high_m), self.prediction.second_gap(low_m - lc0, high_m - lc0))
        return self._second[1]

    def lowest_entry_m(self, adapted: AdaptedPrediction) -> float:
        """[m] A bound no draw of ``sample_entry_points`` can fall below: the first change point's lowest value
        (lc0 plus the gap's low end while it is to come, the seen interval's low end after it) plus the second
        gap's low end (``gaps.draw_entry_points`` rounds so that each draw keeps it)."""
        if self._previous_lane != MIDDLE_LANE:
            gap = self.prediction.gap
            return self.prediction.lc0_m + gap.low_m + gap.low_m
        low, high = self._first_change_interval()
        return low + self._second_gap(low, high).low_m

    def sample_entry_points(
        self, adapted: AdaptedPrediction, uniforms: np.ndarray, beyond_m: float = np.inf
    ) -> np.ndarray:
        """(...) draws of d_lc^2 [m] from the adapted distribution; ``uniforms`` is (..., 2) in [0, 1). A draw sure to
        lie beyond ``beyond_m`` is +inf (``gaps.draw_entry_points``).

        In lane 0 both gaps are pending (the first truncated by the history); in
        lane 1 the first change point is uniform over its observed interval (its
        support, with ``adapt_first_change: false``) and the second gap is
        truncated so that the entry lies beyond d_S(k-1).
        """
        gap, lc0 = self.prediction.gap, self.prediction.lc0_m
        x_prev = adapted.previous_s_d_m
        u = np.ascontiguousarray(uniforms, dtype=float).reshape(-1, 2)
        if self._previous_lane != MIDDLE_LANE:  # the first change is still to come
            entries = draw_entry_points(u, x_prev, lc0, True, 0.0, 0.0, gap, gap, beyond_m)
        else:  # it has happened: uniform over where it was seen (over its support, if Adapt forgets it)
            low, high = self._first_change_interval()
            entries = draw_entry_points(
                u,
                x_prev,
                lc0,
                False,
                low,
                max(high - low, 0.0),
                gap,
                self._second_gap(low, high),
                beyond_m,
            )
        return entries.reshape(uniforms.shape[:-1])


@njit(cache=True)
def adapt_numbers(
    lane: int,
    x_prev_m: float,
    s_d_m: float,
    prior: np.ndarray,
    gap_low_m: float,
    gap_high_m: float,
    lc0_m: float,
    diverge_m: float,
    first_low_m: float,
    first_high_m: float,
    second_low_m: float,
    second_a_m: float,
    second_b_m: float,
    second_high_m: float,
) -> tuple[np.ndarray, np.ndarray, float, float, bool]:
    """Adapt's arithmetic for S in ``lane`` (module docstring): (3,) p', (3,) feasible, the entry support
    [entry_low, entry_high] and whether any route explains the history. In the middle lane, ``first_*`` is the
    first change's interval and ``second_*`` the second gap (low, its two widths, high)."""
    consistent = np.ones(N_ROUTES, np.bool_)
    likelihood = np.ones(N_ROUTES)
    entry_low, entry_high = np.nan, np.nan
    if lane == S_START_LANE:
        first_low = max(lc0_m + gap_low_m, x_prev_m)
        if x_prev_m >= lc0_m + gap_high_m:  # it should have changed by now
            consistent[:] = False
        entry_low, entry_high = first_low + gap_low_m, lc0_m + 2 * gap_high_m
    elif lane == MIDDLE_LANE:
        if first_low_m > first_high_m:
            consistent[:] = False
        no_second_yet = mean_survival_over(
            x_prev_m,
            second_low_m,
            second_a_m,
            second_b_m,
            first_low_m,
            first_high_m,
            _LIKELIHOOD_NODES,
        )
        last_second = first_high_m + second_high_m
        consistent[1] = consistent[2] = x_prev_m < last_second
        likelihood[1] = likelihood[2] = no_second_yet
        entry_low, entry_high = max(first_low_m + second_low_m, x_prev_m), last_second
    elif lane == EGO_LANE:
        consistent[0] = False
        consistent[2] = s_d_m < diverge_m
    elif lane == RAMP_LANE:
        consistent[0] = consistent[1] = False
    feasible = np.empty(N_ROUTES, np.bool_)
    for r in range(N_ROUTES):
        feasible[r] = consistent[r] and prior[r] > 0
    is_consistent = feasible[0] or feasible[1] or feasible[2]
    if not is_consistent:  # the prediction was not conservative: assume the worst, S may enter now
        feasible[0], feasible[1], feasible[2] = False, True, False
        if lane != EGO_LANE:
            entry_low, entry_high = -np.inf, np.inf
    weights = np.empty(N_ROUTES)
    total = 0.0
    for r in range(N_ROUTES):
        weights[r] = prior[r] * likelihood[r] * (1.0 if feasible[r] else 0.0)
        total += weights[r]
    probs = np.empty(N_ROUTES)
    count = 0
    for r in range(N_ROUTES):
        count += feasible[r]
    for r in range(N_ROUTES):
        probs[r] = weights[r] / total if total > 0 else (1.0 if feasible[r] else 0.0) / count
    return probs, feasible, entry_low, entry_high, is_consistent
