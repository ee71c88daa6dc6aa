"""Fan a sweep's episodes out over worker processes and gather one row per episode."""

from __future__ import annotations

import logging
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from tqdm import tqdm

from spap.config.pipelines import SweepConfig
from spap.config.schema import BackendKind, OnFailure
from spap.episode.recording import recording_path
from spap.episode.simulate import check_reproduced
from spap.errors import BackendError, EpisodeFailed, SimulationError, StorageError, UserError
from spap.sweep.chunks import ChunkStore
from spap.sweep.outputs import SUMMARY_INPUT_COLUMNS
from spap.sweep.tasks import ChunkJob, run_chunk

log = logging.getLogger(__name__)


def chunk_jobs(
    config: SweepConfig,
    simulator: str = "sumo",
    ids: Sequence[int] | np.ndarray | None = None,
    size: int | None = None,
) -> Iterator[ChunkJob]:
    """Split episode ids (default 0..episodes-1) into consecutive chunks of ``size`` (default
    ``backend.chunk_episodes``), one job at a time (a 100,000-episode sweep's jobs are made as the workers take
    them, not held)."""
    size = config.backend.chunk_episodes if size is None else size
    ids = range(config.episodes) if ids is None else ids
    for i in range(0, len(ids), size):
        yield ChunkJob(
            episodes=tuple(int(k) for k in ids[i : i + size]),
            seed=config.seed,
            scenario=config.scenario,
            planner=config.planner,
            prediction=config.prediction,
            aggressiveness=config.aggressiveness,
            stress=config.stress,
            simulator=simulator,
            on_failure=config.on_failure,
        )


RunJobs = Callable[[Iterator[ChunkJob]], Iterator[list[dict[str, Any]]]]


def _security(backend: Any) -> Any:
    """dask's TLS settings for a ``tls://`` address (encryption required, the client's own certificate), else
    None (dask's configuration decides)."""
    if backend.tls_ca_file is None:
        return None
    from distributed.security import Security

    return Security(
        tls_ca_file=backend.tls_ca_file,
        tls_client_cert=backend.tls_cert_file,
        tls_client_key=backend.tls_key_file,
        require_encryption=True,
    )


