"""A prediction model of one's own: route probabilities smoothed towards uniform, Eq. 8's gap support.

It stands for a learned route classifier that is less sure than the truth: p = (1 - s) p_true + s / 3.
It sees only what ``PredictionInput`` holds (never S's true route or lane-change points).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spap.api import (
    N_ROUTES,
    Prediction,
    PredictionBase,
    PredictionInput,
    PredictionModel,
    diverge_position_m,
    require,
)


@dataclass
class SmoothedConfig(PredictionBase):
    """How far towards uniform the route probabilities are pulled."""

    smoothing: float = 0.5  # [-] s in p = (1 - s) p + s / 3

    def __post_init__(self) -> None:
        require(0.0 <= self.smoothing <= 1.0, "prediction.smoothing", self.smoothing, "in [0, 1]")


class SmoothedPrediction(PredictionModel):
    """Route probabilities pulled towards 1/3; the true (conservative) lane-change gap support."""

    config: SmoothedConfig
    config_class = SmoothedConfig

    def predict(self, seen: PredictionInput) -> Prediction:
        s = self.config.smoothing
        probs = (1.0 - s) * seen.route_probs + s / N_ROUTES
        return Prediction(
            probs=np.asarray(probs, dtype=float),
            gap=self.eq8_gap(seen),
            lc0_m=seen.lc0_m,
            diverge_m=diverge_position_m(),
        )
