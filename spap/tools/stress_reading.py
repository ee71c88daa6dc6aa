"""docs/reproduction.md's "beyond the paper" reading of the published stress run, from its tables.

For each perturbation: the largest size at which SPAP and MPC are still 100 % safe on the run's episodes,
their safety at the largest size (with IDM3's, the planner that only ever follows), and the smallest margin
on the safety threshold that made each 100 % safe again where it broke, with what it cost. Every number is
read from ``stress.csv`` and ``stress_margin.csv``; nothing here is typed by hand.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

READ_PLANNERS = (
    "SPAP",
    "MPC",
)  # the planners the theorem (or its premise) covers, read side by side
FOLLOWER = (
    "IDM3"  # the baseline that only ever follows: what bending an assumption does without planning
)
WHAT_IT_BENDS = {
    "position_noise_bounded": "S's position is observed exactly",
    "position_noise_gaussian": "S's position is observed exactly",
    "speed_noise_bounded": "S's speed is observed exactly",
    "speed_noise_gaussian": "S's speed is observed exactly",
    "actuation_delay": "the commanded acceleration acts at once",
    "actuation_lag": "the commanded acceleration acts at once",
    "braking_shortfall": "the ego brakes at a_min when it asks to",
    "lc_noise_excess": "S's lane-change points lie within the noise bound",
    "q_a_excess": "S's aggressiveness lies within [-1, 1]",
    "s_brake": "S follows its speed law",
}


def _rate(value: float) -> str:
    return f"{100 * value:.2f} %"


def _size(value: float, unit: str) -> str:
    return f"{value:g} {unit}".strip() if isinstance(unit, str) else f"{value:g}"


def holds_up_to(rows: pd.DataFrame) -> tuple[float | None, pd.Series | None]:
    """(the largest size up to which a planner is 100 % safe at every size, the first row where it is not)
    of one planner's rows of one perturbation, sorted by size (None, row: unsafe already unperturbed)."""
    held = None
    for _, row in rows.sort_values("size").iterrows():
        if row["unsafe_episodes"] > 0:
            return held, row
        held = float(row["size"])
    return held, None


def margin_text(margins: pd.DataFrame, perturbation: str, planner: str) -> str:
    """The smallest margin that made ``planner`` 100 % safe at the perturbation's margin size, with its speed
    cost; or what the largest margin reached."""
    rows = margins[(margins["perturbation"] == perturbation) & (margins["planner"] == planner)]
    if rows.empty:
        return "-"
    rows = rows.sort_values("margin_m")
    if rows["safety_rate_without"].iloc[0] >= 1.0:
        return "not needed"
    enough = rows[rows["safety_rate"] >= 1.0]
    if enough.empty:
        last = rows.iloc[-1]
        return f"none measured ({last['margin_m']:g} m: {_rate(last['safety_rate'])})"
    first = enough.iloc[0]
    return (
        f"{first['margin_m']:g} m, {first['average_speed_diff']:+.2f} "
        f"[{first['average_speed_diff_ci_low']:+.2f}, {first['average_speed_diff_ci_high']:+.2f}] m/s"
    )


