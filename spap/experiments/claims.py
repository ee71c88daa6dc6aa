"""The paper's claims (docs/targets.md), checked on our own results: holds / does not hold, with the numbers.

Speed orderings are judged on paired differences over the same episodes: "A > B"
holds when the mean of A - B is positive, and the 95 % interval says whether that
is also significant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats as _stats

from spap.config.schema import ScenarioConfig
from spap.experiments.paper import paper_table1
from spap.sweep.stats import paired_difference

# The planners each claim is about, read off the paper's Table I (spap/data/paper_table1.csv), in its row order.
_PAPER = paper_table1()
# fastest first
SPEED_ORDER = tuple(_PAPER.sort_values("average_speed", ascending=False, kind="stable")["planner"])
ALWAYS_SAFE = tuple(_PAPER.loc[_PAPER["safety_rate"] == 1.0, "planner"])
SOMETIMES_UNSAFE = tuple(
    _PAPER.loc[_PAPER["safety_rate"] < 1.0].sort_values("safety_rate", kind="stable")["planner"]
)
# [m/s] the paper's v_d: its IDM rows end below it
PAPER_DESIRED_SPEED_MPS = ScenarioConfig.desired_speed
# [m/s] ours: "near the 30 m/s limit" for the final speeds of MPC and SPAP rows
NEAR_LIMIT_MPS = 28.0
SPEED_AIM_MPS = 1.0  # [m/s] docs/targets.md: every speed within 1 m/s of the paper's
SAFETY_AIM = 0.015  # docs/targets.md: IDM1/IDM2 safety within 1.5 points of the paper's


@dataclass(frozen=True)
class Claim:
    """One checked statement; ``checked`` is False when the run cannot decide it (episodes failed), and such
    a claim never holds."""

    text: str
    holds: bool
    evidence: str
    checked: bool = True


def verdict(claim: Claim) -> str:
    """How the report words a claim's outcome."""
    if not claim.checked:
        return "not checked"
    return "holds" if claim.holds else "does not hold"


def unchecked(claims: list[Claim], failures: pd.DataFrame) -> list[Claim]:
    """``claims`` of a run in which the episodes of ``failures`` failed: none holds, each says why, and a first
    claim states that not every episode ran."""
    counts = ", ".join(
        f"{planner} {n}" for planner, n in failures.groupby("planner", sort=False).size().items()
    )
    note = f"{len(failures)} episode(s) failed and are missing from every statistic ({counts}; failures.csv)"
    return [
        Claim("every episode of every row ran to its end", False, note),
        *(
            Claim(c.text, False, f"not checked: {note}. {c.evidence}", checked=False)
            for c in claims
        ),
    ]


def report(title: str, claims: list[Claim]) -> str:
    """Markdown: a line per claim, then how many hold."""
    lines = [f"# {title}", ""]
    for claim in claims:
        lines.append(f"- **{verdict(claim)}**: {claim.text}. {claim.evidence}")
    held = sum(claim.holds for claim in claims)
    lines += ["", f"{held} of {len(claims)} claims hold."]
    return "\n".join(lines) + "\n"


def _by_planner(episodes: pd.DataFrame) -> dict[str, pd.DataFrame]:
    return {
        name: group.set_index("episode").sort_index() for name, group in episodes.groupby("planner")
    }


def _order_check(groups: dict[str, pd.DataFrame], order: list[str]) -> tuple[list[str], list[str]]:
    """(each adjacent pair's paired difference as text, the pairs "A > B" that fail) for average speed
    strictly decreasing along ``order`` (paired, same episodes)."""
    failures, parts = [], []
    for faster, slower in zip(order, order[1:]):
        a, b = groups[faster], groups[slower]
        common = a.index.intersection(b.index)
        mean, low, high = paired_difference(
            a.loc[common, "average_speed"], b.loc[common, "average_speed"]
        )
        parts.append(f"{faster} - {slower} = {mean:+.2f} [{low:+.2f}, {high:+.2f}]")
        if not mean > 0:
            failures.append(f"{faster} > {slower}")
    return parts, failures


def _ordering(groups: dict[str, pd.DataFrame], order: list[str]) -> Claim:
    """Average speed strictly decreasing along ``order``, with every paired difference as evidence."""
    parts, failures = _order_check(groups, order)
    evidence = (
        "paired differences (m/s, 95% CI): "
        + "; ".join(parts)
        + (f". Fails: {', '.join(failures)}" if failures else "")
    )
    return Claim(f"average speed {' > '.join(order)}", not failures, evidence)


