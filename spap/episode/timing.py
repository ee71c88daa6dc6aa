"""Timing of planners in one process: every decision and every episode, on the same episodes for every
config, interleaved so that a slow spell of a shared machine hits every config alike (bench, Table II)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

from spap.config.pipelines import SweepConfig
from spap.episode.simulate import simulate_episode
from spap.episode.worker import worker_simulator
from spap.planners.base import Planner, build_planner
from spap.scenario.spec import sample_episode
from spap.sim.sumo import SumoSimulator

BARE_SUMO = "bare SUMO episode"  # the key of the bare SUMO loop's timings (``time_interleaved``)

K = TypeVar("K")  # what the timed configs are keyed by (a planner name, an N_s)


def time_planner(
    config: SweepConfig, planner: Planner, episodes: range, simulator_name: str = "sumo"
) -> dict[str, np.ndarray]:
    """Decision times [ms] of ``planner`` (built from ``config``, kept across calls as a sweep's worker keeps
    one over a chunk of episodes) over every step of ``episodes``, and each episode's wall time [s]."""
    simulator = worker_simulator(simulator_name, config.scenario, config.seed)
    decisions, episode_s = [], []
    for episode in episodes:
        clock = time.perf_counter()
        simulate_episode(config, episode, planner, simulator)
        episode_s.append(time.perf_counter() - clock)
        decisions.append(planner.decision_times_s * 1e3)
    return {"decision_ms": np.concatenate(decisions), "episode_s": np.array(episode_s)}


def time_bare_sumo(config: SweepConfig, episodes: range) -> np.ndarray:
    """Each episode's wall time [s] of ``SumoSimulator.bare_episode``: SUMO's own cost of the episode."""
    simulator = worker_simulator("sumo", config.scenario, config.seed)
    assert isinstance(simulator, SumoSimulator)
    seconds = []
    for episode in episodes:
        spec = sample_episode(
            config.seed, episode, config.scenario, config.aggressiveness, config.stress
        )
        clock = time.perf_counter()
        simulator.bare_episode(spec)
        seconds.append(time.perf_counter() - clock)
    return np.array(seconds)


def time_interleaved(
    configs: Mapping[K, SweepConfig],
    episodes: int,
    rounds: int,
    simulator_name: str = "sumo",
    bare_sumo: SweepConfig | None = None,
) -> dict[K | str, dict[str, Any]]:
    """Time every config on the same episodes, in ``rounds`` interleaved slices, so that a slow spell of a
    shared machine hits every config alike; the statistics pool all slices. Each config's planner is built once
    and kept over its slices (as a sweep's worker keeps one over a chunk of 100 episodes: its caches, such as
    MPC's QP rows, stay warm) and first runs one untimed episode (its compiled code loads from the cache on
    first use, ~0.5 s, which would be the mean's). With ``bare_sumo``, the bare SUMO loop of its episodes is
    timed in the same slices, under ``BARE_SUMO``."""
    slices = np.array_split(np.arange(episodes), rounds)
    pooled: dict[K, list[dict[str, np.ndarray]]] = {name: [] for name in configs}
    bare: list[np.ndarray] = []
    warm_up = range(episodes, episodes + 1)  # one untimed episode each, outside the timed ones
    if bare_sumo is not None:
        time_bare_sumo(bare_sumo, warm_up)
    planners = {name: build_planner(c.planner, c.scenario) for name, c in configs.items()}
    for name, config in configs.items():
        time_planner(config, planners[name], warm_up, simulator_name)
    for ids in slices:
        chosen = range(int(ids[0]), int(ids[-1]) + 1)
        if bare_sumo is not None:
            bare.append(time_bare_sumo(bare_sumo, chosen))
        for name, config in configs.items():
            pooled[name].append(time_planner(config, planners[name], chosen, simulator_name))
    out: dict[K | str, dict[str, Any]] = {}
    if bare:
        seconds = np.concatenate(bare)
        assert bare_sumo is not None
        out[BARE_SUMO] = {
            "episode_s_median": float(np.median(seconds)),
            "step_ms_median": float(np.median(seconds)) * 1e3 / bare_sumo.scenario.n_steps,
            "episode_s_mean": float(seconds.mean()),
            "episodes": episodes,
        }
    for name, parts in pooled.items():
        ms = np.concatenate([p["decision_ms"] for p in parts])
        seconds = np.concatenate([p["episode_s"] for p in parts])
        out[name] = {
            "decision_ms_median": float(np.median(ms)),
            "decision_ms_p95": float(np.percentile(ms, 95)),
            "decision_ms_mean": float(ms.mean()),
            "episode_s_median": float(np.median(seconds)),
            "step_ms_median": float(np.median(seconds)) * 1e3 / (ms.size / len(seconds)),
            "episode_s_mean": float(seconds.mean()),
            "decisions": int(ms.size),
            "episodes": episodes,
        }
    return out
