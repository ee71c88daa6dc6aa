"""docs/reproduction.md's traffic reading: the paper's questions asked again with K surrounding vehicles.

Three parts, each the published traffic run beside the default scenario's (K = 1) on the same seed: Table I
at every K published (safety and speeds, which of its claims hold), the mechanism's paired comparisons
at K = 3 against K = 1 (does speculating on the route probabilities matter once several vehicles may
enter?) and Table II's N_s trend. Every number is read from the runs' files; nothing is typed by hand.
"""

from __future__ import annotations

import pandas as pd

from spap.config.experiments import (
    PUBLISHED,
    TRAFFIC_MECHANISM,
    TRAFFIC_TABLE1,
    TRAFFIC_TABLE2,
)
from spap.tools.published import (
    Published,
    by_horizon,
    difference,
    difference_text,
    publish_command,
    sampling_reading,
    spap_minus_text,
)

GUARANTEED = ("MPC", "MPC+agg", "SPAP", "SPAP+agg")  # Theorem 3.1's planners (and MPC's robust QP)
# the mechanism's comparisons (variant names of conf/experiment/mechanism.yaml) the summary reads
PROBABILITIES = ("spap", "spap_uniform")  # true - uniform p: does speculating on p matter?
OVER_GREEDY = ("spap", "greedy")  # ExpectedReward over the largest safe action
AGG_GAINS = (("spap_agg", "spap", "SPAP"), ("mpc_agg", "mpc", "MPC"))  # what knowing q_a adds
DEFAULT_HORIZON_S = 1.0  # [s] SPAP's reward horizon in Table I
DEFAULT_TABLE1, DEFAULT_MECHANISM, DEFAULT_TABLE2 = "table1", "mechanism", "table2"  # K = 1


def _missing(name: str) -> str:
    return f"{PUBLISHED[name].title}: not published yet ({publish_command(name)})."


def _cell(row: pd.Series) -> str:
    return f"{100 * row.safety_rate:.2f} % / {row.average_speed:.2f} / {row.final_speed:.2f}"


def _table1_runs(published: Published) -> dict[int, str]:
    """K -> the published Table I run at K (K = 1 is the default scenario's)."""
    runs = {1: DEFAULT_TABLE1, **TRAFFIC_TABLE1}
    return {k: name for k, name in runs.items() if published.has(name)}


def table1_reading(published: Published) -> list[str]:
    """Table I at every published K: a planner per row, safety and speeds per K, and the claims per K."""
    runs = _table1_runs(published)
    lines = ["### Table I with K surrounding vehicles", ""]
    missing = [f"- {_missing(n)}" for n in TRAFFIC_TABLE1.values() if not published.has(n)]
    lines += [*missing, ""] if missing else []
    if not set(runs) - {1}:
        return lines
    tables = {k: published.table(n, "table1.csv").set_index("planner") for k, n in runs.items()}
    planners = list(tables[max(runs)].index)
    lines += [
        "Safety rate / average speed / final speed (m/s), every row on the same episodes of its K "
        "(vehicle 1 is the default scenario's S in every episode):",
        "",
        "| planner | " + " | ".join(f"K = {k}" for k in runs) + " |",
        "|---|" + "---|" * len(runs),
    ]
    lines += [
        f"| {p} | "
        + " | ".join(_cell(tables[k].loc[p]) if p in tables[k].index else "-" for k in runs)
        + " |"
        for p in planners
    ]
    lines.append("")
    unsafe = {
        k: [p for p in GUARANTEED if p in t.index and t.loc[p].safety_rate < 1]
        for k, t in tables.items()
    }
    broken = {k: ps for k, ps in unsafe.items() if ps}
    lines.append(
        f"{', '.join(GUARANTEED)}: 100 % safe at every K ({', '.join(str(k) for k in runs)}), as their "
        "guarantees say (Theorem 3.1 for SPAP; MPC's plans are robust over every vehicle's routes)."
        if not broken
        else "Below 100 % (their guarantees say they cannot be): "
        + "; ".join(f"K = {k}: {', '.join(ps)}" for k, ps in broken.items())
        + "."
    )
    gaps = []
    for k, name in runs.items():
        paired = published.table(name, "paired_vs_spap.csv").set_index("planner")
        if "MPC+agg" in paired.index:
            gaps.append(f"K = {k}: {spap_minus_text(paired.loc['MPC+agg'])}")
    lines += ["", "SPAP - MPC+agg, average speed (paired, m/s): " + "; ".join(gaps) + ".", ""]
    lines += [
        "The paper's pattern (Table I's checks; in traffic its numbers are not compared):",
        "",
    ]
    for k, name in runs.items():
        claims = [c for c in published.claims(name) if not c.text.startswith("(aim)")]
        failed = [c for c in claims if not c.holds]
        detail = "; ".join(f"{c.text} ({c.evidence})" for c in failed)
        lines.append(
            f"- K = {k}: {len(claims) - len(failed)} of {len(claims)} hold"
            + (f"; not: {detail}" if failed else "")
        )
    return lines + [""]


