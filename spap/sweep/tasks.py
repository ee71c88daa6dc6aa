"""Worker side of a sweep: chunks of episodes, each on this process's simulator (reused across chunks)."""

from __future__ import annotations

import logging
import multiprocessing
import signal
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spap.config.planners import PlannerConfig
from spap.config.schema import AggressivenessConfig, PredictionConfig, ScenarioConfig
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
    simulator: str = "sumo"


def run_chunk(job: ChunkJob, record_dir: Path | None = None) -> list[dict[str, Any]]:
    """Metrics rows of every episode of ``job``, in episode order; with ``record_dir``, each is recorded.

    An episode that raises is retried once (with a fresh simulator if the simulator failed); if it fails
    again its row is a failure, ``{"episode", "planner", "failed": <message>}``, and the chunk goes on.
    """
    _leave_interrupts_to_the_main_process()
    planner = build_planner(job.planner, job.scenario)
    rows = []
    for episode in job.episodes:
        for attempt in (1, 2):
            try:
                rows.append(_run_one(job, planner, episode, record_dir))
                break
            except Exception as exc:  # keep the message; libsumo's own exceptions do not pickle
                message = f"{type(exc).__name__}: {exc}"
                log.warning("episode %d of %s failed (attempt %d): %s", episode, job.planner.display_name, attempt,
                            message)
                if isinstance(exc, SimulationError):
                    restart_simulator()
                if attempt == 2:
                    rows.append({"episode": episode, "planner": job.planner.display_name,
                                 "failed": f"failed twice, last: {message}"})
    return rows


def _run_one(job: ChunkJob, planner: Planner, episode: int, record_dir: Path | None) -> dict[str, Any]:
    simulator = worker_simulator(job.simulator, job.scenario, job.seed)
    path = None if record_dir is None else recording_path(record_dir, job.planner.name, episode)
    return simulate_episode(job, episode, planner, simulator, record_to=path).metrics


def _leave_interrupts_to_the_main_process() -> None:
    """In a worker process, ignore Ctrl-C: the terminal sends it to every process of the group, and the
    main process stops the workers itself (otherwise each idle worker prints a traceback)."""
    in_worker = multiprocessing.parent_process() is not None
    if in_worker and threading.current_thread() is threading.main_thread():  # dask runs tasks in threads
        signal.signal(signal.SIGINT, signal.SIG_IGN)
