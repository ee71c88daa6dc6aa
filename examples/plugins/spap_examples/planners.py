"""A planner that trusts the most likely route only: what SPAP's union over routes exists to prevent.

It is the worst-case greedy planner (the largest action SafetyEval judges safe) given a prediction in
which the most likely route has probability 1, so its union set covers that route's entries alone.
When S takes another route, the planner is caught out: its unsafe episodes show in Table I and their
recordings show the union set that missed S.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from spap.api import EpisodeContext, GreedyPlanner, GreedyPlannerConfig, State, require


@dataclass
class MostLikelyRouteConfig(GreedyPlannerConfig):
    """The greedy planner's keys, plus how sure the planner must be to trust one route."""

    # [-] trust the most likely route only if its probability is above this
    trust_above: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        require(0.0 <= self.trust_above < 1.0, "planner.trust_above", self.trust_above, "in [0, 1)")


class MostLikelyRoutePlanner(GreedyPlanner):
    """Greedy on the most likely route only (not told S's aggressiveness)."""

    config: MostLikelyRouteConfig
    config_class = MostLikelyRouteConfig

    def _reset(self, context: EpisodeContext) -> None:
        prediction = context.prediction
        self.trusted_route = int(np.argmax(prediction.probs)) + 1
        if prediction.probs.max() > self.config.trust_above:
            only = np.zeros_like(prediction.probs)
            only[self.trusted_route - 1] = 1.0
            prediction = dataclasses.replace(prediction, probs=only)
        super()._reset(dataclasses.replace(context, prediction=prediction))

    def _plan(self, state: State) -> float:
        accel = super()._plan(state)
        self.annotate(
            scalars={"trusted_route": float(self.trusted_route)}
        )  # a panel in the recordings
        return accel
