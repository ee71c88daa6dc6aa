"""Where the guarantee ends: every planner under each perturbation of the theorem's assumptions, at each size.

Every row runs the same episodes (same seed; each perturbation draws from a stream of its own), so a planner's
rows at two sizes, or two planners at one size, are paired. Size 0 is the unperturbed run, shared by every
perturbation. The margin rows raise SPAP's and MPC's safety threshold by each ``margin.margins_m`` under each
perturbation at its ``margin_at`` size, and without stress (what the margin costs on its own).

``stress.csv``: one row per (perturbation, size, planner, margin) with the safety rate (Wilson 95 %), the
average speed (t 95 %), the smallest gap and the share of episodes whose truth left the prediction's support.
``stress_margin.csv``: each margin row against the same planner without margin at that size (paired speed).
``stress.png``: a row of two panels per perturbation, safety rate and average speed against its size.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from spap.config.typed import plain
from spap.errors import ConfigError
from spap.experiments.claims import Claim
from spap.experiments.figure_p1 import line_style, save_figure
from spap.experiments.rows import Row, sweep_of
from spap.sweep.outputs import atomic_write_text, summarise, write_table
from spap.sweep.stats import paired_columns

NONE = "none"  # the perturbation label of the unperturbed rows (size 0 of every perturbation)
THRESHOLD_KEY = "safety_threshold_m"  # the planner key a margin raises
GUARANTEED = ("SPAP", "SPAP+agg", "MPC", "MPC+agg")  # Theorem 3.1's planners, as tables name them


def _size_text(size: float) -> str:
    return f"{size:g}"


def margin_size(spec: dict[str, Any]) -> Any:
    """The size a perturbation's margin rows run at: its ``margin_at``, else its largest (as written: an
    integer key keeps an integer)."""
    return spec.get("margin_at", spec["sizes"][-1])


def selected(config: Any) -> dict[str, Any]:
    """The run's perturbations: ``selected_perturbations`` of them, or all when it is empty."""
    raw = config["perturbations"]
    perturbations = plain(raw) if OmegaConf.is_config(raw) else dict(raw)
    chosen = list(config.get("selected_perturbations") or [])
    return {k: v for k, v in perturbations.items() if not chosen or k in chosen}


def _stress_keys(spec: dict[str, Any], size: float) -> dict[str, Any]:
    return {**dict(spec.get("set", {})), spec["key"]: size}


def rows(cfg: DictConfig) -> list[Row]:
    """Every planner unperturbed and at every size above 0 of every perturbation; then the margin rows of
    the margin planners that are among the run's planners."""
    perturbations = selected(cfg)
    threshold_m = float(cfg.scenario.min_gap_m)
    out = [
        Row(key=f"{NONE}/{name}", planner=name, labels=_labels(NONE, 0.0, 0.0))
        for name in cfg.planners
    ]
    for perturbation, spec in perturbations.items():
        out += [
            Row(
                key=f"{perturbation}/{_size_text(size)}/{name}",
                planner=name,
                labels=_labels(perturbation, size, 0.0),
                stress=_stress_keys(spec, size),
            )
            for size in spec["sizes"][1:]
            for name in cfg.planners
        ]
    for name in cfg.margin.planners:
        if name not in cfg.planners:  # no row without the margin to compare with
            continue
        if THRESHOLD_KEY not in sweep_of(name).planner:
            raise ConfigError(
                "margin.planners", list(cfg.margin.planners), f"planners with a {THRESHOLD_KEY} key"
            )
        for margin in cfg.margin.margins_m:
            keys = {THRESHOLD_KEY: threshold_m + float(margin)}
            suffix = f"{name}_margin_{_size_text(margin)}m"
            out.append(
                Row(
                    key=f"{NONE}/{suffix}",
                    planner=name,
                    labels=_labels(NONE, 0.0, margin),
                    planner_keys=keys,
                )
            )
            for perturbation, spec in perturbations.items():
                size = margin_size(spec)
                out.append(
                    Row(
                        key=f"{perturbation}/{_size_text(size)}/{suffix}",
                        planner=name,
                        labels=_labels(perturbation, size, margin),
                        stress=_stress_keys(spec, size),
                        planner_keys=keys,
                    )
                )
    return out


def _labels(perturbation: str, size: float, margin_m: float) -> dict[str, Any]:
    return {"perturbation": perturbation, "size": float(size), "margin_m": float(margin_m)}


