"""Fan a sweep's episodes out over worker processes and gather one row per episode."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import pandas as pd
from joblib import Parallel, delayed
from tqdm import tqdm

from spap.config.schema import SweepConfig
from spap.sweep.chunks import ChunkStore
from spap.sweep.tasks import ChunkJob, run_chunk


def chunk_jobs(config: SweepConfig, simulator: str = "sumo", ids: list[int] | None = None) -> list[ChunkJob]:
    """Split episode ids (default 0..episodes-1) into consecutive chunks of ``backend.chunk_episodes``."""
    size = config.backend.chunk_episodes
    ids = list(range(config.episodes)) if ids is None else ids
    return [ChunkJob(episodes=tuple(ids[i:i + size]), seed=config.seed, scenario=config.scenario,
                     planner=config.planner, prediction=config.prediction,
                     aggressiveness=config.aggressiveness, simulator=simulator)
            for i in range(0, len(ids), size)]


def run_sweep(config: SweepConfig, simulator: str = "sumo", progress: bool | None = None,
              store: ChunkStore | None = None, done: set[int] | None = None) -> pd.DataFrame:
    """All episodes of ``config`` with loky workers; rows sorted by episode.

    With ``store``, each finished chunk is written there as it arrives and the episodes in ``done``
    (already in the store) are not run again; the result is then read back from the store.
    """
    done = done or set()
    todo = [k for k in range(config.episodes) if k not in done]
    jobs = chunk_jobs(config, simulator, todo)
    show = config.progress if progress is None else progress
    bar = tqdm(total=config.episodes, initial=len(done), desc=config.planner.display_name, unit="ep",
               file=sys.stderr, disable=not show, dynamic_ncols=True)
    rows: list[dict] = []
    # The backend is always named: inside another pool's worker joblib would otherwise use threads,
    # and libsumo is one simulation per process.
    parallel = Parallel(n_jobs=config.n_jobs, backend="loky", return_as="generator_unordered")
    try:
        for chunk_rows in parallel(delayed(run_chunk)(job) for job in jobs):
            if store is not None:
                store.write(chunk_rows)
            else:
                rows.extend(chunk_rows)
            bar.update(len(chunk_rows))
    finally:
        bar.close()
    if store is not None:
        return store.read_all()
    return pd.DataFrame(rows).sort_values("episode", kind="stable").reset_index(drop=True)


# Columns that are wall times, not simulation results: never compared between runs.
TIMING_COLUMNS = ("plan_time_mean_s", "plan_time_max_s")


def episodes_to_record(config: SweepConfig, episodes: pd.DataFrame) -> list[int]:
    """Episode ids that ``config.record`` selects from a finished sweep."""
    if isinstance(config.record, list):
        return sorted(set(config.record))
    if config.record == "all":
        return episodes["episode"].tolist()
    if config.record == "unsafe":
        return episodes.loc[~episodes["safe"], "episode"].head(config.record_cap).tolist()
    return []


def record_episodes(config: SweepConfig, ids: list[int], directory: Path, expected: pd.DataFrame,
                    simulator: str = "sumo") -> list[Path]:
    """Re-simulate ``ids`` with recording; each must reproduce its sweep row bit for bit."""
    job = chunk_jobs(config, simulator)[0]
    size = config.backend.chunk_episodes
    jobs = [replace(job, episodes=tuple(ids[i:i + size])) for i in range(0, len(ids), size)]
    parallel = Parallel(n_jobs=min(config.n_jobs, len(jobs)), backend="loky")
    rows = [row for chunk in parallel(delayed(run_chunk)(j, directory) for j in jobs) for row in chunk]
    replayed = pd.DataFrame(rows).set_index("episode").drop(columns=list(TIMING_COLUMNS))
    original = expected.set_index("episode").loc[replayed.index].drop(columns=list(TIMING_COLUMNS))
    pd.testing.assert_frame_equal(replayed[original.columns], original, check_exact=True, obj="recorded episodes")
    return [directory / f"{config.planner.name}_ep{k}.rrd" for k in ids]
