"""Fan a sweep's episodes out over worker processes and gather one row per episode."""

from __future__ import annotations

import sys

import pandas as pd
from joblib import Parallel, delayed
from tqdm import tqdm

from spap.config.schema import SweepConfig
from spap.sweep.tasks import ChunkJob, run_chunk


def chunk_jobs(config: SweepConfig, simulator: str = "sumo") -> list[ChunkJob]:
    """Split episode ids 0..episodes-1 into consecutive chunks of ``backend.chunk_episodes``."""
    size = config.backend.chunk_episodes
    ids = range(config.episodes)
    return [ChunkJob(episodes=tuple(ids[i:i + size]), seed=config.seed, scenario=config.scenario,
                     planner=config.planner, prediction=config.prediction,
                     aggressiveness=config.aggressiveness, simulator=simulator)
            for i in range(0, config.episodes, size)]


def run_sweep(config: SweepConfig, simulator: str = "sumo", progress: bool | None = None) -> pd.DataFrame:
    """All episodes of ``config`` with loky workers; rows sorted by episode."""
    jobs = chunk_jobs(config, simulator)
    show = config.progress if progress is None else progress
    bar = tqdm(total=config.episodes, desc=config.planner.display_name, unit="ep", file=sys.stderr,
               disable=not show, dynamic_ncols=True)
    rows: list[dict] = []
    # The backend is always named: inside another pool's worker joblib would otherwise use threads,
    # and libsumo is one simulation per process.
    parallel = Parallel(n_jobs=config.n_jobs, backend="loky", return_as="generator_unordered")
    try:
        for chunk_rows in parallel(delayed(run_chunk)(job) for job in jobs):
            rows.extend(chunk_rows)
            bar.update(len(chunk_rows))
    finally:
        bar.close()
    return pd.DataFrame(rows).sort_values("episode", kind="stable").reset_index(drop=True)
