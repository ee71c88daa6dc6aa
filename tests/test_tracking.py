"""Experiment tracking in MLflow, against real SQLite stores in temporary folders and a real MLflow server:
every run, experiment row and multirun job found by ``mlflow.search_runs`` with its params, metrics, tags,
parent and files; a resumed run continues its MLflow run; a store that fails never loses a sweep."""

from __future__ import annotations

import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from mlflow.tracking import MlflowClient

from spap.cli import EXIT_INTERRUPTED
from spap.tracking.content import params_of, slug, table_metrics
from tests.conftest import (
    ROOT,
    SMOKE,
    assert_no_results,
    assert_one_line_error,
    run_cli,
    wait_for_chunks,
)

pytestmark = pytest.mark.sumo
SWEEP = [SMOKE, "planner=idm1", "episodes=12", "seed=3", "record=all"]


def _store(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'store' / 'mlflow.db'}"


def _runs(uri: str) -> pd.DataFrame:
    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(search_all_experiments=True)


def _by_dir(uri: str, run_dir: Path) -> pd.Series:
    runs = _runs(uri)
    found = runs[runs["tags.run_dir"] == str(run_dir.resolve())]
    assert len(found) == 1, runs[["tags.mlflow.runName", "tags.run_dir"]]
    return found.iloc[0]


def _artifacts(uri: str, run_id: str, folder: str | None = None) -> set[str]:
    return {a.path for a in MlflowClient(uri).list_artifacts(run_id, folder)}


def _ok(module: str, *args: str) -> str:
    result = run_cli(module, *args)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout + result.stderr


def test_a_sweep_is_one_run_with_its_config_results_provenance_and_files(tmp_path: Path) -> None:
    uri, out = _store(tmp_path), tmp_path / "sweep"
    _ok("pipelines.sweep", *SWEEP, f"tracking.uri={uri}", f"hydra.run.dir={out}")
    run = _by_dir(uri, out)
    summary = pd.read_csv(out / "summary.csv").iloc[0]
    manifest = json.loads((out / "manifest.json").read_text())
    assert (
        run["status"] == "FINISHED"
        and run["experiment_id"] == mlflow.get_experiment_by_name("sweep").experiment_id
    )
    assert (
        run["params.episodes"] == "12"
        and run["params.seed"] == "3"
        and run["params.planner.display_name"] == "IDM1"
    )
    assert run["params.scenario.route_probs"] == json.dumps(
        manifest["config"]["scenario"]["route_probs"]
    )
    for metric in (
        "safety_rate",
        "safety_rate_ci_low",
        "average_speed",
        "average_speed_ci_high",
        "final_speed",
        "plan_time_mean_s",
        "failed_episodes",
    ):
        assert run[f"metrics.{metric}"] == pytest.approx(summary[metric]), metric
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert run["metrics.unsafe_episodes"] == (~episodes["safe"]).sum()
    assert run["metrics.wall_time_s"] == pytest.approx(manifest["wall_time_s"])
    assert run["tags.commit"] == manifest["git"]["commit"] and run["tags.dirty"] in (
        "true",
        "false",
    )
    assert (
        run["tags.sumo"] == manifest["versions"]["eclipse-sumo"]
        and run["tags.cpu"] == manifest["cpu"]
    )
    assert run["tags.pipeline"] == "sweep" and run["tags.planner"] == "IDM1"
    assert run["tags.override.episodes"] == "12" and "planner=idm1" in run["tags.overrides"]
    assert {
        "summary.csv",
        "manifest.json",
        "episodes.parquet",
        "recordings",
        ".hydra",
    } <= _artifacts(uri, run.run_id)
    recorded = {f"recordings/{p.name}" for p in (out / "recordings").glob("*.rrd")}
    assert len(recorded) == 12 and _artifacts(uri, run.run_id, "recordings") == recorded
    assert json.loads((out / "tracking.json").read_text())["runs"][uri]["run_id"] == run.run_id


