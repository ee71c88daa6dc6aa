"""Re-simulate one episode of a finished run, bit for bit, with a rerun recording.

    python -m pipelines.replay run=DIR episode=K [planner=spap] hydra.run.dir=OUT
    python -m pipelines.replay run=DIR episode=K planners=[spap,mpc_agg] hydra.run.dir=OUT

With ``planners``, DIR is an experiment run (each planner's row in ``DIR/rows/<planner>``, or a Fig. 2
point ``DIR/rows/p1_0.400``) or a folder of sweeps (``DIR/<planner>``) that share a seed: every named
planner is re-simulated on episode K into one recording, on one timeline (``PairedRecording``).
An experiment's folder with ``planner=NAME`` replays that row; with neither, every row together.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path
from typing import Any, cast

import numpy as np
from omegaconf import DictConfig, OmegaConf

from spap.config.pipelines import ReplayConfig
from spap.episode.recording import PairedRecording, recording_path
from spap.episode.simulate import check_reproduced, simulate_episode
from spap.episode.worker import worker_simulator
from spap.errors import UserError
from spap.planners.base import build_planner
from spap.scenario.spec import sample_episode
from spap.sweep.manifest import build_manifest, plain_config, run_start
from spap.sweep.outputs import atomic_write_text, write_json
from spap.sweep.saved import read_episodes, sweep_config_from_saved

log = logging.getLogger(__name__)


def replay_schema(cfg: DictConfig) -> ReplayConfig:
    """The typed replay config; ``planner`` (a planner group node when given) becomes its name."""
    node = cfg.get("planner")
    name = OmegaConf.select(node, "name") if OmegaConf.is_config(node) else node
    cfg = cfg.copy()
    cfg.planner = name
    return cast(ReplayConfig, OmegaConf.to_object(cfg))


def _row(run_dir: Path, episode: int, display_name: str) -> dict[str, Any]:
    episodes = read_episodes(run_dir)
    rows = episodes[(episodes["episode"] == episode) & (episodes["planner"] == display_name)]
    if rows.empty:
        ids = episodes.loc[episodes["planner"] == display_name, "episode"]
        raise UserError(
            f"episode={episode} is not allowed: expected an episode id of run {run_dir} "
            f"({ids.min()}..{ids.max()})"
        )
    return rows.iloc[0].to_dict()


def _row_dir(run_dir: Path, planner: str) -> Path:
    """The run of ``planner`` (config name) inside ``run_dir``."""
    for candidate in (run_dir / "rows" / planner, run_dir / planner):
        if (candidate / "manifest.json").is_file():
            return candidate
    found = sorted(
        p.parent.name
        for p in [*run_dir.glob("rows/*/manifest.json"), *run_dir.glob("*/manifest.json")]
    )
    raise UserError(
        f"planners={planner!r} is not allowed: run {run_dir} has no run of planner {planner!r} "
        f"(in rows/NAME or NAME: {', '.join(found) or 'none'})"
    )


def run_paired(config: ReplayConfig, out_dir: Path) -> dict[str, Any]:
    """Every planner of ``config.planners`` on episode K, in one recording ``paired_<a>_<b>_ep<K>.rrd``, and
    ``episode.json`` with each planner's metrics (each identical to its row); returns them by table name."""
    run_dir = Path(config.run)
    if config.planner is not None:
        raise UserError(
            f"planner={config.planner!r} is not allowed: with planners=[...] (a paired replay) give no "
            "planner"
        )
    if len(set(config.planners)) != len(config.planners) or len(config.planners) < 2:
        raise UserError(
            f"planners={list(config.planners)} is not allowed: expected two or more different planners"
        )
    dirs = [_row_dir(run_dir, name) for name in config.planners]
    sweeps = [sweep_config_from_saved(d) for d in dirs]
    specs = [
        sample_episode(s.seed, config.episode, s.scenario, s.aggressiveness, s.stress)
        for s in sweeps
    ]
    if any(spec != specs[0] for spec in specs[1:]):
        raise UserError(
            f"planners={list(config.planners)} is not allowed: their runs in {run_dir} do not share "
            f"episode {config.episode} (another seed, scenario or population of S drivers)"
        )
    rows = [_row(d, config.episode, s.planner.display_name) for d, s in zip(dirs, sweeps)]
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"paired_{'_'.join(config.planners)}_ep{config.episode}.rrd"
    tracks = [(s.planner.name, s.planner.display_name) for s in sweeps]
    results: dict[str, Any] = {}
    with PairedRecording(path, specs[0], tracks, sweeps[0].scenario) as recording:
        for index, (sweep, row) in enumerate(zip(sweeps, rows)):
            planner = build_planner(sweep.planner, sweep.scenario)
            recorder = recording.track(index, sweep.stress)
            simulator = worker_simulator("sumo", sweep.scenario, sweep.seed)
            metrics = simulate_episode(
                sweep, config.episode, planner, simulator, on_step=recorder.on_step
            ).metrics
            check_reproduced(row, metrics)
            results[sweep.planner.display_name] = metrics
    portable = {name: _portable(m) for name, m in results.items()}
    atomic_write_text(
        out_dir / "episode.json",
        json.dumps(
            {"episode": config.episode, "planners": portable},
            indent=2,
            default=_json_default,
            allow_nan=False,
        )
        + "\n",
    )
    first = next(iter(results))
    for name, m in results.items():
        versus = (
            ""
            if name == first
            else f" ({m['average_speed'] - results[first]['average_speed']:+.2f} vs {first})"
        )
        log.info(
            "%s: safe=%s, average speed %.2f m/s%s, final %.2f m/s, identical to its row",
            name,
            m["safe"],
            m["average_speed"],
            versus,
            m["final_speed"],
        )
    log.info("open it with: rerun %s", path)
    return results


