"""Result files of a run, each written atomically (temp name, then rename)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pandas as pd

from spap.sweep.stats import mean_interval, wilson_interval

SUMMARY_COLUMNS = ["planner", "episodes", "safety_rate", "average_speed", "final_speed"]
COMFORT_COLUMNS = [
    "max_abs_jerk_mps3",
    "mean_abs_jerk_mps3",
    "accel_jumps",
]  # ride comfort per episode (ours)
# what ``summarise`` and the choice of episodes to record read
SUMMARY_INPUT_COLUMNS = [
    "episode",
    "planner",
    "safe",
    "average_speed",
    "final_speed",
    "plan_time_mean_s",
    "plan_time_max_s",
    "accel_clipped_steps",
    "prediction_conservative",
    *COMFORT_COLUMNS,
]


FAILURES_FILE = "failures.csv"  # a run's failed episodes (on_failure=carry_on), one row each
FAILURE_COLUMNS = ["episode", "planner", "failed", "kind", "traceback"]


def read_failures(run_dir: Path) -> pd.DataFrame:
    """The failed episodes recorded in ``run_dir`` (none: an empty frame of ``FAILURE_COLUMNS``)."""
    path = Path(run_dir) / FAILURES_FILE
    return pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=FAILURE_COLUMNS)


def unwritable_reason(run_dir: Path) -> str | None:
    """Why results could not be written under ``run_dir`` (its nearest existing folder), or None."""
    existing = Path(run_dir).absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        return f"{existing} is a file, not a folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"{existing} cannot be written (read-only, or no permission)"
    return None


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader sees the old file or the whole new one."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_table(run_dir: Path, stem: str, frame: pd.DataFrame, markdown: str) -> None:
    """``run_dir/stem.csv`` (the frame) and ``run_dir/stem.md`` (its readable form), each atomically."""
    atomic_write_text(run_dir / f"{stem}.csv", frame.to_csv(index=False))
    atomic_write_text(run_dir / f"{stem}.md", markdown)


def atomic_write_parquet(path: Path, frame: pd.DataFrame) -> None:
    """``frame`` to parquet at ``path``, atomically."""
    tmp = path.with_name(f".{path.name}.tmp")
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def summarise(episodes: pd.DataFrame, failures: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per planner: rates and mean speeds with 95 % intervals (Wilson, Student t) over the episodes
    that ran, and ``failed_episodes``, those of ``failures`` (a planner whose every episode failed has a row
    of NaN rates and ``episodes`` 0)."""
    failed = {} if failures is None else failures.groupby("planner", sort=False).size().to_dict()
    rows = []
    for planner, group in episodes.groupby("planner", sort=False):
        n = len(group)
        safe = int(group["safe"].sum())
        lo, hi = wilson_interval(safe, n)
        avg_lo, avg_hi = mean_interval(group["average_speed"].to_numpy())
        fin_lo, fin_hi = mean_interval(group["final_speed"].to_numpy())
        rows.append(
            {
                "planner": planner,
                "episodes": n,
                "safety_rate": safe / n,
                "average_speed": float(group["average_speed"].mean()),
                "final_speed": float(group["final_speed"].mean()),
                "safety_rate_ci_low": lo,
                "safety_rate_ci_high": hi,
                "average_speed_ci_low": avg_lo,
                "average_speed_ci_high": avg_hi,
                "final_speed_ci_low": fin_lo,
                "final_speed_ci_high": fin_hi,
                "plan_time_mean_s": float(group["plan_time_mean_s"].mean()),
                "plan_time_max_s": float(group["plan_time_max_s"].max()),
                **_counted(group),
                "failed_episodes": int(failed.get(planner, 0)),
            }
        )
    done = set(episodes["planner"]) if len(episodes) else set()
    rows += [
        {"planner": planner, "episodes": 0, "failed_episodes": int(count)}
        for planner, count in failed.items()
        if planner not in done
    ]
    return pd.DataFrame(rows)


def _counted(group: pd.DataFrame) -> dict[str, float]:
    """Ride comfort (ours: the episodes' means of each comfort column) and the episodes where an assumption
    was bent: the planner's accelerations clipped to [a_min, a_max], the prediction not conservative (the
    truth outside its support: Theorem 3.1 does not apply). Runs older than these columns have none."""
    counts: dict[str, float] = {
        f"{c}_mean": float(group[c].mean()) for c in COMFORT_COLUMNS if c in group
    }
    if "accel_clipped_steps" in group:
        counts["accel_clipped_episodes"] = int((group["accel_clipped_steps"] > 0).sum())
    if "prediction_conservative" in group:
        counts["unconservative_prediction_episodes"] = int(
            group["prediction_conservative"].eq(False).sum()
        )
    return counts


def format_summary(summary: pd.DataFrame) -> str:
    """A short human-readable table of a summary."""
    lines = [
        f"{'planner':<9} {'episodes':>8} {'safety rate':>20} {'average speed':>22} {'final speed':>22}"
    ]
    for row in summary.itertuples():
        lines.append(
            f"{row.planner:<9} {row.episodes:>8} "
            f"{100 * row.safety_rate:>7.2f}% "
            f"[{100 * row.safety_rate_ci_low:5.2f},{100 * row.safety_rate_ci_high:6.2f}] "
            f"{row.average_speed:>7.2f} [{row.average_speed_ci_low:5.2f},{row.average_speed_ci_high:6.2f}] m/s "
            f"{row.final_speed:>6.2f} [{row.final_speed_ci_low:5.2f},{row.final_speed_ci_high:6.2f}] m/s"
        )
    return "\n".join(lines)


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """Pretty JSON, atomically."""
    atomic_write_text(path, json.dumps(payload, indent=2, sort_keys=False, default=str) + "\n")
