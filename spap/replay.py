"""Re-simulate one episode of a finished run, bit for bit, with a rerun recording.

    python -m pipelines.replay run=DIR episode=K [planner=spap] hydra.run.dir=OUT
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import MISSING, DictConfig, OmegaConf

from spap.config.load import sweep_config_from_saved
from spap.episode import make_context, run_episode
from spap.errors import UserError
from spap.planners.base import build_planner
from spap.recording import EpisodeRecorder
from spap.scenario.spec import sample_episode
from spap.sweep.outputs import atomic_write_text
from spap.sweep.runner import TIMING_COLUMNS
from spap.sweep.tasks import recording_path, worker_simulator


@dataclass
class ReplayConfig:
    """Top-level config of ``python -m pipelines.replay``."""

    run: str = MISSING  # a finished run directory (its .hydra/config.yaml and episodes.parquet)
    episode: int = MISSING  # episode id K
    planner: Any = None  # planner=NAME selects conf/planner/NAME.yaml; only its name is used


def replay_schema(cfg: DictConfig) -> ReplayConfig:
    """The typed replay config; ``planner`` (a planner group node when given) becomes its name."""
    node = cfg.get("planner")
    name = OmegaConf.select(node, "name") if OmegaConf.is_config(node) else node
    cfg = cfg.copy()
    cfg.planner = name
    return OmegaConf.to_object(cfg)


def _row(run_dir: Path, episode: int, display_name: str) -> pd.Series:
    table = run_dir / "episodes.parquet"
    if not table.is_file():
        raise UserError(f"run={str(run_dir)!r} is not allowed: expected a finished run directory with "
                        f"episodes.parquet (none found)")
    episodes = pd.read_parquet(table)
    rows = episodes[(episodes["episode"] == episode) & (episodes["planner"] == display_name)]
    if rows.empty:
        ids = episodes.loc[episodes["planner"] == display_name, "episode"]
        raise UserError(f"episode={episode} is not allowed: expected an episode id of run {run_dir} "
                        f"({ids.min()}..{ids.max()})")
    return rows.iloc[0]


def run(config: ReplayConfig, out_dir: Path) -> dict[str, Any]:
    """Replay, write ``<planner>_ep<K>.rrd`` and ``episode.json`` to ``out_dir``; return the metrics."""
    run_dir = Path(config.run)
    if not run_dir.is_dir():
        raise UserError(f"run={config.run!r} is not allowed: expected an existing run directory")
    sweep = sweep_config_from_saved(run_dir)
    if config.planner is not None and config.planner != sweep.planner.name:
        raise UserError(f"planner={config.planner!r} is not allowed: run {run_dir} ran {sweep.planner.name!r}")
    row = _row(run_dir, config.episode, sweep.planner.display_name)
    spec = sample_episode(sweep.seed, config.episode, sweep.scenario, sweep.aggressiveness)
    planner = build_planner(sweep.planner, sweep.scenario)
    context = make_context(spec, planner, sweep.scenario, sweep.prediction, sweep.aggressiveness)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = recording_path(out_dir, sweep.planner.name, config.episode)
    with EpisodeRecorder(path, spec, sweep.planner.display_name, sweep.scenario) as recorder:
        result = run_episode(spec, planner, worker_simulator("sumo", sweep.scenario, sweep.seed), sweep.scenario,
                             context, on_step=recorder.on_step)
    metrics = result.metrics
    portable = {k: None if isinstance(v, float) and np.isnan(v) else v for k, v in metrics.items()}  # NaN -> null
    atomic_write_text(out_dir / "episode.json", json.dumps(portable, indent=2, default=_json_default,
                                                           allow_nan=False) + "\n")
    differing = [k for k in row.index if k not in TIMING_COLUMNS and not _same(row[k], metrics.get(k))]
    if differing:
        raise RuntimeError(f"replay of episode {config.episode} differs from the run in {differing}: "
                           "the simulation is not deterministic")
    print(f"episode {config.episode} of {run_dir} replayed: safe={metrics['safe']}, "
          f"average speed {metrics['average_speed']:.2f} m/s, identical to the run's row")
    print(f"open it with: rerun {path}", file=sys.stderr)
    return metrics


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and np.isnan(a):
        return isinstance(b, float) and np.isnan(b)
    return bool(a == b)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")
