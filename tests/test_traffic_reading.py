"""docs/reproduction.md's traffic reading, on built runs: what it says follows from the runs' tables."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from spap.tools.published import Published
from spap.tools.traffic_reading import traffic_reading

PLANNERS = ("IDM1", "MPC", "MPC+agg", "SPAP", "SPAP+agg")


def _run(
    folder: Path, name: str, files: dict[str, pd.DataFrame], claims: list[dict] | None = None
) -> None:
    run = folder / name
    run.mkdir(parents=True)
    (run / "manifest.json").write_text(json.dumps({"pipeline": name.split("_")[0]}))
    (run / "claims.json").write_text(json.dumps(claims or []))
    for file, table in files.items():
        table.to_csv(run / file, index=False)


def _table1(safety: dict[str, float], speed: float) -> dict[str, pd.DataFrame]:
    table = pd.DataFrame(
        {
            "planner": list(PLANNERS),
            "safety_rate": [safety.get(p, 1.0) for p in PLANNERS],
            "average_speed": [speed + i for i in range(len(PLANNERS))],
            "final_speed": [speed + 1 + i for i in range(len(PLANNERS))],
        }
    )
    paired = pd.DataFrame(
        {
            "planner": ["MPC+agg"],
            "average_speed_diff": [-0.2],
            "average_speed_diff_ci_low": [-0.25],
            "average_speed_diff_ci_high": [-0.15],
        }
    )
    return {"table1.csv": table, "paired_vs_spap.csv": paired}


def _paired(true_minus_uniform: tuple[float, float, float], identical: int) -> pd.DataFrame:
    """Comparisons of a mechanism run: true - uniform p, SPAP - Greedy and SPAP - MPC at 1 s, MPC+agg - MPC."""
    mean, low, high = true_minus_uniform
    return pd.DataFrame(
        {
            "a": ["spap", "spap", "spap", "mpc_agg"],
            "b": ["spap_uniform", "greedy", "mpc", "mpc"],
            "a_label": ["SPAP", "SPAP", "SPAP", "MPC+agg"],
            "b_label": ["SPAP (uniform p)", "Greedy", "MPC", "MPC"],
            "reward_horizon_s": [1.0, 1.0, 1.0, -1.0],
            "episodes": [1000] * 4,
            "average_speed_diff": [mean, -0.2, 0.4, 0.1],
            "average_speed_diff_ci_low": [low, -0.3, 0.3, 0.05],
            "average_speed_diff_ci_high": [high, -0.1, 0.5, 0.15],
            "identical_episodes": [identical, 0, 0, 500],
        }
    )


def _table2(speeds: list[float]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "n_samples": [10, 50],
            "average_speed": speeds,
            "average_speed_ci_low": [s - 0.05 for s in speeds],
            "average_speed_ci_high": [s + 0.05 for s in speeds],
            "time_cost_s": [0.0002, 0.0004],
        }
    )


def test_the_traffic_reading_says_what_each_run_measured(tmp_path: Path) -> None:
    aim = {
        "text": "(aim) within 1 m/s of the paper's",
        "holds": False,
        "evidence": "-",
        "checked": True,
    }
    order = {"text": "average speed SPAP > MPC", "holds": True, "evidence": "+0.4", "checked": True}
    broken = {
        "text": "safety IDM1 < IDM2 < 100%",
        "holds": False,
        "evidence": "IDM1 91%",
        "checked": True,
    }
    _run(tmp_path, "table1", _table1({"IDM1": 0.95}, 24.0), [order, aim])
    _run(tmp_path, "table1_traffic_2", _table1({"IDM1": 0.93}, 23.0), [order, broken])
    _run(tmp_path, "table1_traffic_3", _table1({"IDM1": 0.91, "SPAP": 0.999}, 22.0), [order])
    _run(tmp_path, "mechanism", {"mechanism_paired.csv": _paired((-0.003, -0.004, -0.002), 489)})
    _run(
        tmp_path, "mechanism_traffic_3", {"mechanism_paired.csv": _paired((0.05, 0.03, 0.07), 100)}
    )
    _run(tmp_path, "table2", {"table2.csv": _table2([27.8, 27.8])})
    _run(tmp_path, "table2_traffic_3", {"table2.csv": _table2([26.0, 26.2])})

    text = "\n".join(traffic_reading(Published(tmp_path)))

    assert (
        "| IDM1 | 95.00 % / 24.00 / 25.00 | 93.00 % / 23.00 / 24.00 | 91.00 % / 22.00 / 23.00 |"
        in text
    )
    assert "Below 100 % (their guarantees say they cannot be): K = 3: SPAP." in text
    assert "SPAP - MPC+agg, average speed (paired, m/s): K = 1: +0.200 [+0.150, +0.250]" in text
    # the paper's numbers are not compared in traffic, and a claim that fails is named with its evidence
    assert "- K = 1: 1 of 1 hold" in text
    assert "- K = 2: 1 of 2 hold; not: safety IDM1 < IDM2 < 100% (IDM1 91%)" in text
    assert (
        "| SPAP - SPAP (uniform p) | 1 s | -0.003 [-0.004, -0.002] m/s (489 of 1000 episodes identical) | "
        "+0.050 [+0.030, +0.070] m/s (100 of 1000 episodes identical) |"
    ) in text
    assert (
        "- At Table I's reward horizon (1 s), SPAP with the true route probabilities is faster than with "
        "uniform ones at K = 3, +0.050 [+0.030, +0.070] m/s (100 of 1000 episodes identical); at K = 1 "
        "-0.003 m/s."
    ) in text
    assert (
        "at that horizon SPAP is slower than the worst-case greedy planner (the largest safe action, no "
        "probabilities), -0.200 m/s."
    ) in text
    assert "- Knowing q_a, MPC+agg - MPC: at K = 3 +0.100 [+0.050, +0.150] m/s" in text
    assert "| 50 | 27.800 [27.750, 27.850] | 0.400 | 26.200 [26.150, 26.250] | 0.400 |" in text
    assert (
        "Across N_s the average speed spans 0.000 m/s at K = 1, 0.200 m/s at K = 3 (each interval about "
        "+-0.050 m/s wide at K = 3); the time per step at N_s = 50 is 2.0x that at N_s = 10 at K = 3."
    ) in text


def test_the_traffic_reading_names_the_command_of_each_missing_run(tmp_path: Path) -> None:
    text = "\n".join(traffic_reading(Published(tmp_path)))
    assert "`python -m pipelines.table1 scenario=traffic scenario.vehicles=2`" in text
    assert "python -m pipelines.publish mechanism_traffic_3=DIR" in text
    assert "python -m pipelines.publish table2_traffic_3=DIR" in text
