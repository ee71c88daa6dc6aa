"""The sweep in real SUMO: same episodes for every planner, worker count and chunking."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from spap.episode.simulate import TIMING_COLUMNS
from spap.sweep.pipeline import run
from spap.sweep.runner import recording_jobs, run_sweep
from tests.conftest import SMOKE, run_process, typed

pytestmark = pytest.mark.sumo
TIMING = list(TIMING_COLUMNS)
EPISODE_COLUMNS = [
    "episode",
    "planner",
    "route",
    "q_a",
    "p1",
    "p2",
    "p3",
    "safe",
    "min_gap_m",
    "average_speed",
    "final_speed",
    "plan_time_mean_s",
    "plan_time_max_s",
]


def _sweep(*overrides: str) -> pd.DataFrame:
    return run_sweep(typed(overrides=[SMOKE, *overrides]))


def test_results_identical_for_one_and_two_workers_and_any_chunking() -> None:
    one = _sweep("planner=idm2", "episodes=60", "n_jobs=1", "backend.chunk_episodes=60")
    two = _sweep("planner=idm2", "episodes=60", "n_jobs=2", "backend.chunk_episodes=7")
    pd.testing.assert_frame_equal(one.drop(columns=TIMING), two.drop(columns=TIMING))
    assert list(one["episode"]) == list(range(60))


@pytest.mark.parametrize(
    "planner, scenario",
    [
        ("spap", "default"),
        ("mpc", "default"),
        ("spap", "uncertain_speed"),
        ("mpc", "uncertain_speed"),
    ],
)
def test_planner_results_identical_for_any_worker_count_and_chunking(
    planner: str, scenario: str
) -> None:
    one = _sweep(
        f"planner={planner}",
        f"scenario={scenario}",
        "episodes=24",
        "n_jobs=1",
        "backend.chunk_episodes=24",
    )
    two = _sweep(
        f"planner={planner}",
        f"scenario={scenario}",
        "episodes=24",
        "n_jobs=2",
        "backend.chunk_episodes=5",
    )
    pd.testing.assert_frame_equal(
        one.drop(columns=TIMING), two.drop(columns=TIMING), check_exact=True
    )


def test_idm1_unsafe_sometimes_idm3_always_safe_and_slower_on_the_same_episodes() -> None:
    idm1 = _sweep("planner=idm1", "episodes=300")
    idm3 = _sweep("planner=idm3", "episodes=300")
    same_episode = ["episode", "route", "q_a", "p1", "p2", "p3"]
    pd.testing.assert_frame_equal(idm1[same_episode], idm3[same_episode])
    assert idm1["safe"].mean() < 1.0
    assert idm3["safe"].mean() == 1.0
    assert idm3["average_speed"].mean() < idm1["average_speed"].mean()
    # only lane-2 routes endanger the ego
    assert not idm1.loc[~idm1["safe"], "route"].isin([1]).any()


def test_sweep_command_writes_the_contract_files(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_process(
        "pipelines.sweep",
        "planner=idm3",
        "episodes=40",
        "seed=3",
        "n_jobs=2",
        "scenario.route_probs=[0.4,0.4,0.2]",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == 0, result.stderr
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert set(EPISODE_COLUMNS) <= set(episodes.columns)
    assert len(episodes) == 40 and set(episodes["planner"]) == {"IDM3"}
    assert episodes[["p1", "p2", "p3"]].drop_duplicates().values.tolist() == [[0.4, 0.4, 0.2]]
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns[:5]) == [
        "planner",
        "episodes",
        "safety_rate",
        "average_speed",
        "final_speed",
    ]
    assert summary.loc[0, "episodes"] == 40
    assert summary.loc[0, "average_speed"] == pytest.approx(episodes["average_speed"].mean())
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["overrides"][:3] == ["planner=idm3", "episodes=40", "seed=3"]
    assert manifest["config"]["seed"] == 3 and manifest["wall_time_s"] > 0
    assert {"commit", "dirty"} <= set(manifest["git"]) and manifest["versions"][
        "libsumo"
    ] != "not installed"
    # the summary and where it is
    assert "IDM3" in result.stderr and f"results in {out}" in result.stderr
    log = (
        out / "sweep.log"
    ).read_text()  # Hydra's job log holds the run's messages, with times and levels
    assert "[spap.sweep.pipeline][INFO]" in log and "IDM3" in log and f"results in {out}" in log


def test_run_can_be_called_directly_with_a_composed_config(sweep_cfg, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    run(sweep_cfg("planner=idm1"), tmp_path)
    # debug=smoke
    assert pd.read_parquet(tmp_path / "episodes.parquet")["episode"].tolist() == list(range(8))


@pytest.mark.parametrize(
    ("n_ids", "n_jobs", "sizes"),
    [(20, 2, [10, 10]), (5, 2, [3, 2]), (1, 2, [1]), (250, 2, [100, 100, 50]), (7, 1, [7])],
)
def test_recordings_are_spread_over_the_workers_in_chunks_of_at_most_a_chunk(
    n_ids: int, n_jobs: int, sizes: list[int]
) -> None:
    """A row's recordings run on every worker (each costs ~0.1 s), never in chunks above the backend's."""
    config = typed("sweep", [f"n_jobs={n_jobs}", "backend.chunk_episodes=100"])
    ids = list(range(3, 3 + 2 * n_ids, 2))
    jobs = recording_jobs(config, ids)
    assert [len(job.episodes) for job in jobs] == sizes
    assert [k for job in jobs for k in job.episodes] == ids
