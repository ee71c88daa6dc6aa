"""Table I: every planner on the same episodes, next to the paper's numbers, with paired differences."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig

from spap.experiments import by_route
from spap.experiments.claims import Claim, table1_claims
from spap.experiments.episodes import Query, find
from spap.experiments.paper import paper_table1
from spap.experiments.rows import Row
from spap.sweep.outputs import atomic_write_text, read_failures, summarise, write_table
from spap.sweep.stats import paired_columns

COLUMNS = [
    "planner",
    "episodes",
    "safety_rate",
    "average_speed",
    "final_speed",
    "paper_safety_rate",
    "paper_average_speed",
    "paper_final_speed",
    "safety_rate_ci_low",
    "safety_rate_ci_high",
    "average_speed_ci_low",
    "average_speed_ci_high",
    "final_speed_ci_low",
    "final_speed_ci_high",
    "average_speed_minus_paper",
    "final_speed_minus_paper",
    "plan_time_mean_s",
    "failed_episodes",
]
REFERENCE = "SPAP"
COMFORT = [
    "max_abs_jerk_mps3_mean",
    "mean_abs_jerk_mps3_mean",
    "accel_jumps_mean",
]  # ours, after the paper's columns
# the episodes worth replaying: where SPAP loses and gains most against this planner
COMPARED = "MPC+agg"
WORTH_REPLAYING = 3  # [episodes] ours: per direction


def rows(cfg: DictConfig) -> list[Row]:
    """One row per planner, named by its config name."""
    return [Row(key=name, planner=name) for name in cfg.planners]


def with_paper(summary: pd.DataFrame) -> pd.DataFrame:
    """``summarise``'s rows with the paper's Table I beside them (NaN for a planner the paper lacks)."""
    paper = paper_table1().rename(columns=lambda c: c if c == "planner" else f"paper_{c}")
    table = summary.merge(paper, on="planner", how="left")
    table["average_speed_minus_paper"] = table["average_speed"] - table["paper_average_speed"]
    table["final_speed_minus_paper"] = table["final_speed"] - table["paper_final_speed"]
    return table


def paired_against(episodes: pd.DataFrame, reference: str = REFERENCE) -> pd.DataFrame:
    """Each planner minus ``reference`` on the episodes both ran: speeds (mean, 95% t CI) and safety."""
    if reference not in set(episodes["planner"]):
        return pd.DataFrame()
    ref = episodes[episodes["planner"] == reference].set_index("episode")
    out = []
    for name, group in episodes.groupby("planner", sort=False):
        if name == reference:
            continue
        other = group.set_index("episode")
        common = other.index.intersection(ref.index)
        row: dict = {
            "planner": name,
            "reference": reference,
            "episodes": len(common),
            **paired_columns(other.loc[common], ref.loc[common]),
        }
        mine, theirs = other.loc[common, "safe"].astype(bool), ref.loc[common, "safe"].astype(bool)
        row.update(
            {
                "safety_rate_diff": float(mine.mean() - theirs.mean()),
                "only_reference_safe": int((theirs & ~mine).sum()),
                "only_planner_safe": int((mine & ~theirs).sum()),
            }
        )
        out.append(row)
    return pd.DataFrame(out)


def _comfort_markdown(table: pd.DataFrame) -> list[str]:
    if not set(COMFORT) <= set(table.columns):
        return []
    lines = [
        "",
        "Ride comfort (ours, not in the paper; means over the episodes): the largest and the mean absolute jerk "
        "of the applied acceleration, and the jumps of 4 m/s^2 or more between consecutive steps:",
        "",
        "| planner | largest jerk (m/s^3) | mean jerk (m/s^3) | jumps >= 4 m/s^2 per episode |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {r.planner} | {r.max_abs_jerk_mps3_mean:.1f} | {r.mean_abs_jerk_mps3_mean:.2f} | {r.accel_jumps_mean:.2f} |"
        for r in table.itertuples()
    ]
    return lines


def _worth_replaying(run_dir: Path, episodes: pd.DataFrame, names: dict[str, str]) -> list[str]:
    """Where SPAP loses and gains most against MPC+agg, with the command that replays both on one timeline."""
    configs = {shown: name for name, shown in names.items()}
    if not {REFERENCE, COMPARED} <= set(configs) or not {REFERENCE, COMPARED} <= set(
        episodes["planner"]
    ):
        return []
    found = find(
        Query(
            run=run_dir,
            planners=[configs[REFERENCE], configs[COMPARED]],
            top=WORTH_REPLAYING,
            names=names,
        )
    )
    lines = [
        "",
        f"Episodes worth replaying: where {REFERENCE} gains and loses most average speed against {COMPARED} "
        f"(`python -m pipelines.episodes run=DIR compare=[{configs[REFERENCE]},{configs[COMPARED]}]` lists more):",
        "",
        f"| episode | route | q_a | {REFERENCE} - {COMPARED} (m/s) | replay |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {int(r.episode)} | {int(r.route)} | {r.q_a:.2f} | {r.difference:+.2f} | `{r.replay}` |"
        for r in found.itertuples()
    ]
    return lines


def _markdown(table: pd.DataFrame, paired: pd.DataFrame, against_paper: bool = True) -> str:
    """The table, with the paper's numbers beside ours when ``against_paper`` (its scenario), and the paired
    differences against SPAP."""
    paper = " paper |" if against_paper else ""
    lines = [
        f"| planner | episodes | safety rate [95% CI] |{paper} average speed [95% CI] (m/s) |{paper} "
        f"final speed [95% CI] (m/s) |{paper}",
        "|---|---|---|---|---|" + ("---|---|---|" if against_paper else ""),
    ]
    for r in table.itertuples():
        cells = [
            f"{100 * r.safety_rate:.2f}% [{100 * r.safety_rate_ci_low:.2f}, {100 * r.safety_rate_ci_high:.2f}]",
            _pct(r.paper_safety_rate),
            f"{r.average_speed:.2f} [{r.average_speed_ci_low:.2f}, {r.average_speed_ci_high:.2f}]",
            _num(r.paper_average_speed),
            f"{r.final_speed:.2f} [{r.final_speed_ci_low:.2f}, {r.final_speed_ci_high:.2f}]",
            _num(r.paper_final_speed),
        ]
        shown = cells if against_paper else cells[::2]
        lines.append(f"| {r.planner} | {_episodes(r)} | " + " | ".join(shown) + " |")
    if not paired.empty:
        lines += [
            "",
            f"Paired against {REFERENCE} on the same episodes (planner minus {REFERENCE}, 95% t CI):",
            "",
            "| planner | average speed (m/s) | final speed (m/s) | safety rate | unsafe only for the planner | "
            f"unsafe only for {REFERENCE} |",
            "|---|---|---|---|---|---|",
        ]
        for r in paired.itertuples():
            lines.append(
                f"| {r.planner} | {r.average_speed_diff:+.2f} [{r.average_speed_diff_ci_low:+.2f}, "
                f"{r.average_speed_diff_ci_high:+.2f}] | {r.final_speed_diff:+.2f} [{r.final_speed_diff_ci_low:+.2f}, "
                f"{r.final_speed_diff_ci_high:+.2f}] | {100 * r.safety_rate_diff:+.2f} points | "
                f"{r.only_reference_safe} | {r.only_planner_safe} |"
            )
    return "\n".join(lines) + "\n"


def _episodes(row: Any) -> str:
    """The episodes that ran, and those that failed (left out of every number of the row) if any."""
    return (
        f"{row.episodes} (+{row.failed_episodes} failed)"
        if row.failed_episodes
        else f"{row.episodes}"
    )


def _pct(value: float) -> str:
    return "-" if pd.isna(value) else f"{100 * value:.2f}%"


def _num(value: float) -> str:
    return "-" if pd.isna(value) else f"{value:.2f}"


def render(
    run_dir: Path, episodes: pd.DataFrame, config: dict[str, Any], name: str = "table1"
) -> tuple[str, list[Claim]]:
    """Write table1.csv, table1.md, paired_vs_spap.csv and by_route.csv; return the markdown and the claims."""
    summary = with_paper(summarise(episodes, read_failures(run_dir)))
    table = summary[COLUMNS + [c for c in COMFORT if c in summary]]
    paired = paired_against(episodes)
    routes = by_route.by_route(episodes)
    # the rows, in order: config name -> table name
    names = dict(zip(config["planners"], table["planner"]))
    # several surrounding vehicles: the paper's pattern, not its numbers (another scenario)
    alone = config["scenario"].get("vehicles", 1) == 1
    text = _markdown(table, paired, against_paper=alone) + "\n".join(
        [
            *_comfort_markdown(table),
            *by_route.markdown(routes),
            *_worth_replaying(run_dir, episodes, names),
            "",
        ]
    )
    write_table(run_dir, name, table, text)
    atomic_write_text(run_dir / "paired_vs_spap.csv", paired.to_csv(index=False))
    atomic_write_text(run_dir / "by_route.csv", routes.to_csv(index=False))
    return text, table1_claims(
        table, episodes, config["scenario"]["desired_speed"], against_paper=alone
    )
