"""Table II: SPAP for each number of samples N_s, with the measured time cost per control step."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig

from spap.episode.timing import time_interleaved
from spap.experiments import sampling
from spap.experiments.claims import Claim, table2_claims
from spap.experiments.paper import paper_table2
from spap.experiments.rows import Row, row_sweep_config
from spap.sweep.outputs import atomic_write_text, summarise, write_table

log = logging.getLogger(__name__)

TIMING_FILE = "time_cost.csv"  # the interleaved timing of every row, written by ``measure``
SAMPLING_FILE = "sampling.csv"  # how much SPAP's choice depends on its draw, written by ``measure``
COLUMNS = [
    "n_samples",
    "time_cost_s",
    "safety_rate",
    "average_speed",
    "final_speed",
    "planner",
    "episodes",
    "plan_time_s",
    "sweep_time_cost_s",
    "timing_episodes",
    "paper_time_cost_s",
    "paper_safety_rate",
    "paper_average_speed",
    "paper_final_speed",
    "average_speed_ci_low",
    "average_speed_ci_high",
    "final_speed_ci_low",
    "final_speed_ci_high",
]


def rows(cfg: DictConfig) -> list[Row]:
    """Each planner (SPAP by default) at each N_s."""
    return [
        Row(
            key=f"n_samples_{n}/{name}",
            planner=name,
            labels={"n_samples": int(n)},
            planner_keys={"n_samples": n},
        )
        for n in cfg.n_samples_values
        for name in cfg.planners
    ]


def measure(cfg: DictConfig, rows_: list[Row], run_dir: Path, simulator: str = "sumo") -> None:
    """After the sweeps: the interleaved timing (time_cost.csv), then the sampling check (sampling.csv)."""
    measure_time(cfg, rows_, run_dir, simulator)
    if cfg.sampling_check_episodes > 0:
        measure_sampling(cfg, rows_, run_dir, simulator)


def measure_sampling(
    cfg: DictConfig, rows_: list[Row], run_dir: Path, simulator: str = "sumo"
) -> None:
    """For each planner, how often and how much its choice depends on its draw of N_s samples."""
    first_rows: dict[str, Row] = {}
    for row in rows_:  # any row of a planner will do: the check sets N_s itself
        first_rows.setdefault(row.planner, row)
    frames = [
        sampling.measure(
            row_sweep_config(cfg, row),
            cfg.sampling_check_episodes,
            list(cfg.n_samples_values),
            cfg.sampling_check_reference,
            cfg.sampling_check_resamples,
            simulator,
        )
        for row in first_rows.values()
    ]
    atomic_write_text(
        run_dir / SAMPLING_FILE, pd.concat(frames, ignore_index=True).to_csv(index=False)
    )


def measure_time(cfg: DictConfig, rows_: list[Row], run_dir: Path, simulator: str = "sumo") -> None:
    """Time every row again in this process, all rows interleaved on the same episodes, into time_cost.csv.

    The sweeps' own timings come from rows run one after the other, minutes apart, so a shared
    machine's load drifts between them by more than the sampling cost of SPAP; interleaving cancels it.
    """
    configs = {row.key: row_sweep_config(cfg, row) for row in rows_}
    log.info(
        "timing %d rows interleaved: %d episodes each, %d rounds",
        len(configs),
        cfg.timing_episodes,
        cfg.timing_rounds,
    )
    timed = time_interleaved(configs, cfg.timing_episodes, cfg.timing_rounds, simulator)
    frame = pd.DataFrame(
        [
            {
                "n_samples": int(row.labels["n_samples"]),
                "planner": configs[row.key].planner.display_name,
                "step_s_median": timed[row.key]["step_ms_median"] / 1e3,
                "decision_s_median": timed[row.key]["decision_ms_median"] / 1e3,
                "episodes": timed[row.key]["episodes"],
            }
            for row in rows_
        ]
    )
    atomic_write_text(run_dir / TIMING_FILE, frame.to_csv(index=False))


def table(episodes: pd.DataFrame, timing: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per (N_s, planner): the paper's columns, then ours beside the paper's.

    ``time_cost_s`` (planner + simulator per step) and ``plan_time_s`` (planner only) are the medians of
    the interleaved ``timing`` when given, else the sweeps' means; ``sweep_time_cost_s`` is always the
    sweeps' mean.
    """
    parts = []
    for n, group in episodes.groupby("n_samples", sort=True):
        summary = summarise(group)
        summary.insert(0, "n_samples", int(n))
        times = group.groupby("planner", sort=False)[
            ["step_time_mean_s", "plan_time_mean_s"]
        ].mean()
        summary["sweep_time_cost_s"] = summary["planner"].map(times["step_time_mean_s"])
        summary["time_cost_s"] = summary["sweep_time_cost_s"]
        summary["plan_time_s"] = summary["planner"].map(times["plan_time_mean_s"])
        summary["timing_episodes"] = 0
        if timing is not None:
            timed = timing[timing["n_samples"] == n].set_index("planner")
            summary["time_cost_s"] = summary["planner"].map(timed["step_s_median"])
            summary["plan_time_s"] = summary["planner"].map(timed["decision_s_median"])
            summary["timing_episodes"] = summary["planner"].map(timed["episodes"])
        parts.append(summary)
    paper = paper_table2().rename(columns=lambda c: c if c == "n_samples" else f"paper_{c}")
    return pd.concat(parts, ignore_index=True).merge(paper, on="n_samples", how="left")[COLUMNS]