def _comparison_rows(traffic: pd.DataFrame, default: pd.DataFrame | None) -> list[str]:
    rows = []
    for _, r in traffic.iterrows():
        horizon = None if r.reward_horizon_s < 0 else float(r.reward_horizon_s)
        base = None if default is None else difference(default, r.a, r.b, horizon)
        shown = "-" if horizon is None else f"{horizon:g} s"
        rows.append(
            f"| {r.a_label} - {r.b_label} | {shown} | {difference_text(base)} | {difference_text(r)} |"
        )
    return rows


def _at(paired: pd.DataFrame | None, a: str, b: str, horizon: float | None) -> pd.Series | None:
    return None if paired is None else difference(paired, a, b, horizon)


def _value(row: pd.Series | None) -> str:
    return "not measured" if row is None else f"{row.average_speed_diff:+.3f} m/s"


def _compared(row: pd.Series, other: str) -> str:
    """'faster than OTHER' where A - B is above zero, 'slower' below, else neither, in words."""
    if row.average_speed_diff_ci_low > 0:
        return f"faster than {other}"
    if row.average_speed_diff_ci_high < 0:
        return f"slower than {other}"
    return f"no faster or slower than {other} (the interval holds zero)"


def mechanism_summary(traffic: pd.DataFrame, default: pd.DataFrame | None) -> list[str]:
    """The answers the comparisons give, K = 3 beside K = 1: true against uniform p at Table I's horizon and
    where it gains most, what ExpectedReward does there, and the +agg gains."""
    a, b = PROBABILITIES
    horizons = sorted(traffic.loc[(traffic.a == a) & (traffic.b == b), "reward_horizon_s"])
    if not horizons:
        return []
    lines = []
    first = difference(traffic, a, b, DEFAULT_HORIZON_S)
    if first is not None:
        lines.append(
            f"- At Table I's reward horizon ({DEFAULT_HORIZON_S:g} s), SPAP with the true route probabilities is "
            f"{_compared(first, 'with uniform ones')} at K = 3, {difference_text(first)}; at K = 1 "
            f"{_value(_at(default, a, b, DEFAULT_HORIZON_S))}."
        )
    gains = {h: row for h in horizons if (row := difference(traffic, a, b, h)) is not None}
    best = max(gains, key=lambda h: float(gains[h].average_speed_diff))
    gain, greedy = gains[best], _at(traffic, *OVER_GREEDY, best)
    lines.append(
        f"- The probabilities gain most at a reward horizon of {best:g} s: {difference_text(gain)} at K = 3 "
        f"against {_value(_at(default, a, b, best))} at K = 1"
        + (
            f"; at that horizon SPAP is {_compared(greedy, 'the worst-case greedy planner')} (the largest "
            f"safe action, no probabilities), {_value(greedy)}."
            if greedy is not None
            else "."
        )
    )
    for agg, plain, name in AGG_GAINS:  # SPAP's at every reward horizon; MPC has none
        if _at(traffic, agg, plain, None) is not None:
            before = "not measured" if default is None else by_horizon(default, agg, plain)
            lines.append(
                f"- Knowing q_a, {name}+agg - {name}: at K = 3 {by_horizon(traffic, agg, plain)}; "
                f"at K = 1 {before}."
            )
    return lines


