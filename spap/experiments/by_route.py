"""Final speed by S's route, and how often the ego ends ahead of S (ours, not in the paper).

On route 2 S stays in the ego's lane at v_d = 25 m/s, so a planner that stays behind it ends near 25 m/s; the
paper's final speeds (29.45 m/s for SPAP) imply that the ego passes S in most route-2 episodes. ``final_gap_m``
(d_S - d_E at the end, negative with the ego ahead) says which happened.
"""

from __future__ import annotations

import pandas as pd

COLUMNS = ["planner", "route", "episodes", "final_speed", "average_speed", "ends_ahead_share"]


def by_route(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per (planner, route): episodes, mean final and average speed [m/s], share ending ahead of S."""
    if "final_gap_m" not in episodes:
        return pd.DataFrame(columns=COLUMNS)
    rows = []
    for (planner, route), group in episodes.groupby(["planner", "route"], sort=False):
        rows.append(
            {
                "planner": planner,
                "route": int(route),
                "episodes": len(group),
                "final_speed": float(group["final_speed"].mean()),
                "average_speed": float(group["average_speed"].mean()),
                "ends_ahead_share": float((group["final_gap_m"] < 0).mean()),
            }
        )
    return (
        pd.DataFrame(rows, columns=COLUMNS)
        .sort_values(["route"], kind="stable")
        .reset_index(drop=True)
    )


def markdown(table: pd.DataFrame) -> list[str]:
    """The table as markdown lines (none for runs from before ``final_gap_m`` was recorded)."""
    if table.empty:
        return []
    lines = [
        "",
        "By S's route (ours, not in the paper): mean final and average speed, and the share of episodes in "
        "which the ego ends ahead of S (on route 2 S stays in the ego's lane at v_d):",
        "",
        "| planner | route | episodes | final speed (m/s) | average speed (m/s) | ego ends ahead of S |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r.planner} | {r.route} | {r.episodes} | {r.final_speed:.2f} | {r.average_speed:.2f} | "
        f"{100 * r.ends_ahead_share:.1f}% |"
        for r in table.itertuples()
    ]
    return lines