def table1_claims(
    table: pd.DataFrame,
    episodes: pd.DataFrame,
    desired_speed_mps: float,
    against_paper: bool = True,
) -> list[Claim]:
    """Table I's pattern on the rows present (a claim about a missing row is left out); the baselines' final
    speeds are judged against S's (and IDM's) desired speed ``desired_speed_mps``. ``against_paper``: also the
    aims of matching the paper's numbers (not in a scenario of ours, such as traffic)."""
    rows = table.set_index("planner")
    present = set(rows.index)
    claims = []
    unsafe_rows = [name for name in SOMETIMES_UNSAFE if name in present]
    if len(unsafe_rows) == len(SOMETIMES_UNSAFE):
        rates = [rows.loc[name, "safety_rate"] for name in unsafe_rows]
        claims.append(
            Claim(
                f"safety {' < '.join(unsafe_rows)} < 100%",
                bool(all(np.diff(rates) > 0) and rates[-1] < 1.0),
                ", ".join(f"{name} {100 * r:.2f}%" for name, r in zip(unsafe_rows, rates)),
            )
        )
    safe_rows = [name for name in ALWAYS_SAFE if name in present]
    if safe_rows:
        unsafe = {name: _unsafe_count(rows.loc[name]) for name in safe_rows}
        failed = {name: int(rows.loc[name].get("failed_episodes", 0)) for name in safe_rows}
        evidence = "unsafe episodes: " + ", ".join(f"{k} {v}" for k, v in unsafe.items())
        if any(failed.values()):  # an episode that did not run is not a safe one
            evidence += "; failed episodes (not counted as safe): " + ", ".join(
                f"{k} {v}" for k, v in failed.items() if v
            )
        claims.append(
            Claim(
                f"exactly 100% safe (zero unsafe episodes): {', '.join(safe_rows)}",
                not any(unsafe.values()) and not any(failed.values()),
                evidence,
            )
        )
    order = [name for name in SPEED_ORDER if name in present]
    if len(order) >= 2:
        claims.append(_ordering(_by_planner(episodes), order))
    fast = [
        name
        for name in _PAPER.loc[_PAPER["final_speed"] >= NEAR_LIMIT_MPS, "planner"]
        if name in present
    ]
    if fast:
        finals = {name: rows.loc[name, "final_speed"] for name in fast}
        claims.append(
            Claim(
                f"final speeds of {', '.join(fast)} near the 30 m/s limit (>= {NEAR_LIMIT_MPS:g} m/s, ours)",
                all(v >= NEAR_LIMIT_MPS for v in finals.values()),
                ", ".join(f"{k} {v:.2f}" for k, v in finals.items()),
            )
        )
    slow = [
        name
        for name in _PAPER.loc[_PAPER["final_speed"] < PAPER_DESIRED_SPEED_MPS, "planner"]
        if name in present
    ]
    if slow:
        finals = {name: rows.loc[name, "final_speed"] for name in slow}
        claims.append(
            Claim(
                f"final speeds of {', '.join(slow)} below {desired_speed_mps:g} m/s",
                all(v < desired_speed_mps for v in finals.values()),
                ", ".join(f"{k} {v:.2f}" for k, v in finals.items()),
            )
        )
    if against_paper:
        claims += _paper_aims(rows)
    return claims


def _unsafe_count(row: pd.Series) -> int:
    """Unsafe episodes of a summary row (a row whose every episode failed has none that ran)."""
    return 0 if row["episodes"] == 0 else int(round(row["episodes"] * (1 - row["safety_rate"])))


def _paper_aims(rows: pd.DataFrame) -> list[Claim]:
    """The aims of docs/targets.md: speeds within 1 m/s of the paper's, IDM1/IDM2 safety within 1.5 points."""
    if "paper_average_speed" not in rows:
        return []
    with_paper = rows.dropna(subset=["paper_average_speed"])
    off = []
    for name, row in with_paper.iterrows():
        for metric in ("average_speed", "final_speed"):
            delta = row[metric] - row[f"paper_{metric}"]
            if abs(delta) > SPEED_AIM_MPS:
                off.append(f"{name} {metric.replace('_', ' ')} {delta:+.2f}")
    claims = [
        Claim(
            f"(aim) every average and final speed within {SPEED_AIM_MPS:g} m/s of the paper's",
            not off,
            "outside: " + ", ".join(off) if off else "all within",
        )
    ]
    idm = [name for name in SOMETIMES_UNSAFE if name in with_paper.index]
    if idm:
        deltas = {
            name: with_paper.loc[name, "safety_rate"] - with_paper.loc[name, "paper_safety_rate"]
            for name in idm
        }
        claims.append(
            Claim(
                f"(aim) {' and '.join(idm)} safety within {100 * SAFETY_AIM:g} points of the paper's",
                all(abs(d) <= SAFETY_AIM for d in deltas.values()),
                ", ".join(f"{k} {100 * d:+.2f} points" for k, d in deltas.items()),
            )
        )
    return claims


