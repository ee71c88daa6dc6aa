"""The claims checks judge synthetic results the way DESIGN 6 reads."""

from __future__ import annotations

import numpy as np
import pandas as pd

from spap.experiments.claims import table1_claims, table2_claims
from spap.experiments.table1 import with_paper
from spap.sweep.outputs import summarise

ORDER = ["SPAP+agg", "SPAP", "MPC+agg", "MPC", "IDM1", "IDM2", "IDM3"]


def _episodes(speeds: dict[str, float], unsafe: dict[str, int], n: int = 200) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.3, n)  # shared by every planner: paired differences are exact
    rows = []
    for name, speed in speeds.items():
        for k in range(n):
            rows.append({"episode": k, "planner": name, "safe": k >= unsafe.get(name, 0),
                         "average_speed": speed + noise[k], "final_speed": speed + 1.0 + noise[k],
                         "plan_time_mean_s": 1e-4, "plan_time_max_s": 1e-3})
    return pd.DataFrame(rows)


def _claims(episodes: pd.DataFrame) -> dict[str, bool]:
    table = with_paper(summarise(episodes))
    return {claim.text.split(" (")[0].split(":")[0]: claim.holds for claim in table1_claims(table, episodes)}


PAPER_LIKE = {"IDM1": 24.7, "IDM2": 23.8, "IDM3": 23.0, "MPC": 28.0, "MPC+agg": 28.2, "SPAP": 28.4, "SPAP+agg": 28.6}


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
    ordering = [c for c in table1_claims(table, _episodes(swapped, {})) if c.text.startswith("average speed")][0]
    assert "Fails: SPAP > MPC+agg" in ordering.evidence


def test_table2_claims_read_trends() -> None:
    rising = pd.DataFrame({"n_samples": [10, 25, 50, 100, 200], "time_cost_s": [0.03, 0.04, 0.07, 0.12, 0.22],
                           "safety_rate": 1.0, "average_speed": [26.2, 26.8, 27.3, 27.31, 27.27]})
    assert all(c.holds for c in table2_claims(rising))  # the paper's own Table II passes
    flat = rising.assign(time_cost_s=[0.03, 0.03, 0.03, 0.03, 0.03], average_speed=[27.0, 27.0, 26.9, 27.5, 26.0])
    held = {c.text: c.holds for c in table2_claims(flat)}
    assert not held["time cost per control step grows with N_s, roughly linearly"]
    assert not held["average speed rises from N_s = 10 to 50, then flattens"]
