"""Fig. 2: safety rate and average speed of every planner as p1 varies (p3 fixed, p2 = 1 - p3 - p1)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig

from spap.experiments.claims import Claim, figure_p1_claims
from spap.experiments.rows import Row
from spap.sweep.outputs import summarise, write_table

LABEL = "p1_setting"  # the row's p1 (equal to every episode's p1 column)
COLUMNS = [
    "planner",
    "p1",
    "safety_rate",
    "average_speed",
    "final_speed",
    "episodes",
    "safety_rate_ci_low",
    "safety_rate_ci_high",
    "average_speed_ci_low",
    "average_speed_ci_high",
    "final_speed_ci_low",
    "final_speed_ci_high",
]


def route_probs(p1: float, p3: float) -> list[float]:
    """(p1, 1 - p3 - p1, p3), rounded so that they sum to 1 exactly as written."""
    return [round(p1, 10), round(1.0 - p3 - p1, 10), round(p3, 10)]


def rows(cfg: DictConfig) -> list[Row]:
    """Every planner at every p1."""
    return [
        Row(
            key=f"p1_{p1:.3f}/{name}",
            planner=name,
            labels={LABEL: round(p1, 10)},
            scenario={"route_probs": route_probs(p1, cfg.p3)},
        )
        for p1 in cfg.p1_values
        for name in cfg.planners
    ]


def curves(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per (planner, p1) with the summary's rates, means and intervals."""
    parts = []
    for p1, group in episodes.groupby(LABEL, sort=True):
        summary = summarise(group)
        summary.insert(1, "p1", p1)
        parts.append(summary)
    return pd.concat(parts, ignore_index=True)[COLUMNS]


MARKERS = "ov^sDP*XdhH<>p"  # one per line, in the order the planners appear


def line_style(index: int, label: str, markersize: float = 5) -> dict[str, Any]:
    """The style of the ``index``-th planner's line in a figure of planners."""
    return {
        "marker": MARKERS[index % len(MARKERS)],
        "label": label,
        "linewidth": 1.5,
        "markersize": markersize,
    }


def save_figure(fig: Any, path: Path, dpi: int) -> None:
    """Write ``fig`` to ``path`` atomically (a temporary name, then a rename) and close it."""
    import matplotlib.pyplot as plt

    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    tmp.replace(path)


def plot(figure: pd.DataFrame, path: Path, p3: float) -> None:
    """Two panels, paper-style: safety rate and average speed against p1, one line per planner."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_safe, ax_speed) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for index, (name, curve) in enumerate(figure.groupby("planner", sort=False)):
        curve = curve.sort_values("p1")
        style = line_style(index, name)
        ax_safe.plot(curve["p1"], 100 * curve["safety_rate"], **style)
        ax_speed.plot(curve["p1"], curve["average_speed"], **style)
        ax_speed.fill_between(
            curve["p1"], curve["average_speed_ci_low"], curve["average_speed_ci_high"], alpha=0.15
        )
    ax_safe.set(xlabel="$p_1$", ylabel="safety rate (%)", title="(a) safety rate")
    ax_speed.set(xlabel="$p_1$", ylabel="average speed (m/s)", title="(b) average speed")
    for ax in (ax_safe, ax_speed):
        ax.grid(alpha=0.3)
    ax_speed.legend(loc="best", fontsize=8)
    episodes = int(figure["episodes"].min())
    fig.suptitle(
        f"p3 = {p3:g}, p2 = {1.0 - p3:g} - p1; {episodes} episodes per point (95% CI shaded)",
        fontsize=9,
    )
    save_figure(fig, path, dpi=150)


def _markdown(figure: pd.DataFrame) -> str:
    speeds = figure.pivot(index="p1", columns="planner", values="average_speed")
    rates = figure.pivot(index="p1", columns="planner", values="safety_rate")
    order = list(dict.fromkeys(figure["planner"]))
    lines = [
        "Average speed (m/s) / safety rate (%) per p1:",
        "",
        "| p1 | " + " | ".join(order) + " |",
        "|---|" + "---|" * len(order),
    ]
    for p1 in speeds.index:
        cells = [f"{speeds.loc[p1, n]:.2f} / {100 * rates.loc[p1, n]:.1f}" for n in order]
        lines.append(f"| {p1:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def render(
    run_dir: Path, episodes: pd.DataFrame, config: dict[str, Any], name: str = "figure_p1"
) -> tuple[str, list[Claim]]:
    """Write figure_p1.csv, figure_p1.md and figure_p1.png; return the markdown and the claims."""
    figure = curves(episodes)
    text = _markdown(figure)
    write_table(run_dir, name, figure, text)
    plot(figure, run_dir / f"{name}.png", config["p3"])
    return text, figure_p1_claims(figure, episodes)
