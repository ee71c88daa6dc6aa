"""Longitudinal dynamics shared by the simulators and the planners' models."""

from __future__ import annotations

import math


def bounded_accel(
    speed_mps: float, accel_mps2: float, step_s: float, v_max_mps: float = math.inf
) -> float:
    """[m/s^2] ``accel_mps2`` limited so that the next speed stays in [0, v_max_mps].

    ``min(max(accel, lo), hi)`` as two comparisons (the same value, NaN and signed zeros included: each keeps
    its first operand unless the other is strictly beyond it); this runs twice every step of every episode,
    where the builtins' calls cost more than the arithmetic."""
    lo = -speed_mps / step_s
    accel = lo if accel_mps2 < lo else accel_mps2
    hi = (v_max_mps - speed_mps) / step_s
    return hi if accel > hi else accel


def ballistic_step(d_m: float, v_mps: float, a_mps2: float, step_s: float) -> tuple[float, float]:
    """Position and speed after one step of constant acceleration (SUMO's ballistic update)."""
    return d_m + v_mps * step_s + 0.5 * a_mps2 * step_s * step_s, v_mps + a_mps2 * step_s
