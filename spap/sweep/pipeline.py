"""The sweep pipeline as a plain function: ``run(cfg, run_dir)`` (tests call it directly)."""

from __future__ import annotations

import logging
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig

from spap.config.pipelines import SweepConfig
from spap.config.typed import plain, to_schema
from spap.errors import RunFailed, StorageError
from spap.planners.base import build_planner
from spap.prediction.model import prediction_class
from spap.sweep.chunks import ChunkStore
from spap.sweep.lock import RunLock
from spap.sweep.manifest import build_manifest, run_start
from spap.sweep.outputs import (
    FAILURE_COLUMNS,
    FAILURES_FILE,
    atomic_write_text,
    format_summary,
    summarise,
    write_json,
)
from spap.sweep.preflight import preflight
from spap.sweep.runner import episodes_to_record, record_episodes, run_sweep

log = logging.getLogger(__name__)


def validate(cfg: DictConfig) -> SweepConfig:
    """The typed config, with the checks that span groups (a planner built against the scenario) and the classes
    the configs name."""
    config: SweepConfig = to_schema(cfg)
    build_planner(config.planner, config.scenario)
    prediction_class(config.prediction._target_)
    return config


def run(
    cfg: DictConfig,
    run_dir: Path,
    overrides: list[str] | None = None,
    simulator: str = "sumo",
    resume_command: str | None = None,
) -> Path:
    """Simulate every episode of ``cfg``'s planner; write episodes.parquet, summary.csv, manifest.json.

    ``resume_command``: what to tell the user to run after Ctrl-C or when worker processes keep dying
    (default: this sweep with resume=true); the KeyboardInterrupt or RunFailed is then raised again.
    """
    config = validate(cfg)
    preflight(config, 0)
    with RunLock(Path(run_dir), "sweep"):
        return _run(cfg, config, Path(run_dir), overrides, simulator, resume_command)


def _run(
    cfg: DictConfig,
    config: SweepConfig,
    run_dir: Path,
    overrides: list[str] | None,
    simulator: str,
    resume_command: str | None,
) -> Path:
    start = run_start()
    resolved = plain(cfg)
    store = ChunkStore(run_dir)
    done = store.open(resolved, config.resume)
    if done:
        log.info(
            "resuming: %d of %d episodes already done in %s",
            len(done),
            config.episodes,
            store.directory,
        )
    failures: list[dict] = []
    try:
        episodes = run_sweep(config, simulator=simulator, store=store, done=done, failures=failures)
    except (KeyboardInterrupt, RunFailed) as exc:
        saved = sum(1 for _ in store.files())
        command = resume_command or (
            f"python -m pipelines.sweep {' '.join(overrides or [])} resume=true "
            f"hydra.run.dir={run_dir}"
        )
        log.warning(
            "%s: %d finished chunk(s) are saved in %s; finish the run with\n  %s",
            "interrupted" if isinstance(exc, KeyboardInterrupt) else "stopped",
            saved,
            store.directory,
            command,
        )
        raise
    recorded = episodes_to_record(config, episodes)  # ``episodes``: only the summary's columns
    if recorded:
        record_episodes(
            config, recorded, run_dir / "recordings", store.read(episodes=recorded), simulator
        )
    failed = pd.DataFrame(failures, columns=FAILURE_COLUMNS)
    summary = summarise(episodes, failed)
    try:
        store.write_merged(run_dir / "episodes.parquet")
        atomic_write_text(run_dir / "summary.csv", summary.to_csv(index=False))
        if failures:
            atomic_write_text(run_dir / FAILURES_FILE, failed.to_csv(index=False))
        else:  # a resumed run's failures of an earlier attempt were run again
            (run_dir / FAILURES_FILE).unlink(missing_ok=True)
    except OSError as exc:  # every episode is still in the chunks, which a resume reads back
        raise StorageError(
            f"cannot write the results in {run_dir}: {exc.strerror or exc}; every episode is "
            f"kept in {store.directory}: free space there, then run the same command with "
            "resume=true"
        ) from None
    store.remove()
    manifest = build_manifest(
        "sweep",
        resolved,
        overrides or [],
        start,
        n_jobs=config.n_jobs,
        episodes=config.episodes,
        simulator=simulator,
        recorded_episodes=recorded,
        failed_episodes=[f["episode"] for f in failures],
    )
    write_json(run_dir / "manifest.json", manifest)
    log.info("%s", format_summary(summary))
    if failures:
        log.warning(
            "%d episode(s) failed and are left out of every statistic (on_failure=carry_on); no claim holds "
            "over this run: see %s",
            len(failures),
            run_dir / FAILURES_FILE,
        )
    clipped = int(summary.get("accel_clipped_episodes", pd.Series([0])).sum())
    if clipped:
        log.warning(
            "%s asked for an acceleration outside [%g, %g] m/s^2 in %d episode(s): clipped to it, counted "
            "per episode in episodes.parquet's accel_clipped_steps",
            config.planner.display_name,
            config.scenario.ego_accel_min_mps2,
            config.scenario.ego_accel_max_mps2,
            clipped,
        )
    if recorded:
        log.info(
            "%d recording(s) in %s; open one with: rerun FILE.rrd",
            len(recorded),
            run_dir / "recordings",
        )
    log.info("results in %s", run_dir)
    return run_dir