def test_a_replay_is_a_run_with_its_numbers_and_files(
    tmp_path: Path,
) -> None:  # a bench: test_experiments
    uri, sweep, replay = _store(tmp_path), tmp_path / "sweep", tmp_path / "replay"
    _ok("pipelines.sweep", *SWEEP, "record=none", "tracking=none", f"hydra.run.dir={sweep}")
    _ok(
        "pipelines.replay",
        f"run={sweep}",
        "episode=4",
        "planner=idm1",
        f"tracking.uri={uri}",
        f"hydra.run.dir={replay}",
    )
    run = _by_dir(uri, replay)
    episode = json.loads((replay / "episode.json").read_text())
    assert (
        run["metrics.average_speed"] == pytest.approx(episode["average_speed"])
        and run["params.episode"] == "4"
    )
    assert {"idm1_ep4.rrd", "episode.json", "manifest.json"} <= _artifacts(uri, run.run_id)


def test_table1_is_a_parent_run_with_its_claims_and_a_child_run_per_row(tmp_path: Path) -> None:
    uri, out = _store(tmp_path), tmp_path / "table1"
    _ok(
        "pipelines.table1",
        SMOKE,
        "episodes=6",
        "planners=[idm1,mpc,spap]",
        "record=none",
        f"tracking.uri={uri}",
        f"hydra.run.dir={out}",
    )
    parent = _by_dir(uri, out)
    table = pd.read_csv(out / "table1.csv").set_index("planner")
    assert parent["metrics.spap/average_speed"] == pytest.approx(table.loc["SPAP", "average_speed"])
    assert parent["metrics.idm1/safety_rate"] == pytest.approx(table.loc["IDM1", "safety_rate"])
    assert parent["metrics.mpc/paper_average_speed"] == pytest.approx(
        table.loc["MPC", "paper_average_speed"]
    )
    claims = json.loads((out / "claims.json").read_text())
    assert parent["metrics.claims_checked"] == len(claims)
    assert parent["metrics.claims_held"] == sum(c["holds"] for c in claims)
    held = [c for c in claims if c["holds"]]
    assert held and parent[f"tags.claim.{slug(held[0]['text'])}"] == "holds"
    assert {
        "table1.csv",
        "table1.md",
        "claims.md",
        "claims.json",
        "manifest.json",
        "episodes.parquet",
    } <= _artifacts(uri, parent.run_id)
    runs = _runs(uri)
    children = runs[runs["tags.mlflow.parentRunId"] == parent.run_id].set_index(
        "tags.mlflow.runName"
    )
    assert sorted(children.index) == ["idm1", "mpc", "spap"]
    for name in children.index:
        row = pd.read_csv(out / "rows" / name / "summary.csv").iloc[0]
        assert children.loc[name, "metrics.average_speed"] == pytest.approx(row["average_speed"])
        assert children.loc[name, "status"] == "FINISHED"
    # filter runs by a claim, as a user would in the UI or the API
    mlflow.set_tracking_uri(uri)
    found = mlflow.search_runs(
        search_all_experiments=True, filter_string=f"tags.`claim.{slug(held[0]['text'])}` = 'holds'"
    )
    assert list(found["run_id"]) == [parent.run_id]
    # MLflow's UI opens the experiment as model development, and the run describes itself
    experiment = MlflowClient(tracking_uri=uri).get_experiment_by_name("table1")
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    assert "pipelines.table1" in experiment.tags["mlflow.note.content"]
    assert parent["end_time"] >= parent["start_time"]  # the command's start, not the agent's
    note = parent["tags.mlflow.note.content"]
    assert (out / "table1.md").read_text().strip() in note
    assert held[0]["text"] in note
    assert "| idm1 |" in children.loc["idm1", "tags.mlflow.note.content"].lower()


