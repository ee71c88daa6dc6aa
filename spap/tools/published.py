"""The published runs as the report reads them, and the paired differences it quotes.

``Published`` opens ``outputs/published/NAME/`` (claims, tables, provenance); the helpers turn a row of a
mechanism run's ``*_paired.csv`` (A - B on the same episodes, with its 95 % interval) into report text.
"""

from __future__ import annotations

import json
import shlex
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from spap.config.experiments import PUBLISHED
from spap.experiments.claims import Claim
from spap.experiments.mechanism import interval_text

RARE_SHARE = 0.05  # [-] ours: a share of choices below this "rarely" depends on the draw


def publish_command(name: str) -> str:
    """How to make and publish the run ``name``."""
    run = PUBLISHED[name]
    override = "".join(f" {shlex.quote(o)}" for o in run.overrides)
    return f"`python -m pipelines.{run.pipeline}{override}`, then `python -m pipelines.publish {name}=DIR`"


@dataclass(frozen=True)
class Published:
    """The published runs the report reads (``outputs/published/NAME/``)."""

    folder: Path

    def has(self, name: str) -> bool:
        return (self.folder / name / "manifest.json").is_file()

    def claims(self, name: str) -> list[Claim]:
        """A run's claims, as its pipeline wrote them to claims.json."""
        return [Claim(**c) for c in json.loads((self.folder / name / "claims.json").read_text())]

    def holding(self, name: str) -> set[str]:
        """The statements of a run's claims that hold."""
        return {claim.text for claim in self.claims(name) if claim.holds}

    def table(self, name: str, file: str) -> pd.DataFrame:
        return pd.read_csv(self.folder / name / file)

    def provenance(self, name: str) -> str:
        manifest = json.loads((self.folder / name / "manifest.json").read_text())
        commit = ((manifest.get("git") or {}).get("commit") or "unknown")[:10]
        overrides = " ".join(manifest.get("overrides", [])) or "none"
        return (
            f"`python -m pipelines.{manifest.get('pipeline', name)}` (overrides: `{overrides}`), "
            f"{manifest.get('episodes', '?')} episodes per row, commit {commit}, finished "
            f"{manifest.get('finished_utc', '?')}; files in `{self.folder / name}/`"
        )


def difference(
    paired: pd.DataFrame, a: str, b: str, horizon: float | None = None
) -> pd.Series | None:
    rows = paired[(paired["a"] == a) & (paired["b"] == b)]
    if horizon is not None and (rows["reward_horizon_s"] >= 0).any():
        rows = rows[rows["reward_horizon_s"] == horizon]
    return None if rows.empty else rows.iloc[0]


def difference_text(row: pd.Series | None) -> str:
    if row is None:
        return "not measured"
    return (
        f"{interval_text(row.average_speed_diff, row.average_speed_diff_ci_low, row.average_speed_diff_ci_high)}"
        f" m/s ({row.identical_episodes} of {row.episodes} episodes identical)"
    )


def by_horizon(paired: pd.DataFrame, a: str, b: str) -> str:
    rows = paired[(paired["a"] == a) & (paired["b"] == b)]
    if rows.empty:
        return "not measured"
    return "; ".join(
        ("" if r.reward_horizon_s < 0 else f"{r.reward_horizon_s:g} s: ") + difference_text(r)
        for _, r in rows.iterrows()
    )


def spap_minus_text(row: pd.Series) -> str:
    """SPAP minus the planner of a Table I run's ``paired_vs_spap.csv`` row (which holds planner - SPAP): the
    difference of average speeds and its interval."""
    return interval_text(
        -row.average_speed_diff, -row.average_speed_diff_ci_high, -row.average_speed_diff_ci_low
    )


def significant(row: pd.Series | None) -> bool:
    return row is not None and row.average_speed_diff_ci_low > 0


def sampling_reading(published: Published, name: str = "table2", label: str = "") -> list[str]:
    """Table II's own sampling check of run ``name`` (its heading adds ``label``): how much SPAP's choice
    depends on its draw of N_s samples."""
    path = published.folder / name / "sampling.csv"
    if not path.is_file():
        return []
    check = pd.read_csv(path)
    parts = [
        f"N_s = {r.n_samples}: {100 * r.choice_changed_share:.2f}% of choices change, "
        f"{r.accel_lost_mps2:.4f} m/s^2 lost"
        for r in check.itertuples()
    ]
    largest = float(check["choice_changed_share"].max())
    verdict = (
        f"At most {100 * largest:.1f}% of choices depend on the draw at any N_s, so the speed has little room "
        "to rise with N_s"
        if largest < RARE_SHARE
        else f"Up to {100 * largest:.1f}% of choices depend on the draw"
    )
    title = "Table II's sampling check" + label
    return [
        f"### How much SPAP's choice depends on its N_s samples ({title})",
        "",
        "The check redraws N_s of 1,000 reference samples per decision: "
        + "; ".join(parts)
        + f" ({int(check['decisions'].iloc[0])} decisions). {verdict}"
        + (
            "; the reward horizons and Q readings below are what could make the samples matter."
            if name == "table2"
            else "."
        ),
        "",
    ]
