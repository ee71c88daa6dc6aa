"""One planner interface for all seven planners; the base times every decision.

A planner gets the current state (and, if it declares it, a prediction and the
aggressiveness of S) and returns one acceleration. It never touches SUMO.
"""

from __future__ import annotations

import math
import numbers
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from spap.config.planners import PlannerConfig
from spap.config.schema import ScenarioConfig
from spap.errors import PlannerError
from spap.scenario.state import State


@dataclass(frozen=True)
class EpisodeContext:
    """What a planner may know about an episode before step 0."""

    seed: int
    episode: int
    prediction: Any = None  # spap.prediction.Prediction for planners that require one
    told_q_a: float | None = None  # S's aggressiveness, for "+agg" planners only


class Planner(ABC):
    """Subclasses implement ``_plan``; ``plan`` records its wall time in ``decision_times_s``."""

    requires_prediction: ClassVar[bool] = False
    requires_aggressiveness: ClassVar[bool] = False
    config_class: ClassVar[type] = PlannerConfig  # the schema of this planner's config group files

    def __init__(self, config: PlannerConfig, scenario: ScenarioConfig) -> None:
        self.config = config
        self.scenario = scenario
        self.display_name = config.display_name
        self._times: list[float] = []
        self.fallback_steps = 0  # decisions where no action was judged safe

    def reset(self, context: EpisodeContext) -> None:
        """Start an episode; checks that the context holds what this planner declared it needs."""
        if self.requires_prediction and context.prediction is None:
            raise ValueError(
                f"planner {self.display_name} requires a prediction, and the episode context has none"
            )
        if self.requires_aggressiveness and context.told_q_a is None:
            raise ValueError(
                f"planner {self.display_name} requires S's aggressiveness, and the context has none"
            )
        self._times = []
        self.fallback_steps = 0
        self._reset(context)

    def _reset(self, context: EpisodeContext) -> None:
        """Per-episode set-up of a subclass (optional)."""

    def plan(self, state: State) -> float:
        """[m/s^2] the acceleration to apply for this step; a PlannerError if ``_plan`` returns anything but a
        finite number."""
        start = time.perf_counter()
        try:
            wanted = self._plan(state)
        finally:
            self._times.append(time.perf_counter() - start)
        if (
            not isinstance(wanted, numbers.Real)
            or isinstance(wanted, bool)
            or not math.isfinite(wanted)
        ):
            raise PlannerError(
                f"planner {self.display_name} returned {wanted!r} ({type(wanted).__name__}) at "
                f"step {state.step}: expected a finite acceleration in m/s^2"
            )
        return float(wanted)

    @abstractmethod
    def _plan(self, state: State) -> float:
        """[m/s^2] the subclass's decision."""

    @property
    def decision_times_s(self) -> np.ndarray:
        """[s] wall time of every ``plan`` call of the current episode."""
        return np.asarray(self._times)

    @property
    def diagnostics(self) -> dict[str, Any]:
        """Planner reasoning of the last decision, for recordings (empty by default)."""
        return {}


def planner_class(target: str) -> type[Planner]:
    """The Planner subclass named by a config's ``_target_`` (a dotted class path)."""
    from spap.config.plugins import import_subclass

    return import_subclass("planner", target, Planner)


def build_planner(config: PlannerConfig, scenario: ScenarioConfig) -> Planner:
    """Instantiate the planner class named by ``config._target_``."""
    return planner_class(config._target_)(config, scenario)
