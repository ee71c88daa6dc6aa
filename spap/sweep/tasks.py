"""Worker side of a sweep: one simulator per process, reused across every chunk it runs."""

from __future__ import annotations

import multiprocessing
import signal
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from spap.config.schema import AggressivenessConfig, PlannerConfig, PredictionConfig, ScenarioConfig
from spap.episode import make_context, run_episode
from spap.errors import SimulationError
from spap.planners.base import build_planner
from spap.recording import EpisodeRecorder
from spap.scenario.spec import sample_episode
from spap.sim.base import Simulator
from spap.sim.sumo import make_simulator

_SIMULATOR: Simulator | None = None
_SIMULATOR_KEY: tuple[Any, ...] | None = None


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


def worker_simulator(name: str, scenario: ScenarioConfig, seed: int) -> Simulator:
    """This process's simulator, started once; restarted only if the physics settings change."""
    global _SIMULATOR, _SIMULATOR_KEY
    key = (name, scenario.step_s, scenario.vehicle_length_m, seed)
    if _SIMULATOR is None or _SIMULATOR_KEY != key:
        if _SIMULATOR is not None:
            _SIMULATOR.close()
        _SIMULATOR = make_simulator(name, scenario, seed=seed)
        _SIMULATOR.start()
        _SIMULATOR_KEY = key
    return _SIMULATOR


def recording_path(directory: Path, planner_name: str, episode: int) -> Path:
    """``directory/<planner>_ep<K>.rrd`` (planner config name, e.g. spap_agg)."""
    return Path(directory) / f"{planner_name}_ep{episode}.rrd"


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
                if isinstance(exc, SimulationError):
                    _restart_simulator()
                if attempt == 2:
                    rows.append({"episode": episode, "planner": job.planner.display_name,
                                 "failed": f"failed twice, last: {message}"})
    return rows


def _run_one(job: ChunkJob, planner: Any, episode: int, record_dir: Path | None) -> dict[str, Any]:
    simulator = worker_simulator(job.simulator, job.scenario, job.seed)
    spec = sample_episode(job.seed, episode, job.scenario, job.aggressiveness)
    context = make_context(spec, planner, job.scenario, job.prediction, job.aggressiveness)
    if record_dir is None:
        return run_episode(spec, planner, simulator, job.scenario, context).metrics
    path = recording_path(record_dir, job.planner.name, episode)
    with EpisodeRecorder(path, spec, job.planner.display_name, job.scenario) as recorder:
        return run_episode(spec, planner, simulator, job.scenario, context, on_step=recorder.on_step).metrics


def _leave_interrupts_to_the_main_process() -> None:
    """In a worker process, ignore Ctrl-C: the terminal sends it to every process of the group, and the
    main process stops the workers itself (otherwise each idle worker prints a traceback)."""
    in_worker = multiprocessing.parent_process() is not None
    if in_worker and threading.current_thread() is threading.main_thread():  # dask runs tasks in threads
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _restart_simulator() -> None:
    """Drop this process's simulator; the next episode starts a fresh one."""
    global _SIMULATOR, _SIMULATOR_KEY
    if _SIMULATOR is not None:
        try:
            _SIMULATOR.close()
        except Exception:  # a broken simulation may fail to close; it is replaced either way
            pass
    _SIMULATOR, _SIMULATOR_KEY = None, None