def test_a_multirun_is_one_parent_with_a_run_per_job_and_a_summary_table(tmp_path: Path) -> None:
    uri, out = _store(tmp_path), tmp_path / "multirun"
    _ok(
        "pipelines.sweep",
        "-m",
        SMOKE,
        "planner=idm1",
        "episodes=5",
        "scenario.desired_speed=22,25",
        f"tracking.uri={uri}",
        f"hydra.sweep.dir={out}",
    )
    summary = pd.read_csv(out / "multirun_summary.csv")
    assert list(summary["job"]) == [0, 1] and list(summary["scenario.desired_speed"]) == [22, 25]
    for job in (0, 1):
        own = pd.read_csv(out / str(job) / "summary.csv").iloc[0]
        assert summary.loc[job, "average_speed"] == pytest.approx(own["average_speed"])
        assert summary.loc[job, "planner"] == "IDM1"
    parent = _by_dir(uri, out)
    runs = _runs(uri)
    jobs = runs[runs["tags.mlflow.parentRunId"] == parent.run_id]
    assert sorted(jobs["tags.override.scenario.desired_speed"]) == ["22", "25"]
    assert (jobs["experiment_id"] == parent["experiment_id"]).all() and (
        jobs["status"] == "FINISHED"
    ).all()
    assert {"multirun_summary.csv", "manifest.json", "multirun.yaml"} <= _artifacts(
        uri, parent.run_id
    )
    assert len(runs) == 3


def test_a_multirun_without_tracking_still_gets_its_summary(tmp_path: Path) -> None:
    out = tmp_path / "multirun"
    _ok(
        "pipelines.table1",
        "-m",
        SMOKE,
        "episodes=3",
        "planners=[idm1,idm3]",
        "seed=0,1",
        "record=none",
        f"hydra.sweep.dir={out}",
    )
    summary = pd.read_csv(out / "multirun_summary.csv")
    assert list(summary[["job", "seed", "planner"]].itertuples(index=False, name=None)) == [
        (0, 0, "IDM1"),
        (0, 0, "IDM3"),
        (1, 1, "IDM1"),
        (1, 1, "IDM3"),
    ]
    assert not (out / "tracking.json").exists()


def test_bad_input_in_a_tracked_multirun_is_one_line_and_tracks_nothing(tmp_path: Path) -> None:
    uri, out = _store(tmp_path), tmp_path / "multirun"
    result = run_cli(
        "pipelines.sweep",
        "-m",
        SMOKE,
        "planner=idm1",
        "episodes=2",
        "seed=0,-1",
        f"tracking.uri={uri}",
        f"hydra.sweep.dir={out}",
    )
    assert_one_line_error(result, "seed=-1", "non-negative")
    assert not out.exists() and not (tmp_path / "store").exists()


def _start_tracked(
    run_dir: Path,
    uri: str,
    planner: str = "spap",
    episodes: int = 400,
    extra: tuple[str, ...] = (),
    env: dict[str, str] | None = None,
) -> subprocess.Popen[bytes]:
    """A tracked sweep in a process group of its own (so that Ctrl-C reaches it as from a terminal)."""
    args = [
        SMOKE,
        f"planner={planner}",
        f"episodes={episodes}",
        "seed=5",
        "backend.chunk_episodes=4",
        f"tracking.uri={uri}",
        *extra,
    ]
    return subprocess.Popen(
        [sys.executable, "-m", "pipelines.sweep", *args, f"hydra.run.dir={run_dir}"],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def test_an_interrupted_then_resumed_sweep_is_one_mlflow_run(tmp_path: Path) -> None:
    uri, out = _store(tmp_path), tmp_path / "sweep"
    # still running once its run is queried, however fast the machine: 50 ms asleep before each episode
    slow = ("planner._target_=tests.faulty.SlowPlanner",)
    process = _start_tracked(
        out,
        uri,
        planner="idm1",
        episodes=600,
        extra=slow,
        env={"SPAP_TEST_EPISODE_SLEEP_S": "0.05"},
    )
    wait_for_chunks(process, out, 3, timeout_s=240)
    deadline = time.monotonic() + 60
    while not (out / "tracking.json").exists():  # the run exists in the store while it runs
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.1)
    running = _by_dir(uri, out)
    assert running["status"] == "RUNNING"
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == EXIT_INTERRUPTED, stderr.decode()[-2000:]
    assert _by_dir(uri, out)["status"] == "KILLED"

    _ok(  # the same config, without the sleep
        "pipelines.sweep",
        SMOKE,
        "planner=idm1",
        "episodes=600",
        "seed=5",
        "backend.chunk_episodes=4",
        f"tracking.uri={uri}",
        *slow,
        "resume=true",
        f"hydra.run.dir={out}",
    )
    runs = _runs(uri)
    assert (
        len(runs) == 1
        and runs.iloc[0]["run_id"] == running.run_id
        and runs.iloc[0]["status"] == "FINISHED"
    )
    assert runs.iloc[0]["metrics.episodes"] == 600 and runs.iloc[0]["params.resume"] == "False"


