"""The claims checks judge synthetic results the way docs/targets.md reads them."""

from __future__ import annotations

import numpy as np
import pandas as pd

from spap.experiments.claims import (
    Claim,
    figure_p1_claims,
    real_time_claim,
    report,
    table1_claims,
    table2_claims,
    unchecked,
    verdict,
)
from spap.experiments.table1 import with_paper
from spap.sweep.outputs import summarise

ORDER = ["SPAP+agg", "SPAP", "MPC+agg", "MPC", "IDM1", "IDM2", "IDM3"]


def _episodes(speeds: dict[str, float], unsafe: dict[str, int], n: int = 200) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.3, n)  # shared by every planner: paired differences are exact
    rows = []
    for name, speed in speeds.items():
        for k in range(n):
            rows.append(
                {
                    "episode": k,
                    "planner": name,
                    "safe": k >= unsafe.get(name, 0),
                    "average_speed": speed + noise[k],
                    "final_speed": speed + 1.0 + noise[k],
                    "plan_time_mean_s": 1e-4,
                    "plan_time_max_s": 1e-3,
                }
            )
    return pd.DataFrame(rows)


def _claims(episodes: pd.DataFrame) -> dict[str, bool]:
    table = with_paper(summarise(episodes))
    return {
        claim.text.split(" (")[0].split(":")[0]: claim.holds
        for claim in table1_claims(table, episodes, 25.0)
    }


PAPER_LIKE = {
    "IDM1": 24.7,
    "IDM2": 23.8,
    "IDM3": 23.0,
    "MPC": 28.0,
    "MPC+agg": 28.2,
    "SPAP": 28.4,
    "SPAP+agg": 28.6,
}


def test_the_papers_pattern_passes_the_pattern_claims() -> None:
    claims = _claims(_episodes(PAPER_LIKE, {"IDM1": 10, "IDM2": 6}))
    assert claims["safety IDM1 < IDM2 < 100%"]
    assert claims["exactly 100% safe"]
    assert claims[f"average speed {' > '.join(ORDER)}"]


def test_one_swapped_pair_or_one_unsafe_episode_fails_its_claim() -> None:
    swapped = {**PAPER_LIKE, "MPC+agg": 28.5}  # faster than SPAP
    claims = _claims(_episodes(swapped, {"IDM1": 10, "IDM2": 6, "SPAP": 1}))
    assert not claims[f"average speed {' > '.join(ORDER)}"]
    assert not claims["exactly 100% safe"]
    table = with_paper(summarise(_episodes(swapped, {})))
    ordering = [
        c
        for c in table1_claims(table, _episodes(swapped, {}), 25.0)
        if c.text.startswith("average speed")
    ][0]
    assert "Fails: SPAP > MPC+agg" in ordering.evidence


def test_table2_claims_read_trends() -> None:
    rising = pd.DataFrame(
        {
            "n_samples": [10, 25, 50, 100, 200],
            "time_cost_s": [0.03, 0.04, 0.07, 0.12, 0.22],
            "safety_rate": 1.0,
            "average_speed": [26.2, 26.8, 27.3, 27.31, 27.27],
        }
    )
    assert all(c.holds for c in table2_claims(rising))  # the paper's own Table II passes
    flat = rising.assign(
        time_cost_s=[0.03, 0.03, 0.03, 0.03, 0.03], average_speed=[27.0, 27.0, 26.9, 27.5, 26.0]
    )
    held = {c.text: c.holds for c in table2_claims(flat)}
    assert not held["time cost per control step grows with N_s, roughly linearly"]
    assert not held["average speed rises from N_s = 10 to 50, then flattens"]


