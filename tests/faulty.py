"""A planner that fails on purpose, to test fault handling (imported by worker processes by its _target_)."""

from __future__ import annotations

import os
from pathlib import Path

from spap.planners.base import EpisodeContext
from spap.planners.idm import IdmPlanner

ALWAYS_FAILS = 3  # raises on every attempt
FAILS_ONCE = 5  # raises on its first attempt in a process, then works
KILLS_WORKER_ONCE = 7  # the worker process dies (once per marker directory; always with SPAP_TEST_KILL_ALWAYS)
_attempted: set[int] = set()


class FaultyPlanner(IdmPlanner):
    """IDM1 that raises or kills its process on chosen episodes."""

    def _reset(self, context: EpisodeContext) -> None:
        super()._reset(context)
        if context.episode == ALWAYS_FAILS:
            raise RuntimeError("injected fault: episode 3 always fails")
        if context.episode == FAILS_ONCE and FAILS_ONCE not in _attempted:
            _attempted.add(FAILS_ONCE)
            raise RuntimeError("injected fault: episode 5 fails once")
        marker_dir = os.environ.get("SPAP_TEST_KILL_MARKER")
        if context.episode == KILLS_WORKER_ONCE and marker_dir:
            marker = Path(marker_dir) / "killed"
            if not marker.exists() or os.environ.get("SPAP_TEST_KILL_ALWAYS"):
                marker.write_text("the worker of episode 7 died here\n")
                os._exit(1)
