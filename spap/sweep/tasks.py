"""Worker side of a sweep: chunks of episodes, each on this process's simulator (reused across chunks)."""

from __future__ import annotations

import logging
import multiprocessing
import signal
import threading
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spap.config.planners import PlannerConfig
from spap.config.schema import (
    AggressivenessConfig,
    OnFailure,
    PredictionConfig,
    ScenarioConfig,
    StressConfig,
)
from spap.episode.recording import recording_path
from spap.episode.simulate import simulate_episode
from spap.episode.worker import restart_simulator, worker_simulator
from spap.errors import SimulationError
from spap.planners.base import Planner, build_planner

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ChunkJob:
    """A run of consecutive episode ids for one planner; plain data, pickled to workers."""

    episodes: tuple[int, ...]
    seed: int
    scenario: ScenarioConfig
    planner: PlannerConfig
    prediction: PredictionConfig
    aggressiveness: AggressivenessConfig
    stress: StressConfig = field(default_factory=StressConfig)
    simulator: str = "sumo"
    on_failure: OnFailure = OnFailure.stop


# what a second attempt on a fresh simulator may not meet again
TRANSIENT_ERRORS = (SimulationError,)


def run_chunk(job: ChunkJob, record_dir: Path | None = None) -> list[dict[str, Any]]:
    """Metrics rows of every episode of ``job``, in episode order; with ``record_dir``, each is recorded.

    A simulator failure is retried once on a fresh simulator; anything else that raises is a bug and is
    not retried. An episode that fails is a row ``{"episode", "planner", "failed", "kind", "traceback"}``;
    with ``on_failure=stop`` the chunk ends there (the driver stops the run), with ``carry_on`` it goes on.
    """
    _leave_interrupts_to_the_main_process()
    planner = build_planner(job.planner, job.scenario)
    rows = []
    for episode in job.episodes:
        row = _run_with_retry(job, planner, episode, record_dir)
        rows.append(row)
        if "failed" in row and OnFailure(job.on_failure) is OnFailure.stop:
            break
    return rows


def _run_with_retry(
    job: ChunkJob, planner: Planner, episode: int, record_dir: Path | None
) -> dict[str, Any]:
    """The episode's metrics, or its failure row (libsumo's own exceptions do not pickle: text only)."""
    for attempt in (1, 2):
        try:
            return _run_one(job, planner, episode, record_dir)
        except TRANSIENT_ERRORS as exc:
            log.warning(
                "episode %d of %s: the simulator failed (attempt %d): %s",
                episode,
                job.planner.display_name,
                attempt,
                exc,
            )
            restart_simulator()
            if attempt == 2:
                return _failure(job, episode, exc, "simulator")
        except Exception as exc:
            return _failure(job, episode, exc, "bug")
    raise AssertionError("unreachable: the second attempt returns")


def _failure(job: ChunkJob, episode: int, exc: BaseException, kind: str) -> dict[str, Any]:
    return {
        "episode": episode,
        "planner": job.planner.display_name,
        "failed": f"{type(exc).__name__}: {exc}",
        "kind": kind,
        "traceback": traceback.format_exc().rstrip(),
    }


def _run_one(
    job: ChunkJob, planner: Planner, episode: int, record_dir: Path | None
) -> dict[str, Any]:
    simulator = worker_simulator(job.simulator, job.scenario, job.seed)
    path = None if record_dir is None else recording_path(record_dir, job.planner.name, episode)
    return simulate_episode(job, episode, planner, simulator, record_to=path).metrics


def _leave_interrupts_to_the_main_process() -> None:
    """In a worker process, ignore Ctrl-C: the terminal sends it to every process of the group, and the
    main process stops the workers itself (otherwise each idle worker prints a traceback)."""
    in_worker = multiprocessing.parent_process() is not None
    # dask runs tasks in threads
    if in_worker and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
