"""Benchmarks (docs/targets.md): decision and episode times per planner in SUMO, time against N_s, two workers
against one, memory. Measured, never asserted: results go to bench.json and the console."""

from __future__ import annotations

import dataclasses
import logging
import os
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig
from scipy import stats as _stats

from spap.config.compose import compose_config
from spap.config.pipelines import BenchConfig, SweepConfig
from spap.config.typed import plain, to_schema
from spap.episode.timing import BARE_SUMO, time_interleaved
from spap.experiments.rows import Row, row_sweep_config, validate_rows
from spap.sweep.chunks import TRAFFIC_KEYS
from spap.sweep.manifest import build_manifest, cpu_model, run_start
from spap.sweep.outputs import write_json
from spap.sweep.runner import run_sweep
from spap.tools import memory

log = logging.getLogger(__name__)

TARGETS = {
    "spap_decision_ms_median": 0.3,
    "mpc_decision_ms_median": 1.0,
    "table1_minutes": 15.0,
    "speedup_two_workers": 1.8,
    "worker_memory_mib": 1024.0,
    "memory_largest_over_smallest": 1.1,  # docs/targets.md (the last: "no larger", with 10 % for noise, ours)
    "n_samples_200_over_50": 2.0,
}  # linear in N_s: SPAP's decision at N_s = 200 under twice its N_s = 50 time
EPISODE_OVER_IDM1_TARGETS = {
    "SPAP": 5.0,
    "SPAP+agg": 5.0,
    "MPC": 4.0,
    "MPC+agg": 4.0,
}  # docs/targets.md: episode medians
EPISODE_OVER_BARE_SUMO_TARGETS = {
    "IDM1": 1.5,
    "SPAP": 6.0,
    "SPAP+agg": 6.0,
    "MPC": 5.0,
    "MPC+agg": 5.0,
}  # docs/targets.md, round 3: episode medians over the bare SUMO episode's
TRAFFIC_DECISION_OVER_K1_TARGETS = {
    "SPAP K=4": 4.0,
    "MPC K=4": 4.0,
}  # docs/targets.md, round 3: a decision with four surrounding vehicles at most 4x one with one
TABLE1_EPISODES = 10000  # per row of Table I
# what scenario=uncertain_speed sets
UNCERTAIN_SPEED_KEYS = ("s_speed_gain_box_per_s", "s_accel_max_box_mps2")


def rows(cfg: DictConfig) -> list[Row]:
    """The planners timed (their N_s set for the SPAP rows), and the speed-up planner."""
    spap_keys = {"n_samples": cfg.n_samples}
    planners = list(dict.fromkeys([*cfg.planners, cfg.speedup_planner, cfg.memory_planner]))
    return [Row(key=name, planner=name, planner_keys=spap_keys) for name in planners]


def reward_model_rows(cfg: DictConfig) -> dict[str, SweepConfig]:
    """SPAP under each of ``reward_models`` at each of ``reward_model_horizons_s``, by name."""
    return {
        f"SPAP {model} Q {h:g}s": row_sweep_config(
            cfg,
            Row(
                key=f"{model}_{h:g}",
                planner="spap",
                planner_keys={
                    "n_samples": cfg.n_samples,
                    "reward_model": model,
                    "reward_horizon_s": float(h),
                },
            ),
        )
        for model in cfg.reward_models
        for h in cfg.reward_model_horizons_s
    }


def uncertain_speed_rows(cfg: DictConfig) -> dict[str, SweepConfig]:
    """Each of ``uncertain_speed_planners`` under scenario=uncertain_speed's box of S's parameters, by name."""
    box = compose_config("sweep", ["scenario=uncertain_speed"]).scenario
    keys = {key: list(box[key]) for key in UNCERTAIN_SPEED_KEYS}
    configs = [
        row_sweep_config(
            cfg,
            Row(
                key=f"{name}_uncertain",
                planner=name,
                scenario=keys,
                planner_keys={"n_samples": cfg.n_samples},
            ),
        )  # only where the planner has it
        for name in cfg.uncertain_speed_planners
    ]
    return {f"{config.planner.display_name} uncertain speed": config for config in configs}


