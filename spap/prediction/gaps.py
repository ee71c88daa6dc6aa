"""Distribution of one lane-change gap, paper Eq. 8: delta = d_a q_a + d_c + d_n.

With q_a ~ U[q_lo, q_hi] and d_n ~ U[-w, w] the gap is the sum of two
independent uniforms: a trapezoid on a bounded support. Exact CDF and inverse
CDF make truncated sampling (Adapt) a matter of drawing u in [F(t), 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
    def from_eq8(cls, d_a_m: float, d_c_m: float, noise_halfwidth_m: float, q_lo: float, q_hi: float,
                 support_scale: float = 1.0) -> "GapDistribution":
        """Eq. 8's gap for q_a in [q_lo, q_hi]; ``support_scale`` < 1 shrinks it about its centre."""
        width_q = abs(d_a_m) * (q_hi - q_lo)
        width_n = 2.0 * noise_halfwidth_m
        centre = d_c_m + d_a_m * 0.5 * (q_lo + q_hi)
        width_q, width_n = width_q * support_scale, width_n * support_scale
        return cls(low_m=centre - 0.5 * (width_q + width_n), width_a_m=width_q, width_b_m=width_n)

    @property
    def high_m(self) -> float:
        return self.low_m + self.width_a_m + self.width_b_m

    def _widths(self) -> tuple[float, float]:
        """(narrower, wider) width [m], each 0 when below a nanometre."""
        a, b = sorted(w if w >= _POINT_WIDTH_M else 0.0 for w in (self.width_a_m, self.width_b_m))
        return a, b

    def cdf(self, x_m: np.ndarray | float) -> np.ndarray:
        """P(gap <= x)."""
        a, b = self._widths()
        s = np.asarray(x_m, dtype=float) - self.low_m
        return _trapezoid_cdf(s.ravel(), a, b).reshape(s.shape)

    def ppf(self, u: np.ndarray | float) -> np.ndarray:
        """Inverse CDF for u in [0, 1]."""
        a, b = self._widths()
        u = np.asarray(u, dtype=float)
        return self.low_m + _trapezoid_ppf(u.ravel(), a, b).reshape(u.shape)

    def sample_above(self, lower_m: np.ndarray | float, u: np.ndarray) -> np.ndarray:
        """Draws truncated to ``gap > lower_m`` (broadcast), from uniforms ``u`` in [0, 1)."""
        start = self.cdf(lower_m)
        return np.maximum(self.ppf(start + u * (1.0 - start)), lower_m)

    def survival(self, x_m: np.ndarray | float) -> np.ndarray:
        """P(gap > x)."""
        return 1.0 - self.cdf(x_m)


@njit(cache=True)
def _trapezoid_cdf(s_m: np.ndarray, a: float, b: float) -> np.ndarray:
    """P(U[0, a] + U[0, b] <= s) elementwise, a <= b (either may be 0)."""
    out = np.empty(s_m.shape[0])
    for i in range(s_m.shape[0]):
        s = s_m[i]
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
        out[i] = min(max(p, 0.0), 1.0)
    return out


@njit(cache=True)
def _trapezoid_ppf(u_in: np.ndarray, a: float, b: float) -> np.ndarray:
    """Inverse of ``_trapezoid_cdf`` for u in [0, 1] (clipped), a <= b."""
    out = np.empty(u_in.shape[0])
    knee = a / (2 * b) if b > 0 else 0.0
    for i in range(u_in.shape[0]):
        u = min(max(u_in[i], 0.0), 1.0)
        if b == 0.0:
            x = 0.0
        elif a == 0.0:
            x = u * b
        elif u < knee:
            x = math.sqrt(2 * a * b * u)
        elif u <= 1.0 - knee:
            x = u * b + 0.5 * a
        else:
            x = a + b - math.sqrt(max(2 * a * b * (1.0 - u), 0.0))
        out[i] = x
    return out
