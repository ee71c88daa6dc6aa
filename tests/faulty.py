"""Planners that fail on purpose, to test fault handling (imported by worker processes by their _target_)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from spap.config.planners import IdmPlannerConfig
from spap.errors import SimulationError
from spap.planners.base import EpisodeContext
from spap.planners.idm import IdmPlanner
from spap.scenario.state import State

ALWAYS_FAILS = 3  # raises on every attempt: a bug
SIMULATOR_FAILS_ONCE = 5  # a simulator failure on its first attempt in a process, then works
# the worker process dies (once per marker directory; always with SPAP_TEST_KILL_ALWAYS)
KILLS_WORKER_ONCE = 7
_attempted: set[int] = set()


class FaultyPlanner(IdmPlanner):
    """An IDM planner that raises or kills its process on chosen episodes."""

    def _reset(self, context: EpisodeContext) -> None:
        super()._reset(context)
        if context.episode == ALWAYS_FAILS:
            raise IndexError("injected fault: episode 3 always fails")
        if context.episode == SIMULATOR_FAILS_ONCE and SIMULATOR_FAILS_ONCE not in _attempted:
            _attempted.add(SIMULATOR_FAILS_ONCE)
            raise SimulationError("injected fault: the simulator of episode 5 fails once")
        marker_dir = os.environ.get("SPAP_TEST_KILL_MARKER")
        if context.episode == KILLS_WORKER_ONCE and marker_dir:
            marker = Path(marker_dir) / "killed"
            if not marker.exists() or os.environ.get("SPAP_TEST_KILL_ALWAYS"):
                marker.write_text("the worker of episode 7 died here\n")
                os._exit(1)


class SlowPlanner(IdmPlanner):
    """IDM1 that sleeps ``SPAP_TEST_EPISODE_SLEEP_S`` seconds before each episode (none without it): a sweep
    still running when a test interrupts it, on a machine of any speed, and the same config resumed fast."""

    def _reset(self, context: EpisodeContext) -> None:
        super()._reset(context)
        time.sleep(float(os.environ.get("SPAP_TEST_EPISODE_SLEEP_S", "0")))


class HidesUnsafePlanner(IdmPlanner):
    """An IDM planner that raises exactly when its episode has become unsafe (Eq. 6 violated): every episode
    it finishes is safe, so only the failure count can tell that it is not."""

    def _plan(self, state: State) -> float:
        if state.is_unsafe(self.scenario.min_gap_m):
            raise ValueError(f"injected fault: unsafe at step {state.step}")
        return super()._plan(state)


class SimulatorAlwaysFails(IdmPlanner):
    """An IDM planner whose episode 2 meets a simulator failure on every attempt."""

    def _reset(self, context: EpisodeContext) -> None:
        super()._reset(context)
        if context.episode == 2:
            raise SimulationError("injected fault: the simulator of episode 2 always fails")


@dataclass
class BrokenCheckConfig(IdmPlannerConfig):
    """A planner schema whose own check has a bug (it raises TypeError, not a ConfigError)."""

    def __post_init__(self) -> None:
        raise TypeError("injected bug in a config check")


class BrokenCheckPlanner(IdmPlanner):
    """An IDM planner whose config schema's check is broken."""

    config_class = BrokenCheckConfig
