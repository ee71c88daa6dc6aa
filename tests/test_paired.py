"""Why one planner beats another: ride comfort per episode, the episode finder and paired replays, in SUMO."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from spap.episode.simulate import comfort
from spap.experiments.episodes import planner_names
from tests.conftest import SMOKE, assert_one_line_error, run_cli
from tests.test_recording import _series, _texts

pytestmark = pytest.mark.sumo


def _ok(module: str, *args: str) -> str:
    result = run_cli(module, *args)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    return result.stdout + result.stderr


def test_comfort_counts_jerk_and_jumps_of_the_applied_acceleration() -> None:
    # changes of 0, 4, 0 and 5 m/s^2 over 0.1 s steps: jerks 0, 40, 0, 50 m/s^3; two jumps of >= 4 m/s^2
    got = comfort(np.array([0.0, 0.0, 4.0, 4.0, -1.0]), 0.1)
    assert got == {
        "max_abs_jerk_mps3": pytest.approx(50.0),
        "mean_abs_jerk_mps3": pytest.approx(22.5),
        "accel_jumps": 2,
    }
    assert comfort(np.array([1.0]), 0.1)["accel_jumps"] == 0
    steady = comfort(np.full(120, -1.5), 0.1)  # a constant acceleration: no jerk at all
    assert steady == {"max_abs_jerk_mps3": 0.0, "mean_abs_jerk_mps3": 0.0, "accel_jumps": 0}
    assert comfort(np.array([0.0, 3.99, 0.0]), 0.1)["accel_jumps"] == 0  # below 4 m/s^2 is no jump


def test_every_planner_has_comfort_columns_and_table1_shows_them(table1_run: Path) -> None:
    episodes = pd.read_parquet(table1_run / "episodes.parquet")
    assert {"max_abs_jerk_mps3", "mean_abs_jerk_mps3", "accel_jumps"} <= set(episodes.columns)
    assert (episodes["max_abs_jerk_mps3"] >= episodes["mean_abs_jerk_mps3"]).all()
    table = pd.read_csv(table1_run / "table1.csv").set_index("planner")
    by = episodes.groupby("planner")["accel_jumps"].mean()
    assert table.loc["SPAP", "accel_jumps_mean"] == pytest.approx(by["SPAP"])
    text = (table1_run / "table1.md").read_text()
    assert "Ride comfort (ours, not in the paper" in text and "Episodes worth replaying" in text
    assert (
        f"python -m pipelines.replay run={table1_run} episode=" in text
        and "planners=[spap,mpc_agg]" in text
    )


def test_the_finder_lists_the_largest_paired_differences_both_ways(
    table1_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "found.csv"
    _ok("pipelines.episodes", f"run={table1_run}", "compare=[spap,mpc_agg]", "top=2", f"out={out}")
    found = pd.read_csv(out)
    episodes = pd.read_parquet(table1_run / "episodes.parquet").set_index(["planner", "episode"])[
        "average_speed"
    ]
    difference = (episodes["SPAP"] - episodes["MPC+agg"]).sort_values()
    assert list(found["episode"]) == [*difference.index[::-1][:2], *difference.index[:2]]
    assert found["difference"].to_numpy() == pytest.approx(
        difference.loc[found["episode"]].to_numpy()
    )
    assert found["replay"].str.contains("planners=\\[spap,mpc_agg\\]").all()
    _ok(
        "pipelines.episodes",
        f"run={table1_run}",
        "compare=[SPAP,MPC+agg]",
        "where=route == 2 and q_a > 0",
        "top=1000",
        f"out={out}",
    )
    filtered = pd.read_csv(out)
    spap = pd.read_parquet(table1_run / "episodes.parquet").query("planner == 'SPAP'")
    matching = spap.loc[(spap["route"] == 2) & (spap["q_a"] > 0), "episode"]
    # exactly the matching episodes
    assert len(matching) > 0 and sorted(filtered["episode"]) == sorted(matching)
    _ok(
        "pipelines.episodes",
        f"run={table1_run}",
        "compare=[idm1]",
        "unsafe=true",
        "top=100",
        f"out={out}",
    )
    unsafe = pd.read_csv(out)
    idm1 = pd.read_parquet(table1_run / "episodes.parquet").query("planner == 'IDM1'")
    assert sorted(unsafe["episode"]) == sorted(idm1.loc[~idm1["safe"], "episode"])


@pytest.mark.parametrize(
    "args, names, allowed",
    [
        (["compare=[spap,nope]"], "compare=['spap', 'nope']", "mpc_agg (MPC+agg)"),
        (["compare=[spap]", "where=nope > 1"], "where='nope > 1'", "columns: episode"),
        (["compare=[spap]", "metric=planner"], "metric='planner'", "a numeric episode column"),
        (["compare=[spap]", "top=0"], "top='0'", "a positive number"),
        (["compare=[spap,mpc,idm1]"], "compare=", "one planner or two"),
    ],
)
def test_bad_finder_input_is_one_clear_line(
    table1_run: Path, args: list[str], names: str, allowed: str
) -> None:
    assert_one_line_error(run_cli("pipelines.episodes", f"run={table1_run}", *args), names, allowed)


def test_a_paired_replay_puts_both_planners_on_one_timeline_each_as_its_row(
    table1_run: Path, tmp_path: Path
) -> None:
    episodes = pd.read_parquet(table1_run / "episodes.parquet").set_index(["planner", "episode"])
    episode = int(
        (episodes.loc["SPAP", "average_speed"] - episodes.loc["MPC+agg", "average_speed"]).idxmin()
    )
    out = tmp_path / "replay"
    _ok(
        "pipelines.replay",
        f"run={table1_run}",
        f"episode={episode}",
        "planners=[spap,mpc_agg]",
        f"hydra.run.dir={out}",
    )
    replayed = json.loads((out / "episode.json").read_text())["planners"]
    for name in ("SPAP", "MPC+agg"):
        row = episodes.loc[(name, episode)]
        assert (
            replayed[name]["average_speed"] == row["average_speed"]
            and replayed[name]["safe"] == row["safe"]
        )
    path = out / f"paired_spap_mpc_agg_ep{episode}.rrd"
    series = _series(path)
    for entity in (
        "/road/ego/spap",
        "/road/ego/mpc_agg",
        "/road/s",
        "/speed/spap",
        "/speed/mpc_agg",
        "/speed/s",
        "/gap/worst_case/spap",
        "/gap/worst_case/mpc_agg",
        "/prediction/spap/p1",
        "/planner/mpc_agg/candidates",
        "/accel/spap",
    ):
        assert entity in series, entity
    assert "/road/ego" not in series and "/speed/ego" not in series  # no single-planner entities
    assert not [
        e for e in series if e.startswith(("/road/s/", "/speed/s/"))
    ]  # S once, not per planner
    assert max(series["/speed/spap"]) == 120 and series["/speed/spap"][120] == pytest.approx(
        episodes.loc[("SPAP", episode), "final_speed"]
    )
    events = _texts(path, "/events")
    assert any(e.startswith("SPAP: ") for e in events) and any(
        e.startswith("MPC+agg: ") for e in events
    )


@pytest.mark.parametrize(
    "args, names, allowed",
    [
        (["planners=[spap,nope]"], "planners=['spap', 'nope']", "names from"),
        (["planners=[spap]"], "planners=['spap']", "two or more different planners"),
        (["planners=[spap,greedy]"], "planners='greedy'", "has no run of planner 'greedy'"),
        (["planners=[spap,mpc]", "planner=spap"], "planner='spap'", "give no planner"),
    ],
)
def test_bad_paired_replay_input_is_one_clear_line(
    table1_run: Path, tmp_path: Path, args: list[str], names: str, allowed: str
) -> None:
    assert_one_line_error(
        run_cli(
            "pipelines.replay",
            f"run={table1_run}",
            "episode=3",
            *args,
            f"hydra.run.dir={tmp_path / 'out'}",
        ),
        names,
        allowed,
    )


def test_without_compare_table1_compares_spap_with_the_fastest_other_planner(
    table1_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "found.csv"
    printed = _ok("pipelines.episodes", f"run={table1_run}", f"out={out}")
    speeds = (
        pd.read_parquet(table1_run / "episodes.parquet").groupby("planner")["average_speed"].mean()
    )
    config_name = {table: config for config, table in planner_names(table1_run).items()}
    rival = config_name[speeds.drop("SPAP").idxmax()]
    assert f"comparing spap and {rival}" in printed
    assert pd.read_csv(out)["replay"].str.contains(f"planners=\\[spap,{rival}\\]").all()


def test_without_compare_a_run_of_two_planners_compares_them(tmp_path: Path) -> None:
    run = tmp_path / "pair"
    _ok("pipelines.table1", SMOKE, "episodes=4", "planners=[idm1,mpc]", f"hydra.run.dir={run}")
    printed = _ok("pipelines.episodes", f"run={run}", f"out={tmp_path / 'found.csv'}")
    assert "comparing idm1 and mpc" in printed
    # a replay of the experiment's folder without planner=: every row, paired on one timeline
    out = tmp_path / "replay"
    _ok("pipelines.replay", f"run={run}", "episode=2", f"hydra.run.dir={out}")
    replayed = json.loads((out / "episode.json").read_text())["planners"]
    episodes = pd.read_parquet(run / "episodes.parquet").set_index(["planner", "episode"])
    assert set(replayed) == {"IDM1", "MPC"}
    for name in replayed:
        assert replayed[name]["average_speed"] == episodes.loc[(name, 2), "average_speed"]
    assert (out / "paired_idm1_mpc_ep2.rrd").is_file()
    # planner=NAME on the experiment's folder: that row alone
    single = tmp_path / "single"
    _ok("pipelines.replay", f"run={run}", "episode=2", "planner=mpc", f"hydra.run.dir={single}")
    assert (
        json.loads((single / "episode.json").read_text())["average_speed"]
        == episodes.loc[("MPC", 2), "average_speed"]
    )


def test_replaying_an_experiment_folder_names_its_rows_when_the_planner_is_not_one(
    table1_run: Path, tmp_path: Path
) -> None:
    result = run_cli(
        "pipelines.replay",
        f"run={table1_run}",
        "episode=3",
        "planner=greedy",
        f"hydra.run.dir={tmp_path / 'out'}",
    )
    assert_one_line_error(
        result, "planner='greedy'", "its rows are idm1, idm2, idm3, mpc, mpc_agg, spap, spap_agg"
    )