@pytest.mark.slow  # MLflow's 20 s SQLite busy timeout runs out in it; the unwritable store's test is in the default run
def test_a_store_locked_during_the_run_only_warns_and_the_same_run_is_completed_afterwards(
    tmp_path: Path,
) -> None:
    uri, out = _store(tmp_path), tmp_path / "sweep"
    # still running once its run exists
    process = _start_tracked(out, uri, planner="idm1", episodes=1500)
    deadline = time.monotonic() + 120
    while not (
        out / "tracking.json"
    ).exists():  # the run exists in the store: now another writer takes it
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.1)
    run_id = json.loads((out / "tracking.json").read_text())["runs"][uri]["run_id"]
    lock = sqlite3.connect(tmp_path / "store" / "mlflow.db", isolation_level=None, timeout=60)
    # held past MLflow's 20 s busy timeout: the end of the logging fails
    lock.execute("BEGIN EXCLUSIVE")
    try:
        _, stderr = process.communicate(timeout=300)
    finally:
        lock.close()
    stderr = stderr.decode()
    assert process.returncode == 0, stderr[-2000:]
    assert "tracking: this run was not (fully) logged" in stderr and "database is locked" in stderr
    assert (
        len(pd.read_parquet(out / "episodes.parquet")) == 1500 and (out / "manifest.json").is_file()
    )
    assert _by_dir(uri, out)["status"] == "RUNNING"  # what the store last heard
    _ok("pipelines.track", f"run={out}", f"tracking.uri={uri}")
    run = _by_dir(uri, out)
    assert run.run_id == run_id and run["status"] == "FINISHED" and run["metrics.episodes"] == 1500


