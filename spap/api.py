"""What a planner or a prediction model of your own may use (docs/extending.md).

    from spap.api import Planner, PlannerConfig, State, EpisodeContext

A **planner** subclasses ``Planner`` and implements ``_plan(state) -> float`` (an acceleration in
m/s^2); it declares ``requires_prediction`` / ``requires_aggressiveness`` to be given P (and S's q_a)
in ``_reset(context)``, and may declare ``config_class`` (a dataclass subclassing ``PlannerConfig``)
to have its config keys typed and checked. A **prediction model** subclasses ``PredictionModel`` and
implements ``predict(seen: PredictionInput) -> Prediction``. Everything else here is what SPAP, MPC
and the greedy planner are built from: Adapt (``PredictionTracker``), the union sets and SafetyEval
(``SafetyEvaluator``), SPAP's evaluation, the action grid and S's trajectory model (``s_trajectory``; with
its parameters uncertain, ``s_envelope`` over the prediction's ``SpeedBox``).

A planner's ``diagnostics`` (a ``Diagnostics``, read after every decision; a planner sets
``self.last_decision``) is what recordings show of its reasoning: ``adapted`` (an
``AdaptedPrediction``: the route probability panel and the union set), ``evaluation`` and ``index``
(a ``SafetyResult``/``Evaluation`` and the chosen action: the candidates panel and the worst-case gap),
``fallback`` (an event), and for any planner ``scalars`` ({name: float}, plotted under
``planner/scalars/<name>``) and ``notes`` (text, logged as events): ``self.annotate(scalars=...,
notes=...)`` adds them to what a built-in planner set.
"""

from spap.config.checks import require
from spap.config.planners import (
    GreedyPlannerConfig,
    MpcPlannerConfig,
    PlannerConfig,
    SpapPlannerConfig,
)
from spap.config.schema import PredictionBase, PredictionConfig, ScenarioConfig
from spap.errors import ConfigError
from spap.network import diverge_position_m
from spap.planners.base import Diagnostics, EpisodeContext, Planner
from spap.planners.greedy import GreedyPlanner
from spap.planners.rollout import SEnvelope, action_grid, s_envelope, s_trajectory
from spap.planners.safety import SafetyEvaluator, SafetyResult, safest_action, union_window
from spap.planners.spap import Evaluation, SpapEvaluator, SpapPlanner
from spap.planners.traffic import combined_safety
from spap.prediction.adapt import AdaptedPrediction, PredictionTracker
from spap.prediction.gaps import GapDistribution
from spap.prediction.model import (
    N_ROUTES,
    Q_RANGE,
    PaperPrediction,
    Prediction,
    PredictionInput,
    PredictionModel,
)
from spap.scenario.speed_box import SpeedBox, SpeedNarrowing
from spap.scenario.state import State, VehicleState

__all__ = [
    "N_ROUTES",
    "Q_RANGE",
    "AdaptedPrediction",
    "ConfigError",
    "Diagnostics",
    "EpisodeContext",
    "Evaluation",
    "GapDistribution",
    "GreedyPlanner",
    "GreedyPlannerConfig",
    "MpcPlannerConfig",
    "PaperPrediction",
    "Planner",
    "PlannerConfig",
    "Prediction",
    "PredictionBase",
    "PredictionConfig",
    "PredictionInput",
    "PredictionModel",
    "PredictionTracker",
    "SEnvelope",
    "SafetyEvaluator",
    "SafetyResult",
    "ScenarioConfig",
    "SpapEvaluator",
    "SpapPlanner",
    "SpapPlannerConfig",
    "SpeedBox",
    "SpeedNarrowing",
    "State",
    "VehicleState",
    "action_grid",
    "combined_safety",
    "diverge_position_m",
    "require",
    "s_envelope",
    "s_trajectory",
    "safest_action",
    "union_window",
]
