"""One planner interface for all seven planners; the base times every decision.

A planner gets the current state (and, if it declares it, a prediction and the
aggressiveness of S) and returns one acceleration. It never touches SUMO.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields, replace
from time import perf_counter
from typing import Any, ClassVar

import numpy as np

from spap.config.planners import PlannerConfig
from spap.config.schema import ScenarioConfig
from spap.errors import ConfigError, PlannerError
from spap.scenario.state import State


@dataclass(frozen=True)
class EpisodeContext:
    """What a planner may know about an episode before step 0."""

    seed: int
    episode: int
    prediction: Any = None  # spap.prediction.Prediction of S, for planners that require one
    told_q_a: float | None = None  # S's aggressiveness, for "+agg" planners only
    # with several surrounding vehicles (scenario.vehicles > 1): each one's prediction, S's first
    predictions: tuple[Any, ...] = ()

    @property
    def vehicle_predictions(self) -> tuple[Any, ...]:
        """The prediction of every surrounding vehicle, S's first (one vehicle: ``prediction``)."""
        return self.predictions or (self.prediction,)


@dataclass(slots=True)
class Diagnostics:
    """What a planner shows of its last decision; recordings read it after every decision.

    Every field is optional: a planner sets what it has (``Planner.last_decision``), a new one per decision;
    ``annotate`` replaces it too, so nothing changes a decision's diagnostics once made. (Not a frozen data
    class: building one costs about three times as much, every decision.)

    - adapted: the ``AdaptedPrediction`` it decided on: the route-probability panel, and with a window
      the union-set strip on the road.
    - evaluation, index: the candidates judged (a ``SafetyResult`` or ``Evaluation``: ``actions``,
      ``safe``, ``min_gap_m``, ``expected_reward``) and the index of the chosen one: the candidates
      panel and the chosen action's MinGap.
    - window: the union set's horizon steps (a ``ConflictWindow``), when no evaluation carries it.
    - plan, plans: a trajectory planner's chosen plan and its feasible ones, best first (objects with
      ``accels_mps2`` (H,) [m/s^2], ``cost``, ``branch`` and optionally ``min_gap_m``, the plan's
      smallest clearance to the union set [m]: MPC's ``Plan``): the plan on the road, that clearance
      (capped; none: the cap) and the candidates panel.
    - traffic: with several surrounding vehicles, (adapted, window) of each of vehicles 2..K (vehicle 1's are
      ``adapted`` and the window): their route-probability panels and union-set strips.
    - fallback: no candidate was judged safe (an event).
    - scalars: {name: value}, any planner's own series (``planner/scalars/<name>``).
    - notes: a text logged as an event.
    """

    adapted: Any = None
    evaluation: Any = None
    index: int | None = None
    window: Any = None
    plan: Any = None
    plans: tuple[Any, ...] = ()
    traffic: tuple[tuple[Any, Any], ...] = ()
    fallback: bool = False
    scalars: dict[str, float] = field(default_factory=dict)
    notes: str = ""

    @property
    def conflict_window(self) -> Any:
        """The union set's steps: ``window``, else the evaluation's (None without either)."""
        return self.window if self.window is not None else getattr(self.evaluation, "window", None)

    @classmethod
    def of(cls, value: Diagnostics | dict[str, Any] | None) -> Diagnostics:
        """``value`` as Diagnostics: a plugin's planner may still give a dict of these fields' names."""
        if value is None or isinstance(value, Diagnostics):
            return value or cls()
        known = {f.name for f in fields(cls)}
        given = {k: v for k, v in value.items() if k in known and v is not None}
        if "plans" in given:
            given["plans"] = tuple(given["plans"])
        return cls(**given)


class Planner(ABC):
    """Subclasses implement ``_plan``; ``plan`` records its wall time in ``decision_times_s``."""

    requires_prediction: ClassVar[bool] = False
    requires_aggressiveness: ClassVar[bool] = False
    # a planner that requires a prediction plans against several surrounding vehicles' (scenario.vehicles > 1)
    plans_in_traffic: ClassVar[bool] = False
    config_class: ClassVar[type] = PlannerConfig  # the schema of this planner's config group files

    def __init__(self, config: PlannerConfig, scenario: ScenarioConfig) -> None:
        self.config = config
        self.scenario = scenario
        self.display_name = config.display_name
        if scenario.vehicles > 1 and self.requires_prediction and not self.plans_in_traffic:
            raise ConfigError(
                "scenario.vehicles",
                scenario.vehicles,
                f"1 for planner {config.name}: it plans with the prediction of one surrounding vehicle "
                "(docs/traffic.md lists the planners that plan in traffic)",
            )
        self._times: list[float] = []
        self.fallback_steps = 0  # decisions where no action was judged safe
        self.last_decision = Diagnostics()  # what the last decision shows (set by the subclass)
        # the state the last decision was given (S as observed)
        self.last_state: State | None = None
        self.last_accel_mps2 = math.nan  # [m/s^2] what the last decision asked for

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
        start = perf_counter()
        self.last_state = state
        try:
            wanted = self._plan(state)
        finally:
            self._times.append(perf_counter() - start)
        # a float is checked at once: the ABC check of numbers.Real costs more than a decision of IDM
        accel = wanted if type(wanted) is float else float(wanted) if _is_real(wanted) else math.nan
        if not math.isfinite(accel):
            raise PlannerError(
                f"planner {self.display_name} returned {wanted!r} ({type(wanted).__name__}) at "
                f"step {state.step}: expected a finite acceleration in m/s^2"
            )
        self.last_accel_mps2 = accel
        return accel

    @abstractmethod
    def _plan(self, state: State) -> float:
        """[m/s^2] the subclass's decision."""

    @property
    def decision_times_s(self) -> np.ndarray:
        """[s] wall time of every ``plan`` call of the current episode."""
        return np.asarray(self._times)

    @property
    def diagnostics(self) -> Diagnostics:
        """The planner's reasoning at its last decision, for recordings (``last_decision``)."""
        return self.last_decision

    def annotate(self, scalars: dict[str, float] | None = None, notes: str = "") -> None:
        """Add series or a note to the last decision's diagnostics (what a subclass of a built-in adds)."""
        self.last_decision = replace(
            self.last_decision,
            scalars={**self.last_decision.scalars, **(scalars or {})},
            notes=notes or self.last_decision.notes,
        )


def _is_real(value: object) -> bool:
    """A real number that is not a bool (numpy's floats and ints included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def planner_class(target: str) -> type[Planner]:
    """The Planner subclass named by a config's ``_target_`` (a dotted class path)."""
    from spap.config.plugins import import_subclass

    return import_subclass("planner", target, Planner)


def build_planner(config: PlannerConfig, scenario: ScenarioConfig) -> Planner:
    """Instantiate the planner class named by ``config._target_``."""
    return planner_class(config._target_)(config, scenario)