def stress_reading(folder: Path) -> list[str]:
    """The section's lines from the published stress run in ``folder``."""
    table = pd.read_csv(folder / "stress.csv")
    margins = pd.read_csv(folder / "stress_margin.csv")
    plain = table[table["margin_m"] == 0]
    unperturbed = plain[plain["perturbation"] == "none"]
    episodes = int(plain["episodes"].min())
    lines = [
        "### Beyond the paper: where the guarantee ends (ours)",
        "",
        "Each perturbation bends one assumption of Theorem 3.1 by a growing amount, on the same "
        f"{episodes:,} episodes per cell for every planner and size (size 0 is the unperturbed run; "
        '[stress tests](stress.md)). "100 % up to" is the largest size at which every episode was safe; '
        "the margin is the smallest one measured (on the safety threshold, above d_m) that made the planner "
        "100 % safe again at the perturbation's margin size, with its average-speed cost against the same "
        "planner without it on the same episodes.",
        "",
        "| perturbation (bends: ...) | planner | 100 % up to | at the first size that breaks | "
        f"{FOLLOWER} there | margin that restores it |",
        "|---|---|---|---|---|---|",
    ]
    summary: list[str] = []
    broke_by: dict[str, dict[str, float | None]] = {}
    follower_rates: list[float] = []
    for perturbation in [p for p in plain["perturbation"].unique() if p != "none"]:
        rows = pd.concat([plain[plain["perturbation"] == perturbation], unperturbed])
        unit = rows["unit"].dropna().iloc[0] if rows["unit"].notna().any() else ""
        broke = {}
        for planner in READ_PLANNERS:
            held, first = holds_up_to(rows[rows["planner"] == planner])
            broke[planner] = None if first is None else float(first["size"])
            follower = (
                rows.iloc[0:0]
                if first is None
                else rows[(rows["planner"] == FOLLOWER) & (rows["size"] == first["size"])]
            )
            follower_rates += [float(rate) for rate in follower["safety_rate"]]
            lines.append(
                f"| {perturbation} ({WHAT_IT_BENDS.get(perturbation, '?')}) | {planner} | "
                f"{'-' if held is None else _size(held, unit)} | "
                + (
                    "never, at every size measured"
                    if first is None
                    else f"{_size(first['size'], unit)}: {_rate(first['safety_rate'])} "
                    f"[{100 * first['safety_rate_ci_low']:.2f}, {100 * first['safety_rate_ci_high']:.2f}]"
                )
                + f" | {_rate(follower['safety_rate'].iloc[0]) if not follower.empty else '-'} | "
                f"{margin_text(margins, perturbation, planner)} |"
            )
        broke_by[perturbation] = broke
        summary.append(_compare(perturbation, broke, unit))
    tally = _tally(broke_by, all(rate >= 1.0 for rate in follower_rates))
    return lines + ["", tally + _closest(plain[plain["size"] == 0]), "", *summary, ""]


def _closest(unperturbed: pd.DataFrame) -> str:
    """How close each read planner (and the follower) came to S unperturbed: the slack a perturbation eats."""
    if "smallest_gap_m" not in unperturbed:
        return ""
    gaps = unperturbed.drop_duplicates("planner").set_index("planner")["smallest_gap_m"]
    shown = [f"{name} {gaps[name]:.3f} m" for name in (*READ_PLANNERS, FOLLOWER) if name in gaps]
    return (
        " Unperturbed, the smallest gap to S in the ego's lane over all episodes was "
        + ", ".join(shown)
        + " (d_m is the scenario's min_gap_m)."
    )


def _compare(perturbation: str, broke: dict[str, float | None], unit: str) -> str:
    """One sentence: which of SPAP and MPC lost its guarantee first under ``perturbation``."""
    spap, mpc = broke["SPAP"], broke["MPC"]
    if spap is None and mpc is None:
        return f"- {perturbation}: SPAP and MPC stayed 100 % safe at every size measured."
    if spap is not None and mpc is not None and math.isclose(spap, mpc):
        return f"- {perturbation}: SPAP and MPC both broke at {_size(spap, unit)}."
    first = min((s, p) for p, s in broke.items() if s is not None)
    other = "MPC" if first[1] == "SPAP" else "SPAP"
    later = broke[other]
    return f"- {perturbation}: {first[1]} broke first, at {_size(first[0], unit)}; " + (
        f"{other} held at every size measured."
        if later is None
        else f"{other} at {_size(later, unit)}."
    )


def _tally(broke_by: dict[str, dict[str, float | None]], follower_safe: bool) -> str:
    """One paragraph: how often each planner broke first, held throughout, and what the follower did."""
    firsts = {"SPAP": 0, "MPC": 0, "both": 0}
    held = {"SPAP": 0, "MPC": 0}
    for broke in broke_by.values():
        spap, mpc = broke["SPAP"], broke["MPC"]
        held["SPAP"] += spap is None
        held["MPC"] += mpc is None
        if spap is not None and mpc is not None and math.isclose(spap, mpc):
            firsts["both"] += 1
        elif spap is not None and (mpc is None or spap < mpc):
            firsts["SPAP"] += 1
        elif mpc is not None:
            firsts["MPC"] += 1
    return (
        f"Of {len(broke_by)} perturbations, SPAP lost its 100 % first under {firsts['SPAP']}, MPC under "
        f"{firsts['MPC']}, both at the same size under {firsts['both']}; SPAP stayed 100 % safe at every size "
        f"of {held['SPAP']}, MPC of {held['MPC']}. {FOLLOWER}, which only ever follows, was "
        + ("100 % safe" if follower_safe else "not always 100 % safe")
        + " at every size where SPAP or MPC first broke."
    )