def figure_p1_claims(figure: pd.DataFrame, episodes: pd.DataFrame) -> list[Claim]:
    """Fig. 2: IDM1/IDM2 safety lowest at the smallest p1 and rising; the others 100%; Table I's speed order."""
    claims = []
    for name in SOMETIMES_UNSAFE:
        curve = figure[figure["planner"] == name].sort_values("p1")
        if len(curve) < 2:
            continue
        rates = curve["safety_rate"].to_numpy()
        rho = (
            float(_stats.spearmanr(curve["p1"], rates).statistic)
            if np.ptp(rates) > 0
            else float("nan")
        )
        lowest = bool(rates[0] <= rates.min() + 1e-12)
        claims.append(
            Claim(
                f"{name} safety lowest at p1 = {curve['p1'].iloc[0]:g} and rising with p1",
                lowest and rho > 0,
                f"safety {', '.join(f'{100 * r:.1f}%' for r in rates)} at p1 = "
                f"{', '.join(f'{p:g}' for p in curve['p1'])}; Spearman rho {rho:.2f}",
            )
        )
    safe = [name for name in ALWAYS_SAFE if name in set(figure["planner"])]
    if safe:
        bad = figure[
            figure["planner"].isin(safe) & (figure["safety_rate"].fillna(0.0) < 1.0)
        ]  # NaN: none ran
        claims.append(
            Claim(
                f"{', '.join(safe)} 100% safe at every p1",
                bad.empty,
                "all 100%"
                if bad.empty
                else "below 100%: "
                + ", ".join(
                    f"{r.planner} at p1 = {r.p1:g} ({100 * r.safety_rate:.2f}%)"
                    for r in bad.itertuples()
                ),
            )
        )
    order = [name for name in SPEED_ORDER if name in set(figure["planner"])]
    if len(order) >= 2:
        failing = []
        for p1, group in episodes.groupby("p1_setting"):
            failures = _order_check(_by_planner(group), order)[1]
            if failures:
                failing.append(f"p1 = {p1:g}: {', '.join(failures)}")
        claims.append(
            Claim(
                f"average speed {' > '.join(order)} at every p1",
                not failing,
                "fails at " + "; ".join(failing) if failing else "holds at every p1",
            )
        )
    return claims


CONTROL_STEP_S = 0.1  # [s] paper Sec. IV: the control step, the real-time budget of one step


def real_time_claim(table: pd.DataFrame) -> Claim:
    """Table II's real-time statement: the time cost per control step (planner and simulator) at N_s = 50
    is below the 0.1 s control step (paper Sec. IV-C)."""
    rows = table.set_index("n_samples")["time_cost_s"]
    at_50 = rows.get(50)
    return Claim(
        f"real time: the time cost per control step at N_s = 50 is below the {CONTROL_STEP_S:g} s control step",
        bool(at_50 is not None and at_50 < CONTROL_STEP_S),
        "time cost per step "
        + ", ".join(f"{1e3 * t:.2f} ms at N_s = {int(n)}" for n, t in rows.items()),
    )


def table2_claims(table: pd.DataFrame) -> list[Claim]:
    """Table II: time grows (roughly linearly) with N_s; speed rises to N_s = 50, then flattens; always safe."""
    rows = table.sort_values("n_samples")
    n, time_s, speed = (
        rows[c].to_numpy(dtype=float) for c in ("n_samples", "time_cost_s", "average_speed")
    )
    claims = []
    if len(rows) >= 2:
        fit = _stats.linregress(n, time_s)
        claims.append(
            Claim(
                "time cost per control step grows with N_s, roughly linearly",
                bool(np.all(np.diff(time_s) > 0) and fit.rvalue**2 >= 0.9),
                f"{', '.join(f'{t * 1e3:.2f} ms' for t in time_s)} at N_s = "
                f"{', '.join(str(int(k)) for k in n)}; linear fit R^2 = {fit.rvalue**2:.3f}",
            )
        )
    if {10, 50}.issubset(set(n.astype(int))):
        at = dict(zip(n.astype(int), speed))
        rise = at[50] - at[10]
        later = [at[k] - at[50] for k in n.astype(int) if k > 50]
        flat = all(abs(d) < abs(rise) for d in later) if later else True
        claims.append(
            Claim(
                "average speed rises from N_s = 10 to 50, then flattens",
                bool(rise > 0 and flat),
                f"N_s = 10 -> 50: {rise:+.3f} m/s; beyond 50: "
                + (", ".join(f"{d:+.3f}" for d in later) if later else "no rows"),
            )
        )
    claims.append(real_time_claim(rows))
    unsafe = rows[rows["safety_rate"].fillna(0.0) < 1.0]  # NaN: no episode ran
    claims.append(
        Claim(
            "100% safe at every N_s",
            unsafe.empty,
            "all 100%"
            if unsafe.empty
            else "below 100% at N_s = " + ", ".join(str(int(k)) for k in unsafe["n_samples"]),
        )
    )
    return claims