def _cells(episodes: pd.DataFrame, perturbations: dict[str, Any]) -> pd.DataFrame:
    """The episodes of each perturbation's cells, the unperturbed rows counted as size 0 of each (the
    unperturbed margin rows stay under ``NONE``)."""
    unperturbed = episodes[(episodes["perturbation"] == NONE) & (episodes["margin_m"] == 0)]
    parts = [episodes[(episodes["perturbation"] == NONE) & (episodes["margin_m"] > 0)]]
    for name in perturbations:
        mine = episodes[episodes["perturbation"] == name]
        parts += [unperturbed.assign(perturbation=name), mine]
    return pd.concat(parts, ignore_index=True)


def table(episodes: pd.DataFrame, perturbations: dict[str, Any]) -> pd.DataFrame:
    """One row per (perturbation, size, planner, margin)."""
    out = []
    cells = _cells(episodes, perturbations)
    for (name, size, margin), group in cells.groupby(
        ["perturbation", "size", "margin_m"], sort=False
    ):
        summary = summarise(group)
        for row in summary.to_dict("records"):
            mine = group[group["planner"] == row["planner"]]
            told = int(mine["prediction_conservative"].notna().sum())  # episodes with a prediction
            out.append(
                {
                    "perturbation": name,
                    "size": float(size),
                    "unit": perturbations[name].get("unit", "") if name in perturbations else "",
                    "planner": row["planner"],
                    "margin_m": float(margin),
                    "episodes": row["episodes"],
                    "safety_rate": row["safety_rate"],
                    "safety_rate_ci_low": row["safety_rate_ci_low"],
                    "safety_rate_ci_high": row["safety_rate_ci_high"],
                    "unsafe_episodes": int((~mine["safe"].astype(bool)).sum()),
                    "average_speed": row["average_speed"],
                    "average_speed_ci_low": row["average_speed_ci_low"],
                    "average_speed_ci_high": row["average_speed_ci_high"],
                    "final_speed": row["final_speed"],
                    "smallest_gap_m": float(np.nanmin(mine["min_gap_m"]))
                    if mine["min_gap_m"].notna().any()
                    else float("nan"),
                    "unconservative_share": row["unconservative_prediction_episodes"] / told
                    if told
                    else float("nan"),
                    "failed_episodes": row["failed_episodes"],
                }
            )
    frame = pd.DataFrame(out)
    order = {NONE: -1, **{name: i for i, name in enumerate(perturbations)}}
    frame["_order"] = frame["perturbation"].map(order)
    return (
        frame.sort_values(["_order", "margin_m", "size"], kind="stable")
        .drop(columns="_order")
        .reset_index(drop=True)
    )


def margin_costs(episodes: pd.DataFrame, perturbations: dict[str, Any]) -> pd.DataFrame:
    """Each margin row against its planner without margin under the same perturbation and size (``NONE``:
    unperturbed): the paired speed it costs."""
    out = []
    with_margin = episodes[episodes["margin_m"] > 0]
    for (name, size, planner, margin), group in with_margin.groupby(
        ["perturbation", "size", "planner", "margin_m"], sort=False
    ):
        if name != NONE and name not in perturbations:
            continue
        bare = episodes[
            (episodes["perturbation"] == name)
            & (episodes["size"] == size)
            & (episodes["planner"] == planner)
            & (episodes["margin_m"] == 0)
        ]
        if bare.empty:
            continue
        a, b = group.set_index("episode").sort_index(), bare.set_index("episode").sort_index()
        common = a.index.intersection(b.index)
        out.append(
            {
                "perturbation": name,
                "size": float(size),
                "planner": planner,
                "margin_m": float(margin),
                "episodes": len(common),
                "safety_rate": float(a.loc[common, "safe"].mean()),
                "safety_rate_without": float(b.loc[common, "safe"].mean()),
                **paired_columns(a.loc[common], b.loc[common], ("average_speed",)),
            }
        )
    return pd.DataFrame(out)


def _rate_text(r: Any) -> str:
    return f"{100 * r.safety_rate:.2f}% [{100 * r.safety_rate_ci_low:.2f}, {100 * r.safety_rate_ci_high:.2f}]"


