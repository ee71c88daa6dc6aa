"""The claims checks judge synthetic results the way docs/targets.md reads them."""

from __future__ import annotations

import numpy as np
import pandas as pd

from spap.experiments.claims import figure_p1_claims, table1_claims, table2_claims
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