def test_an_unwritable_or_unreachable_store_never_loses_a_sweep_and_the_run_is_logged_afterwards(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the agent's; MLflow would otherwise retry
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    # unwritable, unreachable
    for uri in (
        f"sqlite:///{blocker}/mlflow.db",
        f"http://127.0.0.1:{_free_port()}",
    ):
        out = tmp_path / f"sweep_{uri.split(':')[0]}"
        result = run_cli("pipelines.sweep", *SWEEP, f"tracking.uri={uri}", f"hydra.run.dir={out}")
        assert result.returncode == 0, result.stderr[-2000:]
        assert "tracking: this run was not (fully) logged" in result.stderr, result.stderr[-2000:]
        assert (
            f"python -m pipelines.track run={out}" in result.stderr
            and "Traceback" not in result.stderr
        )
        assert (
            len(pd.read_parquet(out / "episodes.parquet")) == 12 and (out / "summary.csv").is_file()
        )
        assert (out / "manifest.json").is_file()

    # a store that works: the run is logged afterwards, once however often it is asked
    uri = _store(tmp_path)
    logged = run_cli("pipelines.track", f"run={out}", f"tracking.uri={uri}")
    assert logged.returncode == 0, logged.stderr
    run = _by_dir(uri, out)
    assert run["metrics.safety_rate"] == pytest.approx(
        pd.read_csv(out / "summary.csv")["safety_rate"][0]
    )
    assert _artifacts(uri, run.run_id, "recordings") == {
        f"recordings/{p.name}" for p in (out / "recordings").iterdir()
    }
    again = run_cli("pipelines.track", f"run={out}", f"tracking.uri={uri}")
    assert again.returncode == 0 and len(_runs(uri)) == 1


def test_without_mlflow_a_run_is_untracked_with_a_one_line_hint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import spap.tracking.session as session

    monkeypatch.setattr(session, "mlflow_installed", lambda: False)
    monkeypatch.setattr(session, "_hinted", False)
    out = tmp_path / "sweep"
    result = run_cli(
        "pipelines.sweep",
        *SWEEP,
        "record=none",
        f"tracking.uri={_store(tmp_path)}",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == 0
    assert [line for line in result.stderr.splitlines() if "mlflow is not installed" in line] == [
        session.INSTALL_HINT
    ]
    assert (out / "summary.csv").is_file() and not (out / "tracking.json").exists()
    assert not (tmp_path / "store").exists()


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _request(url: str, payload: dict | None = None) -> dict:
    data = json.dumps(payload).encode() if payload is not None else None
    request = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=30) as response:
        return json.loads(response.read().decode() or "{}")


def test_a_sweep_logs_to_a_real_mlflow_server_and_reads_back_over_rest(tmp_path: Path) -> None:
    port = _free_port()
    server = subprocess.Popen(
        [
            str(Path(sys.executable).parent / "mlflow"),
            "server",
            "--backend-store-uri",
            _store(tmp_path),
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
            "--artifacts-destination",
            str(tmp_path / "server_artifacts"),
        ],
        env={**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                urllib.request.urlopen(f"{base}/health", timeout=2)
                break
            except OSError:
                assert server.poll() is None and time.monotonic() < deadline, (
                    "the MLflow server did not start"
                )
                time.sleep(0.3)
        out = tmp_path / "sweep"
        _ok(
            "pipelines.sweep", *SWEEP, "record=none", f"tracking.uri={base}", f"hydra.run.dir={out}"
        )
        experiment = _request(
            f"{base}/api/2.0/mlflow/experiments/get-by-name?experiment_name=sweep"
        )["experiment"]
        runs = _request(
            f"{base}/api/2.0/mlflow/runs/search", {"experiment_ids": [experiment["experiment_id"]]}
        )["runs"]
        assert len(runs) == 1 and runs[0]["info"]["status"] == "FINISHED"
        metrics = {m["key"]: m["value"] for m in runs[0]["data"]["metrics"]}
        assert metrics["average_speed"] == pytest.approx(
            pd.read_csv(out / "summary.csv")["average_speed"][0]
        )
        files = _request(
            f"{base}/api/2.0/mlflow/artifacts/list?run_id={runs[0]['info']['run_id']}"
        )["files"]
        assert {"summary.csv", "manifest.json"} <= {f["path"] for f in files}
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)


def test_runs_lists_the_store_and_compares_n_runs_on_their_shared_episodes(tmp_path: Path) -> None:
    uri = _store(tmp_path)
    dirs = [tmp_path / f"run{i}" for i in range(3)]
    for run_dir, speed in zip(dirs, (22, 25, 28)):
        _ok(
            "pipelines.sweep",
            *SWEEP,
            "record=none",
            f"scenario.desired_speed={speed}",
            f"tracking.uri={uri}",
            f"hydra.run.dir={run_dir}",
        )
    ids = [_by_dir(uri, d).run_id for d in dirs]
    listing = _ok("pipelines.runs", f"tracking.uri={uri}")
    assert all(i in listing for i in ids) and listing.count("sweep:run") == 3
    filtered = _ok(
        "pipelines.runs",
        f"tracking.uri={uri}",
        "filter=tags.`override.scenario.desired_speed` = '25'",
    )
    assert ids[1] in filtered and ids[0] not in filtered and ids[2] not in filtered

    run_id = _by_dir(uri, dirs[2]).run_id  # a run id works as well as a directory
    comparison = _ok(
        "pipelines.runs", "compare", str(dirs[0]), str(dirs[1]), run_id, f"tracking.uri={uri}"
    )
    assert "scenario.desired_speed" in comparison and "config keys that differ" in comparison
    from spap.tracking.query import compare

    _, results, differing = compare(dirs)
    first = pd.read_parquet(dirs[0] / "episodes.parquet").set_index("episode")
    third = pd.read_parquet(dirs[2] / "episodes.parquet").set_index("episode")
    expected = (third["average_speed"] - first["average_speed"]).mean()
    assert results.loc[2, "average_speed_diff"] == pytest.approx(expected)
    assert (
        results.loc[2, "average_speed_diff_ci_low"]
        < expected
        < results.loc[2, "average_speed_diff_ci_high"]
    )
    assert results.loc[2, "paired_episodes"] == 12 and np.isnan(
        results.loc[0, "average_speed_diff"]
    )
    assert differing.set_index("key").loc["scenario.desired_speed"].tolist() == [22, 25, 28]


BAD = [
    ("pipelines.sweep", ["tracking=nope"], "tracking='nope'", "mlflow, none"),
    ("pipelines.sweep", ["tracking.uri=ftp://x"], "tracking.uri='ftp://x'", "sqlite"),
    ("pipelines.sweep", ["tracking.experiment="], "tracking.experiment", "non-empty"),
    (
        "pipelines.table1",
        ["tracking.recordings_copied_max=-1"],
        "tracking.recordings_copied_max=-1",
        ">= 0",
    ),
    ("pipelines.track", ["run=/nonexistent"], "run='/nonexistent'", "manifest.json"),
    ("pipelines.track", ["nope=1"], "'nope=1'", "run=..."),
    ("pipelines.runs", ["top=0"], "top='0'", "positive"),
    (
        "pipelines.runs",
        ["compare", "/nonexistent", "/nonexistent2"],
        "/nonexistent",
        "manifest.json",
    ),
    ("pipelines.runs", ["compare", "/tmp"], "compare", "RUN RUN"),
]


@pytest.mark.parametrize(
    "module, args, names, allowed", BAD, ids=[f"{m} {' '.join(a)}" for m, a, _, _ in BAD]
)
def test_bad_tracking_input_is_one_clear_line(
    module: str, args: list[str], names: str, allowed: str, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    plain = module in ("pipelines.track", "pipelines.runs")  # not Hydra commands: no hydra.run.dir
    result = (
        run_cli(module, *args) if plain else run_cli(module, SMOKE, *args, f"hydra.run.dir={out}")
    )
    assert_one_line_error(result, names, allowed)
    assert_no_results(out)


def test_runs_refuses_a_bad_filter_and_a_missing_store(tmp_path: Path) -> None:
    missing = run_cli("pipelines.runs", f"tracking.uri={_store(tmp_path)}")
    assert_one_line_error(missing, "tracking.uri=", "no tracking store there yet")
    _ok(
        "pipelines.sweep",
        *SWEEP,
        "record=none",
        f"tracking.uri={_store(tmp_path)}",
        f"hydra.run.dir={tmp_path / 'sweep'}",
    )
    assert_one_line_error(
        run_cli("pipelines.runs", f"tracking.uri={_store(tmp_path)}", "filter=metrics.x <"),
        "filter='metrics.x <'",
        "MLflow's search syntax",
    )


# ------------------------------------------------------------------ naming (no MLflow, no SUMO)
@given(st.text())
def test_a_slug_is_always_a_valid_mlflow_name_part(text: str) -> None:
    from mlflow.utils.validation import _validate_metric_name

    name = slug(text)
    assert all(c.isascii() and (c.isalnum() or c in "_.-") for c in name)
    if name:
        _validate_metric_name(f"{name}/safety_rate")


def test_table_metrics_name_each_row_by_its_keys() -> None:
    table = pd.DataFrame(
        {
            "planner": ["SPAP+agg", "MPC"],
            "p1": [0.4, 0.0],
            "safety_rate": [1.0, 0.99],
            "note": ["x", "y"],
            "average_speed": [27.5, float("nan")],
        }
    )
    metrics = table_metrics(table, ["planner", "p1"])
    assert metrics == {
        "spap_agg/p1_0.4/safety_rate": 1.0,
        "spap_agg/p1_0.4/average_speed": 27.5,
        "mpc/p1_0/safety_rate": 0.99,
    }


def test_params_are_the_flattened_config_without_hydra() -> None:
    params = params_of(
        {
            "planner": {"n_samples": 50, "probs": [0.4, 0.6]},
            "record": None,
            "hydra": {"x": 1},
            "seed": 0,
        }
    )
    assert params == {
        "planner.n_samples": "50",
        "planner.probs": "[0.4, 0.6]",
        "record": "null",
        "seed": "0",
    }
