"""Distribution of one lane-change gap, paper Eq. 8: delta = d_a q_a + d_c + d_n.

With q_a ~ U[q_lo, q_hi] and d_n ~ U[-w, w] the gap is the sum of two
independent uniforms: a trapezoid on a bounded support. Exact CDF and inverse
CDF make truncated sampling (Adapt) a matter of drawing u in [F(t), 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

_POINT_WIDTH_M = 1e-9  # [m] a uniform narrower than this is treated as a point


@dataclass(frozen=True)
class GapDistribution:
    """``low + U[0, width_a] + U[0, width_b]`` [m]; either width may be 0."""

    low_m: float
    width_a_m: float
    width_b_m: float

    @classmethod
    def from_eq8(
        cls,
        d_a_m: float,
        d_c_m: float,
        noise_halfwidth_m: float,
        q_lo: float,
        q_hi: float,
        support_scale: float = 1.0,
    ) -> GapDistribution:
        """Eq. 8's gap for q_a in [q_lo, q_hi]; ``support_scale`` < 1 shrinks it about its centre."""
        width_q = abs(d_a_m) * (q_hi - q_lo)
        width_n = 2.0 * noise_halfwidth_m
        centre = d_c_m + d_a_m * 0.5 * (q_lo + q_hi)
        width_q, width_n = width_q * support_scale, width_n * support_scale
        return cls(low_m=centre - 0.5 * (width_q + width_n), width_a_m=width_q, width_b_m=width_n)

    @property
    def high_m(self) -> float:
        return self.low_m + self.width_a_m + self.width_b_m

    @cached_property
    def _widths(self) -> tuple[float, float]:
        """(narrower, wider) width [m], each 0 when below a nanometre (once: Adapt and the draws ask every step)."""
        a, b = sorted(w if w >= _POINT_WIDTH_M else 0.0 for w in (self.width_a_m, self.width_b_m))
        return a, b

    def cdf(self, x_m: np.ndarray | float) -> np.ndarray:
        """P(gap <= x)."""
        a, b = self._widths
        s = np.asarray(x_m, dtype=float) - self.low_m
        return _trapezoid_cdf(s.ravel(), a, b).reshape(s.shape)

    def ppf(self, u: np.ndarray | float) -> np.ndarray:
        """Inverse CDF for u in [0, 1]."""
        a, b = self._widths
        u = np.asarray(u, dtype=float)
        drawn: np.ndarray = self.low_m + _trapezoid_ppf(u.ravel(), a, b).reshape(u.shape)
        return drawn

    def sample_above(self, lower_m: np.ndarray | float, u: np.ndarray) -> np.ndarray:
        """Draws truncated to ``gap > lower_m`` (broadcast), from uniforms ``u`` in [0, 1) (the planners draw
        d_lc^2 with the compiled ``draw_entry_points``, tested against this)."""
        start = self.cdf(lower_m)
        drawn: np.ndarray = np.maximum(self.ppf(start + u * (1.0 - start)), lower_m)
        return drawn

    def survival(self, x_m: np.ndarray | float) -> np.ndarray:
        """P(gap > x)."""
        survives: np.ndarray = 1.0 - self.cdf(x_m)
        return survives


@njit(cache=True)
def _cdf_at(s: float, a: float, b: float) -> float:
    """P(U[0, a] + U[0, b] <= s), a <= b (either may be 0)."""
    if b == 0.0:
        p = 1.0 if s >= 0 else 0.0
    elif s <= 0:
        p = 0.0
    elif s >= a + b:
        p = 1.0
    elif a == 0.0:
        p = s / b
    elif s < a:
        p = s * s / (2 * a * b)
    elif s < b:
        p = (s - 0.5 * a) / b
    else:
        p = 1.0 - (a + b - s) ** 2 / (2 * a * b)
    return min(max(p, 0.0), 1.0)


@njit(cache=True)
def _ppf_at(u: float, a: float, b: float, knee: float) -> float:
    """Inverse of ``_cdf_at`` for u in [0, 1] (clipped); ``knee`` = a / (2 b) (0 if b = 0)."""
    u = min(max(u, 0.0), 1.0)
    if b == 0.0:
        return 0.0
    if a == 0.0:
        return u * b
    if u < knee:
        return math.sqrt(2 * a * b * u)
    if u <= 1.0 - knee:
        return u * b + 0.5 * a
    return a + b - math.sqrt(max(2 * a * b * (1.0 - u), 0.0))


@njit(cache=True)
def _trapezoid_cdf(s_m: np.ndarray, a: float, b: float) -> np.ndarray:
    """P(U[0, a] + U[0, b] <= s) elementwise, a <= b (either may be 0)."""
    out = np.empty(s_m.shape[0])
    for i in range(s_m.shape[0]):
        out[i] = _cdf_at(s_m[i], a, b)
    return out


