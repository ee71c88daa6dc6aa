"""Table II: SPAP for each number of samples N_s, with the measured time cost per control step."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from omegaconf import DictConfig

from spap.experiments.claims import Claim, table2_claims
from spap.experiments.paper import paper_table2
from spap.experiments.rows import Row
from spap.sweep.outputs import summarise, write_table

TITLE = "Table II"
COLUMNS = ["n_samples", "time_cost_s", "safety_rate", "average_speed", "final_speed", "planner", "episodes",
           "plan_time_s", "paper_time_cost_s", "paper_safety_rate", "paper_average_speed", "paper_final_speed",
           "average_speed_ci_low", "average_speed_ci_high", "final_speed_ci_low", "final_speed_ci_high"]


def rows(cfg: DictConfig) -> list[Row]:
    """Each planner (SPAP by default) at each N_s."""
    return [Row(key=f"n_samples_{n}/{name}", planner=name, labels={"n_samples": int(n)}, planner_keys={"n_samples": n})
            for n in cfg.n_samples_values for name in cfg.planners]


def table(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per (N_s, planner): the paper's columns, then ours beside the paper's."""
    parts = []
    for n, group in episodes.groupby("n_samples", sort=True):
        summary = summarise(group)
        summary.insert(0, "n_samples", int(n))
        times = group.groupby("planner", sort=False)[["step_time_mean_s", "plan_time_mean_s"]].mean()
        summary["time_cost_s"] = summary["planner"].map(times["step_time_mean_s"])  # planner + simulator per step
        summary["plan_time_s"] = summary["planner"].map(times["plan_time_mean_s"])  # planner only
        parts.append(summary)
    paper = paper_table2().rename(columns=lambda c: c if c == "n_samples" else f"paper_{c}")
    return pd.concat(parts, ignore_index=True).merge(paper, on="n_samples", how="left")[COLUMNS]


def _markdown(frame: pd.DataFrame) -> str:
    lines = ["| planner | N_s | time cost per step (ms) | paper (ms) | planner only (ms) | safety rate | paper | "
             "average speed (m/s) | paper | final speed (m/s) | paper |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in frame.itertuples():
        paper = [f"{1e3 * r.paper_time_cost_s:.0f}" if pd.notna(r.paper_time_cost_s) else "-"] + [
            "-" if pd.isna(v) else f"{v:.2f}" for v in (r.paper_average_speed, r.paper_final_speed)]
        safety_paper = "-" if pd.isna(r.paper_safety_rate) else f"{100 * r.paper_safety_rate:.2f}%"
        lines.append(f"| {r.planner} | {r.n_samples} | {1e3 * r.time_cost_s:.3f} | {paper[0]} | {1e3 * r.plan_time_s:.3f} | "
                     f"{100 * r.safety_rate:.2f}% | {safety_paper} | {r.average_speed:.2f} | {paper[1]} | "
                     f"{r.final_speed:.2f} | {paper[2]} |")
    return "\n".join(lines) + "\n"


def render(run_dir: Path, episodes: pd.DataFrame) -> tuple[str, list[Claim]]:
    """Write table2.csv and table2.md; return the markdown and the claims (per planner)."""
    frame = table(episodes)
    text = _markdown(frame)
    write_table(run_dir, "table2", frame, text)
    claims = []
    for name, group in frame.groupby("planner", sort=False):
        for claim in table2_claims(group):
            claims.append(Claim(f"{name}: {claim.text}", claim.holds, claim.evidence) if frame["planner"].nunique() > 1
                          else claim)
    return text, claims
