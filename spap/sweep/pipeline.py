"""The sweep pipeline as a plain function: ``run(cfg, run_dir)`` (tests call it directly)."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from omegaconf import DictConfig, OmegaConf

from spap.cli import to_schema
from spap.planners.base import build_planner
from spap.config.schema import SweepConfig
from spap.manifest import build_manifest, run_start
from spap.sweep.outputs import atomic_write_parquet, atomic_write_text, format_summary, summarise, write_json
from spap.sweep.chunks import ChunkStore
from spap.sweep.runner import episodes_to_record, record_episodes, run_sweep


def validate(cfg: DictConfig) -> SweepConfig:
    """The typed config, with the checks that span groups (a planner built against the scenario)."""
    config: SweepConfig = to_schema(cfg)
    build_planner(config.planner, config.scenario)
    return config


def run(cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None, simulator: str = "sumo",
        resume_command: str | None = None) -> Path:
    """Simulate every episode of ``cfg``'s planner; write episodes.parquet, summary.csv, manifest.json.

    ``resume_command``: what to tell the user to run after Ctrl-C (default: this sweep with resume=true).
    """
    config = validate(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    start = run_start()
    resolved = OmegaConf.to_container(cfg, resolve=True)
    store = ChunkStore(run_dir)
    done = store.open(resolved, config.resume)
    if done:
        print(f"resuming: {len(done)} of {config.episodes} episodes already done in {store.directory}", file=sys.stderr)
    failures: list[dict] = []
    try:
        episodes = run_sweep(config, simulator=simulator, store=store, done=done, failures=failures)
    except KeyboardInterrupt:
        saved = sum(1 for _ in store.files())
        command = resume_command or (f"python -m pipelines.sweep {' '.join(overrides or [])} resume=true "
                                     f"hydra.run.dir={run_dir}")
        print(f"\ninterrupted: {saved} finished chunk(s) are saved in {store.directory}; finish the run with\n"
              f"  {command}", file=sys.stderr)
        sys.exit(130)
    recorded = episodes_to_record(config, episodes)
    if recorded:
        record_episodes(config, recorded, run_dir / "recordings", episodes, simulator)
    summary = summarise(episodes)
    summary["failed_episodes"] = len(failures)
    atomic_write_parquet(run_dir / "episodes.parquet", episodes)
    atomic_write_text(run_dir / "summary.csv", summary.to_csv(index=False))
    if failures:
        atomic_write_text(run_dir / "failures.csv", pd.DataFrame(failures).to_csv(index=False))
    store.remove()
    manifest = build_manifest("sweep", resolved, overrides or [], start, n_jobs=config.n_jobs, episodes=config.episodes,
                              simulator=simulator, recorded_episodes=recorded,
                              failed_episodes=[f["episode"] for f in failures])
    write_json(run_dir / "manifest.json", manifest)
    print(format_summary(summary))
    if failures:
        print(f"{len(failures)} episode(s) failed twice and are left out: see {run_dir / 'failures.csv'}",
              file=sys.stderr)
    if recorded:
        print(f"{len(recorded)} recording(s) in {run_dir / 'recordings'}; open one with: rerun FILE.rrd", file=sys.stderr)
    print(f"results in {run_dir}", file=sys.stderr)
    return run_dir