def _experiment_row(config: ReplayConfig, run_dir: Path) -> ReplayConfig:
    """What a replay of an experiment's folder means: ``planner=NAME`` its row ``rows/NAME``; no planner,
    every row on the episode in one paired recording. Fig. 2's rows are points (``rows/p1_0.400``): one of
    them is the run to give."""
    rows = sorted(p.parent.name for p in run_dir.glob("rows/*/manifest.json"))
    points = sorted(p.parent.parent.name for p in run_dir.glob("rows/*/*/manifest.json"))
    if config.planner is not None:
        if config.planner in rows:
            return dataclasses.replace(config, run=str(run_dir / "rows" / config.planner))
        where = (
            f"its rows are {', '.join(rows)}"
            if rows
            else f"its rows are points: give run={run_dir}/rows/POINT with POINT one of "
            + ", ".join(sorted(set(points)))
        )
        raise UserError(
            f"planner={config.planner!r} is not allowed: run {run_dir} is an experiment; {where}"
        )
    if len(rows) < 2:
        raise UserError(
            f"run={str(run_dir)!r} is not allowed without planner=NAME: an experiment folder replays its rows "
            "together, and "
            + (
                f"its rows are points: give run={run_dir}/rows/POINT (POINT one of "
                f"{', '.join(sorted(set(points)))})"
                if points
                else f"it has {len(rows)} row(s) ({', '.join(rows) or 'none'})"
            )
        )
    return dataclasses.replace(config, planners=rows)


def run(config: ReplayConfig, out_dir: Path) -> dict[str, Any]:
    """Replay, write ``<planner>_ep<K>.rrd`` and ``episode.json`` to ``out_dir``; return the metrics."""
    run_dir = Path(config.run)
    if not run_dir.is_dir():
        raise UserError(f"run={config.run!r} is not allowed: expected an existing run directory")
    if config.planners:
        return run_paired(config, out_dir)
    if (run_dir / "rows").is_dir():  # an experiment's folder
        return run(_experiment_row(config, run_dir), out_dir)
    sweep = sweep_config_from_saved(run_dir)
    if config.planner is not None and config.planner != sweep.planner.name:
        raise UserError(
            f"planner={config.planner!r} is not allowed: run {run_dir} ran {sweep.planner.name!r}"
        )
    row = _row(run_dir, config.episode, sweep.planner.display_name)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = recording_path(out_dir, sweep.planner.name, config.episode)
    planner = build_planner(sweep.planner, sweep.scenario)
    metrics = simulate_episode(
        sweep,
        config.episode,
        planner,
        worker_simulator("sumo", sweep.scenario, sweep.seed),
        record_to=path,
    ).metrics
    portable = _portable(metrics)
    atomic_write_text(
        out_dir / "episode.json",
        json.dumps(portable, indent=2, default=_json_default, allow_nan=False) + "\n",
    )
    check_reproduced(row, metrics)
    log.info(
        "episode %d of %s replayed: safe=%s, average speed %.2f m/s, identical to the run's row",
        config.episode,
        run_dir,
        metrics["safe"],
        metrics["average_speed"],
    )
    log.info("open it with: rerun %s", path)
    return metrics


def job(cfg: DictConfig, out_dir: Path, overrides: list[str]) -> dict[str, Any]:
    """``python -m pipelines.replay``: the replay, then a manifest.json (what was replayed, from where, on which
    code and machine) beside its recording."""
    start = run_start()
    config = replay_schema(cfg)
    results = run(config, out_dir)
    write_json(
        Path(out_dir) / "manifest.json",
        build_manifest(
            "replay",
            plain_config(cfg),
            overrides,
            start,
            source_run=str(config.run),
            episode=config.episode,
        ),
    )
    return results


def _portable(metrics: dict[str, Any]) -> dict[str, Any]:
    """An episode's metrics for JSON: NaN becomes null."""
    return {k: None if isinstance(v, float) and np.isnan(v) else v for k, v in metrics.items()}


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")
