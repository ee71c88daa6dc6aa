"""Before a sweep fans out: its planner runs one episode in this process, so that a broken planner fails once.

A planner that raises, or returns something other than a finite number, would otherwise fail every
episode on every worker (each failure retried and logged). The preflight runs the first episode to be
run on the kinematic simulator (no SUMO needed, ~0.1 s for SPAP) with a fresh planner; if the planner
raises there, its own traceback is logged once, here, and the run stops with one line.
"""

from __future__ import annotations

import logging
import traceback

from spap.config.pipelines import SweepConfig
from spap.episode.simulate import simulate_episode
from spap.episode.worker import make_simulator
from spap.errors import ConfigError, PlannerError, PredictionError, UserError
from spap.planners.base import build_planner

log = logging.getLogger(__name__)


class PlannerFailed(UserError):
    """The planner under test raised on its first episode (its traceback is in the log)."""


def preflight(config: SweepConfig, episode: int) -> None:
    """Run ``episode`` with ``config``'s planner on the kinematic simulator; a PlannerFailed if it raises."""
    planner = build_planner(config.planner, config.scenario)
    simulator = make_simulator("kinematic", config.scenario)
    simulator.start()
    try:
        simulate_episode(config, episode, planner, simulator)
    # a planner or prediction model returned what it must not: no traceback to show
    except PlannerError as exc:
        culprit = (
            f"prediction={config.prediction.name!r}"
            if isinstance(exc, PredictionError)
            else f"planner={config.planner.name!r}"
        )
        raise PlannerFailed(
            f"{culprit} is not allowed: on episode {episode} (run in this process on the kinematic "
            f"simulator before any worker started), {exc}"
        ) from None
    except (
        ConfigError
    ):  # the config cannot make this episode (a scenario too dense for its vehicles)
        raise
    except Exception as exc:
        log.error(
            "planner %s (%s) raised on episode %d before the sweep started; its traceback:\n%s",
            config.planner.display_name,
            config.planner._target_,
            episode,
            traceback.format_exc().rstrip(),
        )
        raise PlannerFailed(
            f"planner={config.planner.name!r} is not allowed: {config.planner._target_} raised on "
            f"episode {episode} (run in this process on the kinematic simulator before any worker "
            f"started): {type(exc).__name__}: {exc} (traceback above)"
        ) from None
    finally:
        simulator.close()
