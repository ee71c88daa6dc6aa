"""Where SPAP's lead comes from: paired ablations (probabilities, ExpectedReward, MPC's comfort) per reward horizon.

Every variant runs on the same episodes (same seed); a variant whose planner has a reward
horizon runs once per ``reward_horizons_s``. ``mechanism.csv`` holds each row's results,
``mechanism_paired.csv`` each comparison A - B per horizon (paired over episodes, 95 % t
intervals, and how many episodes are bit-identical between the two).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig

from spap.config.pipelines import VARIANT_KEYS
from spap.config.typed import plain
from spap.errors import ConfigError
from spap.experiments.claims import Claim
from spap.experiments.rows import Row, sweep_of
from spap.sweep.outputs import atomic_write_text, summarise, write_table
from spap.sweep.stats import paired_columns

HORIZON_KEY = "reward_horizon_s"  # the planner key a variant is run at each horizon of
# label of a variant whose planner has no reward horizon (runs once, compared at every horizon)
NO_HORIZON = -1.0


def rows(cfg: DictConfig) -> list[Row]:
    """Each variant, once per reward horizon if its planner has one."""
    out = []
    chosen = set(cfg.selected_variants)
    for name, spec in plain(cfg.variants).items():
        if chosen and name not in chosen:
            continue
        planner_keys = {k: v for k, v in spec.items() if k not in VARIANT_KEYS}
        known = sweep_of(spec["planner"]).planner
        for key, value in planner_keys.items():
            if key not in known:
                raise ConfigError(
                    f"variants.{name}.{key}",
                    value,
                    f"a key of planner {spec['planner']}: "
                    f"{', '.join(k for k in known if not k.startswith('_'))}",
                )
        labels = {"variant": name, "variant_label": spec.get("label", name)}
        common = dict(
            planner=spec["planner"],
            prediction=spec.get("prediction"),
            prediction_keys=dict(spec.get("prediction_keys", {})),
            scenario=dict(spec.get("scenario_keys", {})),
        )
        if HORIZON_KEY in known and HORIZON_KEY not in planner_keys:
            out += [
                Row(
                    key=f"{name}/reward_horizon_{h:g}s",
                    labels={**labels, HORIZON_KEY: float(h)},
                    planner_keys={**planner_keys, HORIZON_KEY: float(h)},
                    **common,
                )
                for h in cfg.reward_horizons_s
            ]
        else:  # no reward horizon, or one the variant fixes (compared at that horizon only)
            horizon = (
                float(planner_keys[HORIZON_KEY]) if HORIZON_KEY in planner_keys else NO_HORIZON
            )
            out.append(
                Row(
                    key=name,
                    labels={**labels, HORIZON_KEY: horizon},
                    planner_keys=planner_keys,
                    **common,
                )
            )
    return out


def table(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per (variant, reward horizon): safety and speeds with 95 % intervals."""
    parts = []
    for (variant, horizon), group in episodes.groupby(["variant", HORIZON_KEY], sort=False):
        summary = summarise(group)
        summary.insert(0, HORIZON_KEY, horizon)
        summary.insert(0, "variant_label", group["variant_label"].iloc[0])
        summary.insert(0, "variant", variant)
        summary["unsafe_episodes"] = int((~group["safe"].astype(bool)).sum())
        parts.append(summary)
    return pd.concat(parts, ignore_index=True)


def _episodes_at(episodes: pd.DataFrame, variant: str, horizon: float) -> pd.DataFrame | None:
    """``variant``'s episodes at ``horizon`` (its only row if it has no horizon), indexed by episode."""
    mine = episodes[episodes["variant"] == variant]
    at = mine[mine[HORIZON_KEY] == horizon]
    if at.empty:
        at = mine[mine[HORIZON_KEY] == NO_HORIZON]
    return None if at.empty else at.set_index("episode").sort_index()


def _has_horizon(episodes: pd.DataFrame, variant: str) -> bool:
    return bool((episodes.loc[episodes["variant"] == variant, HORIZON_KEY] != NO_HORIZON).any())


def paired(
    episodes: pd.DataFrame, comparisons: list[list[str]], horizons: list[float]
) -> pd.DataFrame:
    """Each comparison [A, B] at each horizon: A - B on the same episodes (once if neither has a horizon)."""
    out = []
    for a, b in comparisons:
        by_horizon = _has_horizon(episodes, a) or _has_horizon(episodes, b)
        for horizon in horizons if by_horizon else [NO_HORIZON]:
            first, second = _episodes_at(episodes, a, horizon), _episodes_at(episodes, b, horizon)
            if first is None or second is None:
                continue
            common = first.index.intersection(second.index)
            row: dict[str, Any] = {
                "a": a,
                "b": b,
                "a_label": first["variant_label"].iloc[0],
                "b_label": second["variant_label"].iloc[0],
                HORIZON_KEY: float(horizon),
                "episodes": len(common),
                **paired_columns(first.loc[common], second.loc[common]),
            }
            row["identical_episodes"] = int(
                (
                    first.loc[common, "average_speed"].to_numpy()
                    == second.loc[common, "average_speed"].to_numpy()
                ).sum()
            )
            row["a_unsafe"] = int((~first.loc[common, "safe"].astype(bool)).sum())
            row["b_unsafe"] = int((~second.loc[common, "safe"].astype(bool)).sum())
            out.append(row)
    return pd.DataFrame(out)