def _markdown(results: pd.DataFrame, costs: pd.DataFrame, perturbations: dict[str, Any]) -> str:
    lines = [
        "Safety rate [Wilson 95%], average speed, smallest gap and the share of episodes outside the "
        "prediction's support, per size of each perturbation (size 0: unperturbed, the same episodes).",
    ]
    bare = results[results["margin_m"] == 0]
    for name, spec in perturbations.items():
        mine = bare[bare["perturbation"] == name]
        unit = spec.get("unit", "")
        lines += [
            "",
            f"### {spec.get('label', name)} (`stress.{spec['key']}`, {unit})",
            "",
            "| planner | " + " | ".join(f"{_size_text(s)} {unit}" for s in spec["sizes"]) + " |",
            "|---|" + "---|" * len(spec["sizes"]),
        ]
        for planner, group in mine.groupby("planner", sort=False):
            by_size = {float(r.size): r for r in group.itertuples()}
            cells = [
                f"{100 * by_size[s].safety_rate:.2f}% / {by_size[s].average_speed:.2f} m/s"
                if s in by_size
                else "-"
                for s in map(float, spec["sizes"])
            ]
            lines.append(f"| {planner} | " + " | ".join(cells) + " |")
    if not costs.empty:
        lines += [
            "",
            "### Margins: the safety threshold raised by m, against the same planner without it",
            "",
            "| perturbation | size | planner | margin (m) | safety rate | without | average speed cost "
            "(m/s) [95% CI] |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in costs.itertuples():
            lines.append(
                f"| {r.perturbation} | {_size_text(r.size)} | {r.planner} | {_size_text(r.margin_m)} | "
                f"{100 * r.safety_rate:.2f}% | {100 * r.safety_rate_without:.2f}% | "
                f"{r.average_speed_diff:+.3f} [{r.average_speed_diff_ci_low:+.3f}, "
                f"{r.average_speed_diff_ci_high:+.3f}] |"
            )
    return "\n".join(lines) + "\n"


def claims_of(
    results: pd.DataFrame, costs: pd.DataFrame, perturbations: dict[str, Any]
) -> list[Claim]:
    """Theorem 3.1 unperturbed; for each perturbation, whether its planners stay 100 % safe at every size
    (with the largest size at which each still is); and whether a margin buys 100 % back, at what speed."""
    bare = results[results["margin_m"] == 0]
    guaranteed = [p for p in GUARANTEED if p in set(bare["planner"])]
    if not guaranteed:
        return []
    first = next(iter(perturbations))
    unperturbed = bare[(bare["perturbation"] == first) & (bare["size"] == 0)]
    unsafe = unperturbed[
        unperturbed["planner"].isin(guaranteed) & (unperturbed["unsafe_episodes"] > 0)
    ]
    claims = [
        Claim(
            f"{', '.join(guaranteed)} 100% safe without perturbation (Theorem 3.1)",
            unsafe.empty,
            "all 100%"
            if unsafe.empty
            else "unsafe: " + ", ".join(_rate_text(r) for r in unsafe.itertuples()),
        )
    ]
    for name, spec in perturbations.items():
        unit = spec.get("unit", "")
        mine = bare[(bare["perturbation"] == name) & bare["planner"].isin(guaranteed)]
        parts, holds = [], True
        for planner, group in mine.groupby("planner", sort=False):
            group = group.sort_values("size")
            safe = (group["unsafe_episodes"] == 0).to_numpy()
            broken = int(np.argmin(safe)) if not safe.all() else len(safe)
            holds = holds and bool(safe.all())
            largest = group["size"].iloc[broken - 1] if broken > 0 else None
            text = (
                f"{planner}: 100% up to {_size_text(largest)} {unit}"
                if largest is not None
                else planner
            )
            if broken < len(safe):
                r = group.iloc[broken]
                text += f", {_rate_text(r)} at {_size_text(r['size'])} {unit}"
            parts.append(text)
        claims.append(
            Claim(
                f"{', '.join(guaranteed)} stay 100% safe at every size of {spec.get('label', name)} "
                f"measured (up to {_size_text(spec['sizes'][-1])} {unit})",
                holds,
                "; ".join(parts),
            )
        )
    for name, spec in perturbations.items():
        claim = _margin_claim(name, spec, costs)
        if claim is not None:
            claims.append(claim)
    return claims


def _margin_claim(name: str, spec: dict[str, Any], costs: pd.DataFrame) -> Claim | None:
    """Whether a margin makes each margin planner that is unsafe at the perturbation's ``margin_at`` size 100 %
    safe again there, with the smallest such margin and its paired speed cost; None without margin rows."""
    size, unit, label = float(margin_size(spec)), spec.get("unit", ""), spec.get("label", name)
    mine = (
        costs[(costs["perturbation"] == name) & (costs["size"] == size)]
        if not costs.empty
        else costs
    )
    if mine.empty:
        return None
    parts, broken = [], []
    for planner, group in mine.groupby("planner", sort=False):
        if group["safety_rate_without"].iloc[0] == 1.0:
            parts.append(f"{planner}: already 100% without a margin")
            continue
        broken.append(planner)
        restored = group[group["safety_rate"] == 1.0].sort_values("margin_m")
        if restored.empty:
            widest = group.sort_values("margin_m").iloc[-1]
            parts.append(
                f"{planner}: no margin measured is enough ({_size_text(widest['margin_m'])} m: "
                f"{100 * widest['safety_rate']:.2f}%, from {100 * widest['safety_rate_without']:.2f}%)"
            )
            continue
        r = restored.iloc[0]
        parts.append(
            f"{planner}: {_size_text(r['margin_m'])} m (from {100 * r['safety_rate_without']:.2f}%), average "
            f"speed {r['average_speed_diff']:+.3f} [{r['average_speed_diff_ci_low']:+.3f}, "
            f"{r['average_speed_diff_ci_high']:+.3f}] m/s"
        )
    who = ", ".join(broken) if broken else ", ".join(mine["planner"].unique())
    holds = all(
        (mine.loc[mine["planner"] == planner, "safety_rate"] == 1.0).any() for planner in broken
    )
    return Claim(
        f"a margin on the safety threshold makes {who} 100% safe again under {label} at "
        f"{_size_text(size)} {unit}",
        holds,
        "; ".join(parts),
    )


def plot(results: pd.DataFrame, perturbations: dict[str, Any], path: Path) -> None:
    """Two panels per perturbation (safety rate, average speed against its size), one line per planner."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bare = results[results["margin_m"] == 0]
    n = len(perturbations)
    fig, axes = plt.subplots(n, 2, figsize=(10, 2.6 * n), constrained_layout=True, squeeze=False)
    for (ax_safe, ax_speed), (name, spec) in zip(axes, perturbations.items()):
        mine = bare[bare["perturbation"] == name]
        for index, (planner, curve) in enumerate(mine.groupby("planner", sort=False)):
            curve = curve.sort_values("size")
            style = line_style(index, planner, markersize=4)
            ax_safe.plot(curve["size"], 100 * curve["safety_rate"], **style)
            ax_safe.fill_between(
                curve["size"],
                100 * curve["safety_rate_ci_low"],
                100 * curve["safety_rate_ci_high"],
                alpha=0.12,
            )
            ax_speed.plot(curve["size"], curve["average_speed"], **style)
        xlabel = f"{spec.get('label', name)} ({spec.get('unit', '')})"
        ax_safe.set(xlabel=xlabel, ylabel="safety rate (%)")
        ax_speed.set(xlabel=xlabel, ylabel="average speed (m/s)")
        for ax in (ax_safe, ax_speed):
            ax.grid(alpha=0.3)
    axes[0][1].legend(loc="best", fontsize=7)
    episodes = int(bare["episodes"].min()) if not bare.empty else 0
    fig.suptitle(
        f"Where the guarantee ends: {episodes} episodes per point (95% Wilson interval shaded)",
        fontsize=9,
    )
    save_figure(fig, path, dpi=110)


def render(
    run_dir: Path, episodes: pd.DataFrame, config: dict[str, Any], name: str = "stress"
) -> tuple[str, list[Claim]]:
    """Write stress.csv, stress.md, stress_margin.csv and stress.png; return the markdown and the claims."""
    perturbations = selected(config)
    results = table(episodes, perturbations)
    costs = margin_costs(episodes, perturbations)
    text = _markdown(results, costs, perturbations)
    write_table(Path(run_dir), name, results, text)
    atomic_write_text(Path(run_dir) / f"{name}_margin.csv", costs.to_csv(index=False))
    plot(results, perturbations, Path(run_dir) / f"{name}.png")
    return text, claims_of(results, costs, perturbations)
