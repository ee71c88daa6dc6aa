"""The acceleration the ego applies, given what its planner asked for: as asked, or delayed, lagged and with
weaker brakes (``stress``; docs/stress.md).

In this order: a delay of n control steps (0 m/s^2 is applied before the first planned value arrives), a
first-order lag a <- a + (1 - exp(-dt / tau)) (a_planned - a) starting from 0 m/s^2, then the brakes' limit
a >= a_min + shortfall. The speed bounds [0, v_max] apply after all three, as they do without stress.
"""

from __future__ import annotations

import math
from collections import deque

from spap.config.schema import ScenarioConfig, StressConfig


class Actuator:
    """One episode's actuation of the planned accelerations."""

    def __init__(self, stress: StressConfig, scenario: ScenarioConfig) -> None:
        self._queue: deque[float] = deque([0.0] * stress.actuation_delay_steps)
        lag_s = stress.actuation_lag_s
        self._gain = 1.0 - math.exp(-scenario.step_s / lag_s) if lag_s > 0 else None  # [-] per step
        self._lagged_mps2 = 0.0  # [m/s^2] the lag's state: the last applied acceleration
        self._floor_mps2 = scenario.ego_accel_min_mps2 + stress.braking_shortfall_mps2

    def apply(self, planned_mps2: float) -> float:
        """[m/s^2] What the ego applies this step when its planner asks for ``planned_mps2``."""
        self._queue.append(planned_mps2)
        arrived = self._queue.popleft()
        if self._gain is None:
            self._lagged_mps2 = arrived
        else:
            self._lagged_mps2 += self._gain * (arrived - self._lagged_mps2)
        return max(self._lagged_mps2, self._floor_mps2)