@njit(cache=True)
def _trapezoid_ppf(u_in: np.ndarray, a: float, b: float) -> np.ndarray:
    """Inverse of ``_trapezoid_cdf`` for u in [0, 1] (clipped), a <= b."""
    out = np.empty(u_in.shape[0])
    knee = a / (2 * b) if b > 0 else 0.0
    for i in range(u_in.shape[0]):
        out[i] = _ppf_at(u_in[i], a, b, knee)
    return out


def draw_entry_points(
    uniforms: np.ndarray,
    x_prev_m: float,
    lc0_m: float,
    first_pending: bool,
    first_low_m: float,
    first_width_m: float,
    first_gap: GapDistribution,
    second_gap: GapDistribution,
    beyond_m: float = np.inf,
) -> np.ndarray:
    """(M,) entry points d_lc^2 [m] from ``uniforms`` (M, 2): the first change point lc0 + a first gap drawn above
    ``x_prev - lc0`` (``first_pending``) or uniform over [first_low, first_low + first_width], then the second gap
    drawn above ``x_prev - first``; both ``sample_above`` in one compiled pass, operation for operation.

    A draw that is sure to lie beyond ``beyond_m`` (its first change point plus the second gap's lowest value
    is: the rest only adds to it) is returned as +inf without drawing its second gap; for a caller to whom only
    which draws lie beyond a point matters (SPAP's reward horizon), every other draw is exact."""
    a1, b1 = first_gap._widths
    a2, b2 = second_gap._widths
    return _draw_entry_points(
        uniforms,
        float(beyond_m),
        float(x_prev_m),
        float(lc0_m),
        first_pending,
        float(first_low_m),
        float(first_width_m),
        first_gap.low_m,
        a1,
        b1,
        second_gap.low_m,
        a2,
        b2,
    )


@njit(cache=True)
def _above(
    start: float, lower_m: float, u: float, low_m: float, a: float, b: float, knee: float
) -> float:
    """One draw of ``sample_above`` given ``start`` = F(lower): max(low + ppf(start + u (1 - start)), lower)."""
    x = low_m + _ppf_at(start + u * (1.0 - start), a, b, knee)
    return x if x >= lower_m or x != x else lower_m  # np.maximum: NaN wins


@njit(cache=True)
def _draw_entry_points(
    uniforms: np.ndarray,
    beyond_m: float,
    x_prev_m: float,
    lc0_m: float,
    first_pending: bool,
    first_low_m: float,
    first_width_m: float,
    low1_m: float,
    a1: float,
    b1: float,
    low2_m: float,
    a2: float,
    b2: float,
) -> np.ndarray:
    """``draw_entry_points`` for each row of ``uniforms``.

    Rounding keeps the bounds: a draw of a gap is its low end plus a quantile >= 0 (or its truncation point,
    when larger), the first change point is at least lc0 + the first gap's low end (pending) or first_low
    (seen), and a rounded sum never falls when a term grows."""
    out = np.empty(uniforms.shape[0])
    knee1 = a1 / (2 * b1) if b1 > 0 else 0.0
    knee2 = a2 / (2 * b2) if b2 > 0 else 0.0
    lower1 = x_prev_m - lc0_m  # the first gap's bound, the same for every draw: F(lower) once
    start1 = _cdf_at(lower1 - low1_m, a1, b1)
    for i in range(uniforms.shape[0]):
        if first_pending:
            first = lc0_m + _above(start1, lower1, uniforms[i, 0], low1_m, a1, b1, knee1)
        else:
            first = first_low_m + uniforms[i, 0] * first_width_m
        if first + low2_m > beyond_m:  # this draw lies beyond
            out[i] = np.inf
            continue
        lower2 = x_prev_m - first
        out[i] = first + _above(
            _cdf_at(lower2 - low2_m, a2, b2), lower2, uniforms[i, 1], low2_m, a2, b2, knee2
        )
    return out


@njit(cache=True)
def mean_survival_over(
    x_m: float,
    low_m: float,
    a: float,
    b: float,
    nodes_low_m: float,
    nodes_high_m: float,
    nodes: int,
) -> float:
    """Mean of P(gap > x - y) over ``nodes`` midpoints y of [nodes_low, nodes_high], the gap being ``low`` + widths
    a <= b: ``np.mean(gap.survival(x - y))`` operation for operation (1 - cdf at each, summed in order, over the
    count). Adapt's likelihood of "no second change yet"."""
    total = 0.0
    for k in range(nodes):
        node = nodes_low_m + (k + 0.5) / nodes * (nodes_high_m - nodes_low_m)
        total += 1.0 - _cdf_at((x_m - node) - low_m, a, b)
    return total / nodes