def _markdown(frame: pd.DataFrame) -> str:
    timed = int(frame["timing_episodes"].max())
    how = (
        f"Time cost: median per control step (planner + SUMO) of {timed} episodes per N_s, timed in one process "
        "with every N_s interleaved; sweep mean: the same from the sweeps' own episodes (rows run one after "
        "another)."
        if timed
        else "Time cost: mean per control step (planner + SUMO) of the sweeps' episodes."
    )
    lines = [
        how,
        "",
        "| planner | N_s | time cost per step (ms) | paper (ms) | planner only (ms) | sweep mean (ms) | "
        "safety rate | paper | average speed (m/s) | paper | final speed (m/s) | paper |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in frame.itertuples():
        paper = [f"{1e3 * r.paper_time_cost_s:.0f}" if pd.notna(r.paper_time_cost_s) else "-"] + [
            "-" if pd.isna(v) else f"{v:.2f}" for v in (r.paper_average_speed, r.paper_final_speed)
        ]
        safety_paper = "-" if pd.isna(r.paper_safety_rate) else f"{100 * r.paper_safety_rate:.2f}%"
        lines.append(
            f"| {r.planner} | {r.n_samples} | {1e3 * r.time_cost_s:.3f} | {paper[0]} | {1e3 * r.plan_time_s:.3f} | "
            f"{1e3 * r.sweep_time_cost_s:.3f} | {100 * r.safety_rate:.2f}% | {safety_paper} | "
            f"{r.average_speed:.2f} | {paper[1]} | {r.final_speed:.2f} | {paper[2]} |"
        )
    return "\n".join(lines) + "\n"


def render(
    run_dir: Path, episodes: pd.DataFrame, config: dict[str, Any], name: str = "table2"
) -> tuple[str, list[Claim]]:
    """Write table2.csv and table2.md; return the markdown and the claims (per planner)."""
    timing_path = Path(run_dir) / TIMING_FILE
    frame = table(episodes, pd.read_csv(timing_path) if timing_path.is_file() else None)
    text = _markdown(frame)
    sampling_path = Path(run_dir) / SAMPLING_FILE
    if sampling_path.is_file():
        text += "\n" + sampling.markdown(pd.read_csv(sampling_path))
    write_table(run_dir, name, frame, text)
    claims = []
    for name, group in frame.groupby("planner", sort=False):
        for claim in table2_claims(group):
            claims.append(
                Claim(f"{name}: {claim.text}", claim.holds, claim.evidence)
                if frame["planner"].nunique() > 1
                else claim
            )
    return text, claims
