"""Confidence intervals for rates and means (95 % by default)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats as _stats

if TYPE_CHECKING:
    import pandas as pd


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial rate."""
    if trials <= 0:
        return float("nan"), float("nan")
    z = float(_stats.norm.ppf(0.5 + confidence / 2))
    rate = successes / trials
    denom = 1 + z * z / trials
    centre = (rate + z * z / (2 * trials)) / denom
    half = z * math.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials)) / denom
    # the exact bounds hold the rate (0 at no success, 1 at all); rounding must not put it outside them
    return min(max(0.0, centre - half), rate), max(min(1.0, centre + half), rate)


def mean_interval(values: np.ndarray, confidence: float = 0.95) -> tuple[float, float]:
    """Student-t interval of a mean."""
    values = np.asarray(values, dtype=float)
    n = values.size
    if n < 2:
        return float("nan"), float("nan")
    mean = float(values.mean())
    half = float(_stats.t.ppf(0.5 + confidence / 2, n - 1) * values.std(ddof=1) / math.sqrt(n))
    return mean - half, mean + half


def paired_columns(
    values: pd.DataFrame,
    reference: pd.DataFrame,
    metrics: tuple[str, ...] = ("average_speed", "final_speed"),
) -> dict[str, float]:
    """``{metric}_diff`` and its ``_ci_low`` / ``_ci_high`` for each metric: ``values - reference`` over the
    episodes both hold (frames indexed by episode, aligned by the caller)."""
    out: dict[str, float] = {}
    for metric in metrics:
        mean, low, high = paired_difference(values[metric], reference[metric])
        out.update(
            {f"{metric}_diff": mean, f"{metric}_diff_ci_low": low, f"{metric}_diff_ci_high": high}
        )
    return out


def paired_difference(
    values: np.ndarray, reference: np.ndarray, confidence: float = 0.95
) -> tuple[float, float, float]:
    """(mean, low, high) of ``values - reference`` over the same episodes (Student t on the differences)."""
    diff = np.asarray(values, dtype=float) - np.asarray(reference, dtype=float)
    low, high = mean_interval(diff, confidence)
    return float(diff.mean()) if diff.size else float("nan"), low, high