def mechanism_reading(published: Published) -> list[str]:
    """The mechanism's comparisons at K = 3 beside the same comparisons at K = 1."""
    lines = ["### Does speculating on the route probabilities matter in traffic?", ""]
    if not published.has(TRAFFIC_MECHANISM):
        return lines + [_missing(TRAFFIC_MECHANISM), ""]
    traffic = published.table(TRAFFIC_MECHANISM, "mechanism_paired.csv")
    default = (
        published.table(DEFAULT_MECHANISM, "mechanism_paired.csv")
        if published.has(DEFAULT_MECHANISM)
        else None
    )
    lines += [
        "With one S the worst case over its routes is close to its expectation; with three vehicles that "
        "may each enter the ego's lane it need not be. Each comparison is A - B, average speed on the same "
        "episodes (m/s, 95 % interval), at each reward horizon of the mechanism run; K = 1 is the published "
        "default-scenario mechanism run:",
        "",
        "| comparison | reward horizon | K = 1 | K = 3 |",
        "|---|---|---|---|",
        *_comparison_rows(traffic, default),
        "",
        "What the comparisons answer:",
        "",
        *mechanism_summary(traffic, default),
        "",
    ]
    return lines


def table2_reading(published: Published) -> list[str]:
    """Table II's N_s trend at K = 3 beside K = 1, and its sampling check in traffic."""
    lines = ["### Table II's N_s trend in traffic", ""]
    if not published.has(TRAFFIC_TABLE2):
        return lines + [_missing(TRAFFIC_TABLE2), ""]
    runs = {1: DEFAULT_TABLE2, 3: TRAFFIC_TABLE2}
    tables = {
        k: published.table(n, "table2.csv").set_index("n_samples")
        for k, n in runs.items()
        if published.has(n)
    }
    ks = list(tables)
    lines += [
        "SPAP with every vehicle's route probabilities at Table II's (0.4, 0.4, 0.2), average speed "
        "(m/s, 95 % interval) and time per step (ms, timed in one process):",
        "",
        "| N_s | " + " | ".join(f"K = {k} speed | K = {k} time" for k in ks) + " |",
        "|---|" + "---|---|" * len(ks),
    ]
    for n in tables[3].index:
        cells = []
        for k in ks:
            if n not in tables[k].index:
                cells += ["-", "-"]
                continue
            r = tables[k].loc[n]
            cells += [
                f"{r.average_speed:.3f} [{r.average_speed_ci_low:.3f}, {r.average_speed_ci_high:.3f}]",
                f"{1000 * r.time_cost_s:.3f}",
            ]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    spans = {
        k: f"{t.average_speed.max() - t.average_speed.min():.3f} m/s at K = {k}"
        for k, t in tables.items()
    }
    half_width = (tables[3].average_speed_ci_high - tables[3].average_speed_ci_low).mean() / 2
    lines += [
        "",
        "Across N_s the average speed spans "
        + ", ".join(spans.values())
        + f" (each interval about "
        f"+-{half_width:.3f} m/s wide at K = 3); the time per step at N_s = {tables[3].index.max()} is "
        f"{tables[3].time_cost_s.iloc[-1] / tables[3].time_cost_s.iloc[0]:.1f}x that at N_s = "
        f"{tables[3].index.min()} at K = 3.",
        "",
    ]
    return lines + sampling_reading(published, TRAFFIC_TABLE2, ", in traffic, K = 3")


def traffic_reading(published: Published) -> list[str]:
    """The report's traffic section (docs/traffic.md describes the scenario)."""
    return [
        "## In traffic: the paper's questions with several surrounding vehicles (ours)",
        "",
        "`scenario=traffic`: K surrounding vehicles of S's kind, each with its own route probabilities, "
        "q_a and lane-change points (docs/traffic.md). The paper has one; these runs are ours.",
        "",
        *table1_reading(published),
        *mechanism_reading(published),
        *table2_reading(published),
    ]
