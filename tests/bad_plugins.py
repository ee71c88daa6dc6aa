"""Planners and prediction models that break their contracts, for tests/test_plugins.py (configs written there)."""

from __future__ import annotations

import numpy as np

from spap.api import (
    Planner,
    Prediction,
    PredictionInput,
    PredictionModel,
    State,
    diverge_position_m,
)


class Raises(Planner):
    def _plan(self, state: State) -> float:
        raise ValueError("my planner is broken")


class ReturnsNan(Planner):
    def _plan(self, state: State) -> float:
        return float("nan")


class ReturnsText(Planner):
    def _plan(self, state: State) -> float:
        return "fast"  # type: ignore[return-value]


class TooStrong(Planner):
    """Asks for 10 m/s^2, beyond a_max = 2.5: clipped and counted."""

    def _plan(self, state: State) -> float:
        return 10.0


class Untyped(Planner):
    """No schema of its own: its keys come through as they are."""

    def _plan(self, state: State) -> float:
        return float(self.config.gain_per_s) * (25.0 - state.ego_v)


class NotAPlanner:
    pass


class BadProbabilities(PredictionModel):
    def predict(self, seen: PredictionInput) -> Prediction:
        return Prediction(
            probs=np.array([0.5, 0.5, 0.5]),
            gap=self.eq8_gap(seen),
            lc0_m=seen.lc0_m,
            diverge_m=diverge_position_m(),
        )