def test_the_aims_name_each_speed_off_by_more_than_a_metre_per_second() -> None:
    """Final speeds are the average + 1 m/s here; the paper's finals differ from that, so only some miss."""
    near = dict(PAPER_LIKE)
    table = with_paper(summarise(_episodes(near, {"IDM1": 10, "IDM2": 6})))
    aims = {
        c.text: c
        for c in table1_claims(table, _episodes(near, {"IDM1": 10, "IDM2": 6}), 25.0)
        if c.text.startswith("(aim)")
    }
    speeds = aims["(aim) every average and final speed within 1 m/s of the paper's"]
    paper = table.set_index("planner")
    off = [
        (name, metric)
        for name, row in paper.iterrows()
        for metric in ("average_speed", "final_speed")
        if abs(row[metric] - row[f"paper_{metric}"]) > 1.0
    ]
    assert not speeds.holds and off
    for name, metric in off:
        assert f"{name} {metric.replace('_', ' ')}" in speeds.evidence
    safety = aims["(aim) IDM1 and IDM2 safety within 1.5 points of the paper's"]
    assert safety.holds  # 10 and 6 unsafe of 200: 95.0% and 97.0%, paper 94.73% and 96.57%
    worse = with_paper(summarise(_episodes(near, {"IDM1": 30, "IDM2": 6})))  # 85%: 9.7 points off
    held = {
        c.text: c.holds
        for c in table1_claims(worse, _episodes(near, {"IDM1": 30, "IDM2": 6}), 25.0)
    }
    assert not held["(aim) IDM1 and IDM2 safety within 1.5 points of the paper's"]