@contextmanager
def executor(config: SweepConfig) -> Iterator[RunJobs]:
    """Connect to the configured backend; yields a function giving each job's rows as it finishes.

    loky: ``n_jobs`` processes on this machine. dask: the cluster at ``backend.address``, or a
    LocalCluster on 127.0.0.1 of ``n_jobs`` one-thread worker processes (libsumo is one
    simulation per process). Connection errors are user errors, raised before any work starts.
    """
    if BackendKind(config.backend.name) is not BackendKind.dask:
        # The backend is always named: inside another pool's worker joblib would otherwise use threads.
        parallel = Parallel(n_jobs=config.n_jobs, backend="loky", return_as="generator_unordered")
        yield lambda jobs: iter(parallel(delayed(run_chunk)(job) for job in jobs))
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise UserError(
            "backend=dask is not allowed: dask.distributed is not installed "
            "(pip install -e '.[dask]')"
        ) from None
    cluster = None
    if config.backend.address is None:
        cluster = LocalCluster(
            n_workers=config.n_jobs,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        client = Client(cluster)
    else:
        try:
            client = Client(
                config.backend.address,
                timeout=config.backend.connect_timeout_s,
                security=_security(config.backend),
            )
        except OSError as exc:
            raise UserError(
                f"backend.address={config.backend.address!r} is not allowed: no dask scheduler "
                f"answers there ({exc})"
            ) from None
    try:
        where = config.backend.address or "the local cluster"
        yield lambda jobs: _dask_results(client, jobs, config.backend.no_worker_timeout_s, where)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


DASK_POLL_S = 1.0  # [s] how often a dask sweep looks for finished chunks and for live workers


def _dask_results(
    client: Any, jobs: Iterator[ChunkJob], no_worker_timeout_s: float, where: str
) -> Iterator[list[dict[str, Any]]]:
    """Each job's rows as it finishes. A worker lost mid-task is dask's to handle (it runs the task again
    elsewhere); with no worker at all for ``no_worker_timeout_s`` the sweep stops (BackendError)."""
    from dask.distributed import wait

    pending = set(client.map(run_chunk, list(jobs), pure=False))
    alone_since: float | None = None
    while pending:
        try:
            done, pending = wait(pending, timeout=DASK_POLL_S, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        gathered = False
        for future in done:
            try:
                rows = future.result(timeout=DASK_POLL_S)
            # its result was lost with its worker: dask runs it again once it can
            except TimeoutError:
                pending.add(future)
                continue
            gathered = True
            yield rows
        if gathered or client.scheduler_info()["workers"]:
            alone_since = None
            continue
        alone_since = time.monotonic() if alone_since is None else alone_since
        if time.monotonic() - alone_since > no_worker_timeout_s:
            # The gathers of results lost with the workers end when the client closes, and asyncio would log
            # each as "Task exception was never retrieved" with dask's traceback: not the user's to read.
            logging.getLogger("asyncio").setLevel(logging.CRITICAL)
            raise BackendError(
                f"no dask worker has been connected to {where} for "
                f"{no_worker_timeout_s:g} s (backend.no_worker_timeout_s): start workers there"
            )


def _worker_death_errors(backend: BackendKind) -> tuple[type[BaseException], ...]:
    """What a backend raises when the processes running its tasks die: loky's, or dask's after it has
    given up running a task again elsewhere (dask imported only for dask: it costs the driver memory)."""
    from joblib.externals.loky.process_executor import TerminatedWorkerError

    if backend is not BackendKind.dask:
        return (TerminatedWorkerError,)
    try:
        from distributed import KilledWorker
    except ImportError:  # executor() says so to the user
        return (TerminatedWorkerError,)
    return (TerminatedWorkerError, KilledWorker)


WORKER_DEATH_RETRIES = 2  # times the unfinished chunks are re-run after a worker process died


def run_sweep(
    config: SweepConfig,
    simulator: str = "sumo",
    progress: bool | None = None,
    store: ChunkStore | None = None,
    done: set[int] | None = None,
    failures: list[dict[str, Any]] | None = None,
) -> pd.DataFrame:
    """All episodes of ``config`` on the configured backend; rows sorted by episode.

    With ``store``, each finished chunk is written there as it arrives and the episodes in ``done``
    (already in the store) are not run again; only the summary's columns are then read back from the store
    (``SUMMARY_INPUT_COLUMNS``: the whole table never has to be in memory). A failed episode (code that
    raised, or SUMO failing twice) stops the sweep (``EpisodeFailed``, ``SimulationError``) or, with
    ``on_failure=carry_on``, is left out and appended to ``failures``. If a worker process dies, the
    chunks not yet finished are run again on fresh workers.
    """
    worker_died = _worker_death_errors(BackendKind(config.backend.name))
    # by episode id (a set of 100,000 ids costs ~7 MB)
    finished = np.zeros(config.episodes, dtype=bool)
    finished[list(done or ())] = True
    show = config.progress if progress is None else progress
    rows: list[dict] = []
    failed: list[dict[str, Any]] = []
    bar = None
    try:
        for attempt in range(WORKER_DEATH_RETRIES + 1):
            jobs = chunk_jobs(config, simulator, np.flatnonzero(~finished))
            try:
                # connect first: a bad backend fails before the bar shows; a sweep stopped at a failed
                # episode cancels the chunks still out, which joblib would warn about
                with executor(config) as run_jobs, warnings.catch_warnings():
                    warnings.filterwarnings("ignore", ".*input task iterator", UserWarning)
                    if bar is None:
                        bar = tqdm(
                            total=config.episodes,
                            initial=int(finished.sum()),
                            desc=config.planner.display_name,
                            unit="ep",
                            file=sys.stderr,
                            disable=not show,
                            dynamic_ncols=True,
                        )
                    for chunk_rows in run_jobs(jobs):
                        good = [row for row in chunk_rows if "failed" not in row]
                        bad = [row for row in chunk_rows if "failed" in row]
                        if store is not None:
                            try:
                                store.write(good)
                            except OSError as exc:  # no space, a quota, a folder gone read-only
                                raise StorageError(
                                    f"cannot write results in {store.directory}: "
                                    f"{exc.strerror or exc}"
                                ) from None
                        else:
                            rows.extend(good)
                        failed.extend(bad)
                        if bad and OnFailure(config.on_failure) is OnFailure.stop:
                            raise _stopped_by(bad[0])
                        finished[[row["episode"] for row in chunk_rows]] = True
                        bar.update(len(chunk_rows))
                break
            except worker_died as exc:
                if attempt == WORKER_DEATH_RETRIES:
                    first_line = (
                        str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                    )
                    raise BackendError(
                        f"worker processes died {attempt + 1} times, the last: {first_line}"
                    ) from None
                log.warning(
                    "a worker process died; running the %d unfinished episodes again on fresh workers",
                    config.episodes - int(finished.sum()),
                )
    finally:
        if bar is not None:
            bar.close()
    if failures is not None:
        failures.extend(sorted(failed, key=lambda row: row["episode"]))
    if store is not None:
        return store.read(SUMMARY_INPUT_COLUMNS)
    return pd.DataFrame(rows).sort_values("episode", kind="stable").reset_index(drop=True)


def _stopped_by(row: dict[str, Any]) -> Exception:
    """The error that stops a sweep at failed ``row``; the traceback is logged here, once."""
    where = f"{row['planner']} on episode {row['episode']}"
    carry_on = "on_failure=carry_on records failed episodes and goes on (no claim then holds)"
    if row["kind"] == "simulator":
        return SimulationError(f"SUMO failed twice running {where}: {row['failed']}; {carry_on}")
    log.error("%s raised; its traceback:\n%s", where, row["traceback"])
    return EpisodeFailed(
        f"{where} raised {row['failed']} (a bug in the planner or a kernel: traceback above); "
        f"{carry_on}"
    )


def episodes_to_record(config: SweepConfig, episodes: pd.DataFrame) -> list[int]:
    """Episode ids that ``config.record`` selects from a finished sweep."""
    if isinstance(config.record, list):
        return sorted(set(config.record))
    if config.record == "all":
        return episodes["episode"].tolist()
    if config.record == "unsafe":
        return episodes.loc[~episodes["safe"], "episode"].head(config.record_cap).tolist()
    return []


def recording_jobs(config: SweepConfig, ids: list[int], simulator: str = "sumo") -> list[ChunkJob]:
    """``ids`` spread evenly over ``n_jobs`` workers in chunks of at most ``backend.chunk_episodes`` (a recording
    costs ~0.1 s: even a few are worth both cores)."""
    per_worker = max(1, math.ceil(len(ids) / config.n_jobs))
    size = min(per_worker, config.backend.chunk_episodes)
    return list(chunk_jobs(config, simulator, ids, size=size))


def record_episodes(
    config: SweepConfig,
    ids: list[int],
    directory: Path,
    expected: pd.DataFrame,
    simulator: str = "sumo",
) -> list[Path]:
    """Re-simulate ``ids`` with recording (``recording_jobs``); each must reproduce its row of ``expected``
    (full rows) bit for bit."""
    jobs = recording_jobs(config, ids, simulator)
    parallel = Parallel(n_jobs=min(config.n_jobs, len(jobs)), backend="loky")
    replayed = {
        row["episode"]: row
        for chunk in parallel(delayed(run_chunk)(j, directory) for j in jobs)
        for row in chunk
    }
    for row in expected.set_index("episode", drop=False).loc[ids].to_dict("records"):
        check_reproduced(row, replayed[row["episode"]])
    return [recording_path(directory, config.planner.name, k) for k in ids]