def _horizon_text(horizon: float) -> str:
    return "-" if horizon == NO_HORIZON else f"{horizon:g} s"


def interval_text(mean: float, low: float, high: float, digits: int = 3) -> str:
    """'+0.012 [+0.010, +0.014]': a paired difference and its interval."""
    return f"{mean:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"


def _markdown(results: pd.DataFrame, differences: pd.DataFrame) -> str:
    lines = [
        "Each variant on the same episodes; a reward horizon of '-' means the planner has none.",
        "",
        "| variant | reward horizon | episodes | safety rate | unsafe | average speed [95% CI] (m/s) | "
        "final speed [95% CI] (m/s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results.itertuples():
        lines.append(
            f"| {r.variant_label} | {_horizon_text(r.reward_horizon_s)} | {r.episodes} | "
            f"{100 * r.safety_rate:.2f}% | {r.unsafe_episodes} | {r.average_speed:.3f} "
            f"[{r.average_speed_ci_low:.3f}, {r.average_speed_ci_high:.3f}] | {r.final_speed:.3f} "
            f"[{r.final_speed_ci_low:.3f}, {r.final_speed_ci_high:.3f}] |"
        )
    lines += [
        "",
        "Paired differences A - B on the same episodes (95% t intervals); identical: episodes whose "
        "average speed is bit-identical for A and B.",
        "",
        "| A | B | reward horizon | episodes | average speed A - B (m/s) | final speed A - B (m/s) | "
        "identical | unsafe A / B |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in differences.itertuples():
        lines.append(
            f"| {r.a_label} | {r.b_label} | {_horizon_text(r.reward_horizon_s)} | {r.episodes} | "
            f"{interval_text(r.average_speed_diff, r.average_speed_diff_ci_low, r.average_speed_diff_ci_high)} | "
            f"{interval_text(r.final_speed_diff, r.final_speed_diff_ci_low, r.final_speed_diff_ci_high)} | "
            f"{r.identical_episodes} | {r.a_unsafe} / {r.b_unsafe} |"
        )
    return "\n".join(lines) + "\n"


def claims_of(results: pd.DataFrame, differences: pd.DataFrame) -> list[Claim]:
    """For each comparison, "A is faster than B" (interval above 0) at every horizon measured; then safety."""
    claims = []
    for _, group in differences.groupby(["a", "b"], sort=False):
        parts = [
            f"{_horizon_text(r.reward_horizon_s)}: "
            + interval_text(
                r.average_speed_diff, r.average_speed_diff_ci_low, r.average_speed_diff_ci_high
            )
            for r in group.itertuples()
        ]
        significant = bool((group["average_speed_diff_ci_low"] > 0).all())
        where = (
            " at each reward horizon measured" if (group[HORIZON_KEY] != NO_HORIZON).any() else ""
        )
        claims.append(
            Claim(
                f"{group['a_label'].iloc[0]} faster than {group['b_label'].iloc[0]}{where} "
                "(paired 95% interval above 0)",
                significant,
                "A - B (m/s) at reward horizon " + "; ".join(parts),
            )
        )
    unsafe = results[results["unsafe_episodes"] > 0]
    claims.append(
        Claim(
            "every variant 100% safe",
            unsafe.empty,
            "all 100%"
            if unsafe.empty
            else "unsafe: "
            + ", ".join(
                f"{r.variant_label} at {_horizon_text(r.reward_horizon_s)} ({r.unsafe_episodes})"
                for r in unsafe.itertuples()
            ),
        )
    )
    return claims


def render(
    run_dir: Path, episodes: pd.DataFrame, config: dict[str, Any], name: str = "mechanism"
) -> tuple[str, list[Claim]]:
    """Write NAME.csv, NAME_paired.csv and NAME.md (NAME: the experiment, mechanism or one built on it such as
    uncertain_speed); return the markdown and the claims."""
    results = table(episodes)
    horizons = [float(h) for h in config["reward_horizons_s"]]
    present = set(episodes["variant"])
    comparisons = [list(pair) for pair in config["comparisons"] if set(pair) <= present]
    differences = paired(episodes, comparisons, horizons)
    text = _markdown(results, differences)
    write_table(Path(run_dir), name, results, text)
    atomic_write_text(Path(run_dir) / f"{name}_paired.csv", differences.to_csv(index=False))
    return text, claims_of(results, differences)