def _figure(
    rates: dict[str, list[float]], speeds: dict[str, float], p1s: list[float]
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A Fig. 2 table and its episodes: each planner's safety rate per p1, and speeds with a shared noise."""
    noise = np.random.default_rng(1).normal(0, 0.2, 100)
    rows, episodes = [], []
    for name, curve in rates.items():
        for p1, rate in zip(p1s, curve):
            rows.append(
                {"planner": name, "p1": p1, "safety_rate": rate, "average_speed": speeds[name]}
            )
            for k in range(100):
                episodes.append(
                    {
                        "episode": k,
                        "planner": name,
                        "p1_setting": p1,
                        "average_speed": speeds[name] + noise[k] + 0.1 * p1,
                    }
                )
    return pd.DataFrame(rows), pd.DataFrame(episodes)


def test_figure_p1_claims_read_the_curves() -> None:
    p1s = [0.0, 0.4, 0.8]
    speeds = {"IDM1": 24.5, "IDM2": 23.8, "SPAP": 28.0}
    rising = {"IDM1": [0.90, 0.93, 0.97], "IDM2": [0.93, 0.95, 0.99], "SPAP": [1.0, 1.0, 1.0]}
    held = {c.text: c.holds for c in figure_p1_claims(*_figure(rising, speeds, p1s))}
    assert held == {
        "IDM1 safety lowest at p1 = 0 and rising with p1": True,
        "IDM2 safety lowest at p1 = 0 and rising with p1": True,
        "SPAP 100% safe at every p1": True,
        "average speed SPAP > IDM1 > IDM2 at every p1": True,
    }
    falling = {**rising, "IDM1": [0.97, 0.93, 0.90], "SPAP": [1.0, 0.99, 1.0]}
    claims = {c.text: c for c in figure_p1_claims(*_figure(falling, {**speeds, "IDM2": 24.9}, p1s))}
    assert not claims["IDM1 safety lowest at p1 = 0 and rising with p1"].holds
    assert (
        not claims["SPAP 100% safe at every p1"].holds
        and "SPAP at p1 = 0.4" in claims["SPAP 100% safe at every p1"].evidence
    )
    ordering = claims["average speed SPAP > IDM1 > IDM2 at every p1"]
    assert not ordering.holds and "IDM1 > IDM2" in ordering.evidence


# ------------------------------------------------------------------ each claim at its boundary, its numbers
def _table1(**changes: dict[str, float]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Table I of the paper-like run, with ``changes`` = {column: {planner: value}} applied."""
    episodes = _episodes(PAPER_LIKE, {"IDM1": 10, "IDM2": 6})
    table = with_paper(summarise(episodes)).set_index("planner")
    for column, values in changes.items():
        for planner, value in values.items():
            table.loc[planner, column] = value
    return table.reset_index(), episodes


def _by_text(
    table: pd.DataFrame, episodes: pd.DataFrame, desired: float = 25.0
) -> dict[str, Claim]:
    return {c.text: c for c in table1_claims(table, episodes, desired)}


SAFETY = "safety IDM1 < IDM2 < 100%"


def test_the_idm_safety_claim_needs_both_below_100_and_rising() -> None:
    assert _by_text(*_table1())[SAFETY].holds
    assert not _by_text(*_table1(safety_rate={"IDM2": 1.0}))[SAFETY].holds  # exactly 100%
    assert not _by_text(*_table1(safety_rate={"IDM1": 0.99, "IDM2": 0.97}))[SAFETY].holds
    assert _by_text(*_table1())[SAFETY].evidence == "IDM1 95.00%, IDM2 97.00%"


def test_a_failed_episode_of_an_always_safe_row_fails_the_100_percent_claim_and_is_named() -> None:
    table, episodes = _table1(failed_episodes={"MPC": 2})
    claim = next(c for c in table1_claims(table, episodes, 25.0) if c.text.startswith("exactly"))
    assert not claim.holds
    assert claim.evidence.endswith("; failed episodes (not counted as safe): MPC 2")
    clean = next(c for c in table1_claims(*_table1(), 25.0) if c.text.startswith("exactly"))
    assert clean.holds and "failed" not in clean.evidence


def test_two_planners_are_enough_for_an_ordering() -> None:
    episodes = _episodes({"SPAP": 28.4, "MPC": 28.0}, {})
    claims = table1_claims(summarise(episodes), episodes, 25.0)
    assert [c.text for c in claims if c.text.startswith("average speed")] == [
        "average speed SPAP > MPC"
    ]


def test_final_speeds_near_the_limit_and_below_the_desired_speed_at_their_boundaries() -> None:
    near = "final speeds of MPC, MPC+agg, SPAP, SPAP+agg near the 30 m/s limit (>= 28 m/s, ours)"
    below = "final speeds of IDM1, IDM2, IDM3 below 25 m/s"
    at_limits = _by_text(*_table1(final_speed={"MPC": 28.0, "IDM1": 24.0, "IDM3": 24.99}))
    assert at_limits[near].holds and at_limits[below].holds
    assert "MPC 28.00" in at_limits[near].evidence and "IDM3 24.99" in at_limits[below].evidence
    assert not _by_text(*_table1(final_speed={"MPC": 27.99}))[near].holds
    idm = {"IDM1": 24.0, "IDM2": 24.0}
    assert not _by_text(*_table1(final_speed={**idm, "IDM3": 25.0}))[
        below
    ].holds  # v_d is not below


def test_the_aims_hold_at_exactly_their_tolerance_and_print_their_deltas() -> None:
    paper = _table1()[0].set_index("planner")
    exact = {
        "average_speed": {p: paper.loc[p, "paper_average_speed"] + 1.0 for p in paper.index},
        "final_speed": {p: paper.loc[p, "paper_final_speed"] - 1.0 for p in paper.index},
        "safety_rate": {"IDM1": paper.loc["IDM1", "paper_safety_rate"] + 0.01},
    }
    claims = _by_text(*_table1(**exact))
    speeds = claims["(aim) every average and final speed within 1 m/s of the paper's"]
    assert speeds.holds and speeds.evidence == "all within"
    safety = claims["(aim) IDM1 and IDM2 safety within 1.5 points of the paper's"]
    assert safety.evidence.startswith("IDM1 +1.00 points, IDM2 ")


def test_the_verdicts_and_the_report_of_claims() -> None:
    claims = [
        Claim("A", True, "a."),
        Claim("B", False, "b."),
        Claim("C", False, "c.", checked=False),
    ]
    assert [verdict(c) for c in claims] == ["holds", "does not hold", "not checked"]
    assert report("Title", claims) == (
        "# Title\n\n- **holds**: A. a.\n- **does not hold**: B. b.\n- **not checked**: C. c.\n\n"
        "1 of 3 claims hold.\n"
    )


def test_fig2s_claims_print_each_rate() -> None:
    figure, episodes = _figure(
        {"IDM1": [0.9, 0.95], "IDM2": [0.96, 0.98], "SPAP": [1.0, 1.0]},
        {"IDM1": 24.0, "IDM2": 23.0, "SPAP": 28.0},
        [0.0, 0.4],
    )
    idm1 = next(c for c in figure_p1_claims(figure, episodes) if c.text.startswith("IDM1"))
    assert idm1.holds and idm1.evidence.startswith("safety 90.0%, 95.0% at p1 = 0, 0.4")


def test_table2s_claims_at_their_boundaries() -> None:
    table = pd.DataFrame(
        {
            "n_samples": [10, 25, 50, 100],
            "time_cost_s": [0.0002, 0.0002, 0.0003, 0.0004],  # not strictly growing
            "safety_rate": 1.0,
            "average_speed": [27.0, 27.2, 27.4, 27.0],  # beyond 50 it falls by more than it rose
        }
    )
    held = {c.text: c for c in table2_claims(table)}
    assert not held["time cost per control step grows with N_s, roughly linearly"].holds
    flattens = held["average speed rises from N_s = 10 to 50, then flattens"]
    assert not flattens.holds and flattens.evidence.endswith("beyond 50: -0.400")
    assert held[
        "real time: the time cost per control step at N_s = 50 is below the 0.1 s control step"
    ].evidence == (
        "time cost per step 0.20 ms at N_s = 10, 0.20 ms at N_s = 25, 0.30 ms at N_s = 50, "
        "0.40 ms at N_s = 100"
    )
    up_to_50 = {c.text: c for c in table2_claims(table[table["n_samples"] <= 50])}
    rises = up_to_50["average speed rises from N_s = 10 to 50, then flattens"]
    assert rises.holds and rises.evidence.endswith("beyond 50: no rows")


def test_a_run_with_failures_checks_nothing_and_says_so_first() -> None:
    claims = [Claim("A", True, "a."), Claim("B", False, "b.")]
    failures = pd.DataFrame({"episode": [3, 4, 9], "planner": ["MPC", "MPC", "SPAP"]})
    first, *rest = unchecked(claims, failures)
    assert first.text == "every episode of every row ran to its end" and not first.holds
    assert (
        first.checked
        and "3 episode(s) failed" in first.evidence
        and "MPC 2, SPAP 1" in first.evidence
    )
    assert [(c.text, c.holds, c.checked) for c in rest] == [
        ("A", False, False),
        ("B", False, False),
    ]


def test_equal_idm_safety_rates_are_not_rising() -> None:
    assert not _by_text(*_table1(safety_rate={"IDM1": 0.97, "IDM2": 0.97}))[SAFETY].holds


def test_fig2s_claims_with_a_short_curve_a_flat_curve_and_an_unsafe_point() -> None:
    figure, episodes = _figure(
        {"IDM1": [0.9, 0.92, 0.95], "IDM2": [0.9, 0.95, 0.9], "SPAP": [1.0, 0.995, 1.0]},
        {"IDM1": 24.0, "IDM2": 23.0, "SPAP": 28.0},
        [0.0, 0.4, 0.8],
    )
    figure = figure[~((figure["planner"] == "IDM1") & (figure["p1"] > 0))]  # one point: no curve
    claims = {
        c.text.split(" safety")[0].split(" 100%")[0]: c for c in figure_p1_claims(figure, episodes)
    }
    assert "IDM1" not in claims  # a curve of one point is left out, and the others still checked
    assert not claims["IDM2"].holds  # lowest at p1 = 0, but not rising (Spearman rho 0)
    safe = next(c for c in figure_p1_claims(figure, episodes) if c.text.endswith("at every p1"))
    assert not safe.holds and safe.evidence == "below 100%: SPAP at p1 = 0.4 (99.50%)"


def test_table2s_real_time_and_safety_claims_at_their_boundaries() -> None:
    table = pd.DataFrame(
        {
            "n_samples": [10, 25, 50],
            "time_cost_s": [0.05, 0.08, 0.1],  # exactly the control step at N_s = 50
            "safety_rate": [1.0, 0.999, 1.0],
            "average_speed": [27.0, 27.1, 27.2],
        }
    )
    held = {c.text.split(":")[0]: c for c in table2_claims(table)}
    assert not held["real time"].holds
    assert not real_time_claim(table.assign(time_cost_s=[0.05, 0.08, 0.2])).holds
    assert not held["100% safe at every N_s"].holds
    assert held["100% safe at every N_s"].evidence == "below 100% at N_s = 25"


def test_a_scenario_of_ours_is_held_to_the_papers_pattern_not_its_numbers() -> None:
    """In traffic (another scenario) the aims of matching the paper's numbers are left out; the pattern stays."""
    episodes = _episodes(PAPER_LIKE, {"IDM1": 10, "IDM2": 6})
    table = with_paper(summarise(episodes))
    alone = [c.text for c in table1_claims(table, episodes, 25.0)]
    traffic = [c.text for c in table1_claims(table, episodes, 25.0, against_paper=False)]
    assert [t for t in alone if not t.startswith("(aim)")] == traffic
    assert any(t.startswith("(aim)") for t in alone)