def traffic_rows(cfg: DictConfig) -> dict[str, SweepConfig]:
    """Each of ``traffic_planners`` with each of ``traffic_vehicles`` surrounding vehicles (scenario=traffic's
    keys), by name ("SPAP K=3")."""
    traffic = compose_config("sweep", ["scenario=traffic"]).scenario
    keys = {key: traffic[key] for key in TRAFFIC_KEYS if key != "vehicles"}
    configs = {
        (name, k): row_sweep_config(
            cfg,
            Row(
                key=f"{name}_k{k}",
                planner=name,
                scenario={**keys, "vehicles": int(k)},
                planner_keys={"n_samples": cfg.n_samples},
            ),
        )
        for k in cfg.traffic_vehicles
        for name in cfg.traffic_planners
    }
    return {f"{config.planner.display_name} K={k}": config for (_, k), config in configs.items()}


def traffic_ratios(timed: dict[str, dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per traffic row ("NAME K=k"): its median episode over IDM1's at the same K, and its median decision over
    its own at K = 1 (when both were timed)."""
    out: dict[str, dict[str, float]] = {"episode_over_idm1": {}, "decision_over_k1": {}}
    for name, stats in timed.items():
        planner, k = name.rsplit(" K=", 1)
        idm1, first = timed.get(f"IDM1 K={k}"), timed.get(f"{planner} K=1")
        if idm1:
            out["episode_over_idm1"][name] = stats["episode_s_median"] / idm1["episode_s_median"]
        if first:
            out["decision_over_k1"][name] = (
                stats["decision_ms_median"] / first["decision_ms_median"]
            )
    return out


def validate(cfg: DictConfig) -> BenchConfig:
    """The typed bench config and every timed row's sweep config (bad input fails before any timing)."""
    typed = to_schema(cfg)
    validate_rows(cfg, rows(cfg))
    return typed


def time_sweep(config: SweepConfig, n_jobs: int) -> float:
    """[s] wall time of a whole sweep with ``n_jobs`` workers (after a warm-up that starts them)."""
    warm_up = dataclasses.replace(
        config,
        n_jobs=n_jobs,
        episodes=4 * n_jobs,  # one-episode chunks reach every worker
        backend=dataclasses.replace(config.backend, chunk_episodes=1),
    )
    run_sweep(warm_up, progress=False)
    clock = time.perf_counter()
    run_sweep(dataclasses.replace(config, n_jobs=n_jobs), progress=False)
    return time.perf_counter() - clock


def run(cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None) -> dict[str, Any]:
    """Every measurement; bench.json (and manifest.json) in ``run_dir``."""
    validate(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    start = run_start()
    timed = {
        config.planner.display_name: config
        for config in (
            row_sweep_config(cfg, row) for row in rows(cfg) if row.planner in cfg.planners
        )
    }
    models = reward_model_rows(cfg)
    uncertain = uncertain_speed_rows(cfg)
    log.info(
        "timing %s: %d episodes each in SUMO, %d rounds",
        ", ".join([*timed, *models, *uncertain]),
        cfg.episodes,
        cfg.rounds,
    )
    yardstick = next(iter(timed.values()), None)  # the bare loop on the same episodes
    interleaved = time_interleaved(
        {**timed, **models, **uncertain}, cfg.episodes, cfg.rounds, bare_sumo=yardstick
    )  # one run: ratios hold
    bare = interleaved.pop(BARE_SUMO, None)
    planners = {name: interleaved[name] for name in timed}
    over_idm1 = episode_ratios(interleaved, interleaved.get("IDM1"))
    over_bare = episode_ratios(interleaved, bare)
    traffic = traffic_rows(cfg)
    traffic_timed = {}
    if traffic:
        log.info("timing %s in traffic", ", ".join(traffic))
        traffic_timed = time_interleaved(traffic, cfg.episodes, cfg.rounds)  # one run: ratios hold
    by_samples = {
        int(n): row_sweep_config(
            cfg, Row(key="spap", planner="spap", planner_keys={"n_samples": n})
        )
        for n in cfg.n_samples_values
    }
    log.info("timing SPAP at N_s = %s", ", ".join(map(str, by_samples)))
    by_n = [
        {"n_samples": n, **stats}
        for n, stats in time_interleaved(by_samples, cfg.episodes, cfg.rounds).items()
    ]
    fit = (
        _stats.linregress([r["n_samples"] for r in by_n], [r["decision_ms_median"] for r in by_n])
        if len(by_n) >= 2
        else None
    )
    speed_config = row_sweep_config(
        cfg,
        Row(key="speedup", planner=cfg.speedup_planner, planner_keys={"n_samples": cfg.n_samples}),
    )
    speed_config = dataclasses.replace(
        speed_config, episodes=cfg.speedup_episodes, record="none", progress=False
    )
    log.info(
        "timing %d %s episodes with n_jobs = 1 and 2",
        cfg.speedup_episodes,
        speed_config.planner.display_name,
    )
    ones, twos = [], []
    for _ in range(cfg.speedup_repeats):  # alternated, so drift of a shared machine hits both alike
        ones.append(time_sweep(speed_config, 1))
        twos.append(time_sweep(speed_config, 2))
    one, two = float(np.median(ones)), float(np.median(twos))
    speedup = one / two
    table1_s = sum(p["episode_s_mean"] for p in planners.values()) * TABLE1_EPISODES / speedup
    # this process ran SUMO episodes
    memory_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    scale = memory_at_scale(cfg)
    result = {
        "n_samples": int(cfg.n_samples),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "planners": planners,
        "reward_models": {name: interleaved[name] for name in models},
        "uncertain_speed": {name: interleaved[name] for name in uncertain},
        "traffic": traffic_timed,
        **{f"traffic_{key}": ratios for key, ratios in traffic_ratios(traffic_timed).items()},
        "bare_sumo_episode": bare,
        "episode_over_idm1": over_idm1,
        "episode_over_bare_sumo": over_bare,
        "n_samples_sweep": by_n,
        "n_samples_linear_fit": None
        if fit is None
        else {"ms_per_sample": fit.slope, "intercept_ms": fit.intercept, "r2": fit.rvalue**2},
        "speedup": {
            "planner": speed_config.planner.display_name,
            "episodes": cfg.speedup_episodes,
            "n_jobs_1_s": one,
            "n_jobs_2_s": two,
            "ratio": speedup,
            "repeats": cfg.speedup_repeats,
            "n_jobs_1_all_s": ones,
            "n_jobs_2_all_s": twos,
        },
        "table1_estimate_minutes": table1_s / 60 if planners else None,
        "worker_memory_mib": memory_mib,
        **scale,
        "targets": {
            **TARGETS,
            "episode_over_idm1": EPISODE_OVER_IDM1_TARGETS,
            "episode_over_bare_sumo": EPISODE_OVER_BARE_SUMO_TARGETS,
            "traffic_decision_over_k1": TRAFFIC_DECISION_OVER_K1_TARGETS,
        },
        "targets_met": {
            **_targets_met(planners, speedup, table1_s / 60, memory_mib),
            **_ratio_targets_met(over_idm1, over_bare, by_n),
            **{
                f"traffic_decision_over_k1.{name}": ratio <= TRAFFIC_DECISION_OVER_K1_TARGETS[name]
                for name, ratio in traffic_ratios(traffic_timed)["decision_over_k1"].items()
                if name in TRAFFIC_DECISION_OVER_K1_TARGETS
            },
            **(
                {
                    "memory_largest_over_smallest": max(
                        scale["memory_largest_over_smallest"],
                        scale["worker_memory_largest_over_smallest"],
                    )
                    <= TARGETS["memory_largest_over_smallest"]
                }
                if len(scale["memory_at_scale"]) > 1
                else {}
            ),
        },
    }
    write_json(run_dir / "bench.json", result)
    write_json(
        run_dir / "manifest.json",
        build_manifest("bench", plain(cfg), overrides or [], start),
    )
    log.info("%s", format_bench(result))
    log.info("results in %s", run_dir)
    return result


def memory_at_scale(cfg: DictConfig) -> dict[str, Any]:
    """Peak memory of the driver and the workers for a sweep of each of ``memory_episodes`` (fresh processes),
    and the largest sweep's over the smallest's, for the driver and for the workers."""
    sizes = sorted(int(n) for n in cfg.memory_episodes)
    log.info(
        "memory of %s sweeps of %s episodes, each in a fresh process",
        cfg.memory_planner,
        ", ".join(map(str, sizes)),
    )
    with tempfile.TemporaryDirectory() as tmp:
        found = [
            memory.measure(
                n,
                Path(tmp) / str(n),
                [f"planner={cfg.memory_planner}", f"seed={cfg.seed}", f"n_jobs={cfg.n_jobs}"],
            )
            for n in sizes
        ]
    return {
        "memory_at_scale": found,
        "memory_largest_over_smallest": found[-1]["driver_peak_mib"] / found[0]["driver_peak_mib"],
        "worker_memory_largest_over_smallest": found[-1]["worker_peak_mib"]
        / found[0]["worker_peak_mib"],
    }


def _targets_met(
    planners: dict[str, Any], speedup: float, table1_minutes: float, memory_mib: float
) -> dict[str, bool]:
    met = {
        "speedup_two_workers": speedup >= TARGETS["speedup_two_workers"],
        "worker_memory_mib": memory_mib < TARGETS["worker_memory_mib"],
    }
    if "SPAP" in planners:
        met["spap_decision_ms_median"] = (
            planners["SPAP"]["decision_ms_median"] <= TARGETS["spap_decision_ms_median"]
        )
    if "MPC" in planners:
        met["mpc_decision_ms_median"] = (
            planners["MPC"]["decision_ms_median"] <= TARGETS["mpc_decision_ms_median"]
        )
    if len(planners) == 7:
        met["table1_minutes"] = table1_minutes <= TARGETS["table1_minutes"]
    return met


def episode_ratios(
    timed: dict[str, dict[str, Any]], yardstick: dict[str, Any] | None
) -> dict[str, float]:
    """Each timed row's median episode over the ``yardstick``'s ({} without one)."""
    if not yardstick:
        return {}
    return {
        name: stats["episode_s_median"] / yardstick["episode_s_median"]
        for name, stats in timed.items()
    }


def _ratio_targets_met(
    over_idm1: dict[str, float], over_bare: dict[str, float], by_n: list[dict[str, Any]]
) -> dict[str, bool]:
    """Each timed planner's episode over an IDM1 episode and over the bare SUMO episode against its target
    (docs/targets.md), and N_s = 200 over 50."""
    met = {
        f"{key}.{name}": ratios[name] <= target
        for key, ratios, targets in (
            ("episode_over_idm1", over_idm1, EPISODE_OVER_IDM1_TARGETS),
            ("episode_over_bare_sumo", over_bare, EPISODE_OVER_BARE_SUMO_TARGETS),
        )
        for name, target in targets.items()
        if name in ratios
    }
    decision = {r["n_samples"]: r["decision_ms_median"] for r in by_n}
    if 50 in decision and 200 in decision:
        met["n_samples_200_over_50"] = (
            decision[200] / decision[50] <= TARGETS["n_samples_200_over_50"]
        )
    return met


def format_bench(result: dict[str, Any]) -> str:
    """The console table of a bench.json."""
    # absent from benches published before it was measured
    ratio_keys = [key for key in ("episode_over_idm1", "episode_over_bare_sumo") if result.get(key)]
    met = result["targets_met"]
    headings = {"episode_over_idm1": "x IDM1 episode", "episode_over_bare_sumo": "x bare SUMO"}
    lines = [
        f"CPU: {result['cpu']} ({result['cpu_count']} cores); N_s = {result['n_samples']}",
        "",
        f"{'planner':<26} {'decision median ms':>18} {'p95 ms':>8} {'mean ms':>8} {'episode median s':>16}"
        + "".join(f" {headings[key]:>14} {'target':>16}" for key in ratio_keys),
    ]
    timed = {
        **result["planners"],
        **result.get("reward_models", {}),
        **result.get("uncertain_speed", {}),
    }

    def ratio_cells(name: str) -> str:
        cells = ""
        for key in ratio_keys:
            ratio, target = result[key].get(name), result["targets"].get(key, {}).get(name)
            verdict = (
                f"<= {target:g}: {'met' if met[f'{key}.{name}'] else 'NOT met'}"
                if f"{key}.{name}" in met
                else ""
            )
            cells += f" {ratio:>14.2f} {verdict:>16}" if ratio is not None else f" {'':>31}"
        return cells

    bare = result.get("bare_sumo_episode")
    if bare:
        lines.append(
            f"{'bare SUMO episode':<26} {'':>18} {'':>8} {'':>8} {bare['episode_s_median']:>16.4f}"
        )
    for name, p in timed.items():
        lines.append(
            f"{name:<26} {p['decision_ms_median']:>18.3f} {p['decision_ms_p95']:>8.3f} "
            f"{p['decision_ms_mean']:>8.3f} {p['episode_s_median']:>16.4f}" + ratio_cells(name)
        )
    lines += [
        "",
        f"{'N_s':>5} {'SPAP decision median ms':>24} {'p95 ms':>8} {'episode median s':>16} "
        f"{'x N_s = 50':>11}",
    ]
    at_50 = {r["n_samples"]: r["decision_ms_median"] for r in result["n_samples_sweep"]}.get(50)
    for r in result["n_samples_sweep"]:
        lines.append(
            f"{r['n_samples']:>5} {r['decision_ms_median']:>24.3f} {r['decision_ms_p95']:>8.3f} "
            f"{r['episode_s_median']:>16.4f}"
            + (f" {r['decision_ms_median'] / at_50:>11.2f}" if at_50 else "")
        )
    if "n_samples_200_over_50" in met:
        lines.append(
            f"N_s = 200 over N_s = 50: target <= {TARGETS['n_samples_200_over_50']:g}, "
            f"{'met' if met['n_samples_200_over_50'] else 'NOT met'}"
        )
    fit = result["n_samples_linear_fit"]
    if fit:
        lines.append(
            f"linear fit: {fit['ms_per_sample'] * 1e3:.2f} us per sample + {fit['intercept_ms']:.3f} ms, "
            f"R^2 = {fit['r2']:.3f}"
        )
    lines += format_traffic(result)
    s = result["speedup"]
    lines += [
        "",
        f"{s['episodes']} {s['planner']} episodes, median of {s.get('repeats', 1)} alternated runs: "
        f"n_jobs=1 {s['n_jobs_1_s']:.1f} s, n_jobs=2 {s['n_jobs_2_s']:.1f} s, speed-up {s['ratio']:.2f}x",
    ]
    if result["table1_estimate_minutes"] is not None:
        lines.append(
            f"Table I estimate (7 x {TABLE1_EPISODES} episodes, n_jobs=2): "
            f"{result['table1_estimate_minutes']:.1f} min"
        )
    lines.append(
        f"peak memory of a process running SUMO episodes: {result['worker_memory_mib']:.0f} MiB"
    )
    # absent from benches published before it was measured
    for m in result.get("memory_at_scale", []):
        lines.append(
            f"a sweep of {m['episodes']} episodes: driver peak {m['driver_peak_mib']:.0f} MiB, "
            f"worker peak {m['worker_peak_mib']:.0f} MiB"
        )
    if len(result.get("memory_at_scale", [])) > 1:
        sizes = result["memory_at_scale"]
        lines.append(
            f"memory at {sizes[-1]['episodes']} episodes over at {sizes[0]['episodes']}: driver "
            f"{result['memory_largest_over_smallest']:.3f}, workers "
            f"{result['worker_memory_largest_over_smallest']:.3f} (target <= "
            f"{TARGETS['memory_largest_over_smallest']:g})"
        )
    lines += [
        "",
        "targets (docs/targets.md): "
        + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in result["targets_met"].items()),
    ]
    return "\n".join(lines)


def format_traffic(result: dict[str, Any]) -> list[str]:
    """The console table of the traffic timings (none in benches published before them)."""
    timed = result.get("traffic") or {}
    if not timed:
        return []
    over_idm1, over_k1 = result["traffic_episode_over_idm1"], result["traffic_decision_over_k1"]
    met, targets = result["targets_met"], result["targets"].get("traffic_decision_over_k1", {})
    lines = [
        "",
        f"{'in traffic':<14} {'decision median ms':>18} {'episode median s':>16} "
        f"{'x IDM1, same K':>14} {'decision x K=1':>14} {'target':>16}",
    ]
    for name, p in timed.items():
        key = f"traffic_decision_over_k1.{name}"
        verdict = f"<= {targets[name]:g}: {'met' if met[key] else 'NOT met'}" if key in met else ""
        lines.append(
            f"{name:<14} {p['decision_ms_median']:>18.3f} {p['episode_s_median']:>16.4f} "
            f"{over_idm1.get(name, float('nan')):>14.2f} {over_k1.get(name, float('nan')):>14.2f} "
            f"{verdict:>16}"
        )
    return lines
