"""The box of S's longitudinal parameters w = (k, a_S_max) a prediction gives (f_i(w) over S's speed keeping).

S's speed keeping ``a = clip(k (v_d - v), a_min, a_max)`` applied as ``v' = v + a dt`` is, when ``k dt <= 1``,

- monotone in v (``v'`` rises with v: the slope is 1 - k dt or 1), so v never crosses v_d, and
- monotone in the parameters: below v_d, ``v'`` rises with k and with a_max; above v_d it falls with k and
  a_max plays no part (a < 0 < a_max).

By induction over the steps, every speed and position of a trajectory from one state is then monotone in
(k, a_max), so the trajectories of the box's two corners (``corners``) bound those of every parameter in the
box, step by step: the envelope the planners' union set uses. ``ScenarioConfig`` rejects a box with
``k_high dt > 1``, where this fails (S overshoots v_d and oscillates).

Adapt may narrow the box from S's observed acceleration (``narrowed``; off by default: the paper's Adapt reads
position and lane only).
"""

from __future__ import annotations

from dataclasses import dataclass

from spap.config.schema import ScenarioConfig


@dataclass(frozen=True)
class SpeedNarrowing:
    """What Adapt needs to narrow a box from S's observed speed: S's v_d [m/s], a_min [m/s^2], the step [s], and
    how exactly its acceleration is seen [m/s^2]."""

    desired_mps: float
    accel_min_mps2: float
    step_s: float
    tolerance_mps2: float

    @classmethod
    def of(cls, scenario: ScenarioConfig, tolerance_mps2: float) -> SpeedNarrowing:
        return cls(
            scenario.desired_speed, scenario.s_accel_min_mps2, scenario.step_s, tolerance_mps2
        )


@dataclass(frozen=True)
class SpeedBox:
    """S's speed law's parameters in a box: the gain k [1/s] in ``[gain_low, gain_high]`` and the maximum
    acceleration a_S_max [m/s^2] in ``[accel_max_low, accel_max_high]``."""

    gain_low_per_s: float
    gain_high_per_s: float
    accel_max_low_mps2: float
    accel_max_high_mps2: float

    @classmethod
    def of(cls, scenario: ScenarioConfig) -> SpeedBox:
        """The scenario's box (the truth's support): a point when S's parameters are fixed."""
        return cls(*scenario.s_speed_gain_range_per_s, *scenario.s_accel_max_range_mps2)

    @property
    def is_point(self) -> bool:
        """Whether the box holds one parameter value (S's motion from a state is then known)."""
        return (
            self.gain_low_per_s == self.gain_high_per_s
            and self.accel_max_low_mps2 == self.accel_max_high_mps2
        )

    def contains(self, gain_per_s: float, accel_max_mps2: float) -> bool:
        return (
            self.gain_low_per_s <= gain_per_s <= self.gain_high_per_s
            and self.accel_max_low_mps2 <= accel_max_mps2 <= self.accel_max_high_mps2
        )

    def corners(
        self, s_v_mps: float, desired_mps: float
    ) -> tuple[tuple[float, float], tuple[float, float]]:
        """((k, a_max) of the lowest trajectory, (k, a_max) of the highest) from speed ``s_v_mps`` (module
        docstring): below v_d the low corner is the slowest, above it the largest gain brakes hardest."""
        low = (self.gain_low_per_s, self.accel_max_low_mps2)
        high = (self.gain_high_per_s, self.accel_max_high_mps2)
        if s_v_mps <= desired_mps:
            return low, high
        return (self.gain_high_per_s, self.accel_max_high_mps2), (
            self.gain_low_per_s,
            self.accel_max_low_mps2,
        )

    def narrowed(
        self, s_v_before_mps: float, s_v_after_mps: float, how: SpeedNarrowing
    ) -> SpeedBox:
        """The box's part consistent with S's speed going from ``s_v_before_mps`` to ``s_v_after_mps`` in one step
        (its acceleration seen to within ``how.tolerance_mps2``), as a box (the bounding box of that part, so it
        never excludes a consistent value); the box itself if nothing in it is consistent (S does not follow
        the model) or the step says nothing (S at v_d, or braking that the floor at standstill may have cut)."""
        error = how.desired_mps - s_v_before_mps
        accel_seen = (s_v_after_mps - s_v_before_mps) / how.step_s
        low, high = accel_seen - how.tolerance_mps2, accel_seen + how.tolerance_mps2
        k_lo, k_hi = self.gain_low_per_s, self.gain_high_per_s
        a_lo, a_hi = self.accel_max_low_mps2, self.accel_max_high_mps2
        # a = min(k e, a_max) (> 0 > a_min): min >= low, and k e <= high or a_max <= high
        if error > 0:
            k_lo, a_lo = max(k_lo, low / error), max(a_lo, low)
            if a_lo > high:
                k_hi = min(k_hi, high / error)
            if k_lo * error > high:
                a_hi = min(a_hi, high)
        elif error < 0 and s_v_before_mps + how.accel_min_mps2 * how.step_s > 0:
            k_lo = max(k_lo, high / error)  # a = max(k e, a_min) <= high: k e <= high
            if how.accel_min_mps2 < low:  # a >= low needs k e >= low
                k_hi = min(k_hi, low / error)
        else:
            return self
        if k_lo > k_hi or a_lo > a_hi:
            return self
        return SpeedBox(k_lo, k_hi, a_lo, a_hi)
