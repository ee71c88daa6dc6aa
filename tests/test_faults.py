"""Code that raises on an episode stops the sweep with one line naming the planner and the episode (the
traceback logged once), unless on_failure=carry_on, when the episode goes into failures.csv and no claim
holds; a simulator failure is retried once on a fresh simulator; a dead worker is replaced, and a sweep
whose workers keep dying stops with one line and its finished chunks kept for resume=true.

An output folder that cannot be written is refused before any work; a write that fails mid-run (a full
disk) stops the run with one line, its finished chunks kept for resume=true.

The worker-death and full-disk tests run in processes of their own: their faults are switched on by
environment variables or limits that the loky workers must inherit when they start."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from spap.cli import EXIT_RUN_FAILED
from spap.experiments.claims import table1_claims
from spap.sweep.outputs import summarise
from tests.conftest import ROOT, SMOKE, assert_one_line_error, run_cli, run_process

pytestmark = pytest.mark.sumo
FAULTY = [
    SMOKE,
    "planner=idm1",
    "planner._target_=tests.faulty.FaultyPlanner",
    "episodes=12",
    "backend.chunk_episodes=2",
]


def _error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("error: ")]


def test_code_that_raises_stops_the_sweep_naming_planner_and_episode(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_cli("pipelines.sweep", *FAULTY, f"hydra.run.dir={out}")
    error = _error_lines(result.stderr)
    assert result.returncode == EXIT_RUN_FAILED and len(error) == 1, result.stderr
    assert "IDM1 on episode 3 raised IndexError: injected fault: episode 3 always fails" in error[0]
    assert "on_failure=carry_on" in error[0]
    # logged once, by the driver
    assert result.stderr.count("Traceback (most recent call last)") == 1
    assert "in _reset" in result.stderr  # the planner's own frame, from the worker
    assert "stopped:" in result.stderr and "resume=true" in result.stderr
    assert not (out / "episodes.parquet").exists() and not (out / "summary.csv").exists()


def test_carry_on_records_a_bug_without_retrying_it_and_retries_a_simulator_failure(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    result = run_cli("pipelines.sweep", *FAULTY, "on_failure=carry_on", f"hydra.run.dir={out}")
    assert result.returncode == 0, result.stderr
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert sorted(episodes["episode"]) == [
        k for k in range(12) if k != 3
    ]  # 5: SUMO failed once, retried
    failures = pd.read_csv(out / "failures.csv")
    assert failures["episode"].tolist() == [3] and failures.loc[0, "kind"] == "bug"
    assert "IndexError: injected fault: episode 3 always fails" in failures.loc[0, "failed"]
    assert "in _reset" in failures.loc[0, "traceback"]
    summary = pd.read_csv(out / "summary.csv")
    assert summary.loc[0, "failed_episodes"] == 1 and summary.loc[0, "episodes"] == 11
    assert json.loads((out / "manifest.json").read_text())["failed_episodes"] == [3]
    assert "1 episode(s) failed" in result.stderr and "no claim holds" in result.stderr


def test_a_planner_that_raises_where_it_would_be_unsafe_never_passes_the_safety_claim(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    result = run_cli(
        "pipelines.sweep",
        SMOKE,
        "planner=idm1",
        "planner._target_=tests.faulty.HidesUnsafePlanner",
        "planner.display_name=MPC",
        "episodes=60",
        "on_failure=carry_on",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == 0, result.stderr
    episodes, failures = (
        pd.read_parquet(out / "episodes.parquet"),
        pd.read_csv(out / "failures.csv"),
    )
    assert episodes["safe"].all() and len(failures) > 0  # every finished episode is safe
    summary = summarise(episodes, failures)
    assert summary.loc[0, "safety_rate"] == 1.0 and summary.loc[0, "failed_episodes"] == len(
        failures
    )
    claims = {c.text: c for c in table1_claims(summary, episodes, 25.0)}
    safety = claims["exactly 100% safe (zero unsafe episodes): MPC"]
    assert not safety.holds and f"MPC {len(failures)}" in safety.evidence


def test_sumo_failing_twice_on_an_episode_stops_the_sweep_as_a_simulator_error(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    result = run_cli(
        "pipelines.sweep",
        SMOKE,
        "planner=idm1",
        "planner._target_=tests.faulty.SimulatorAlwaysFails",
        "episodes=4",
        f"hydra.run.dir={out}",
    )
    error = _error_lines(result.stderr)
    assert result.returncode == EXIT_RUN_FAILED and len(error) == 1, result.stderr
    assert (
        "SUMO failed twice running IDM1 on episode 2" in error[0]
        and "Traceback" not in result.stderr
    )


def test_a_worker_that_dies_is_replaced_and_the_sweep_completes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_process(
        "pipelines.sweep",
        *FAULTY,
        "on_failure=carry_on",
        f"hydra.run.dir={out}",
        env={"SPAP_TEST_KILL_MARKER": str(tmp_path)},
    )
    assert (tmp_path / "killed").exists(), "the injected worker death did not happen"
    assert result.returncode == 0, result.stderr
    assert "a worker process died" in result.stderr
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert sorted(episodes["episode"]) == [k for k in range(12) if k != 3]
    clean = tmp_path / "clean"
    assert (
        run_cli(
            "pipelines.sweep", SMOKE, "planner=idm1", "episodes=12", f"hydra.run.dir={clean}"
        ).returncode
        == 0
    )
    reference = pd.read_parquet(clean / "episodes.parquet").set_index("episode").drop(index=3)
    got = episodes.set_index("episode")
    pd.testing.assert_frame_equal(
        got[["route", "safe", "average_speed"]], reference[["route", "safe", "average_speed"]]
    )


def test_workers_that_keep_dying_stop_the_sweep_with_one_line_and_keep_its_chunks(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    result = run_process(
        "pipelines.sweep",
        *FAULTY,
        "on_failure=carry_on",
        f"hydra.run.dir={out}",
        env={"SPAP_TEST_KILL_MARKER": str(tmp_path), "SPAP_TEST_KILL_ALWAYS": "1"},
    )
    # WORKER_DEATH_RETRIES, then it gives up
    assert result.stderr.count("a worker process died") == 2
    assert "stopped:" in result.stderr and "resume=true" in result.stderr
    error = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert (
        result.returncode == EXIT_RUN_FAILED and len(error) == 1 and "died 3 times" in error[0]
    ), result.stderr
    assert "Traceback" not in result.stderr
    assert not (out / "episodes.parquet").exists()
    kept = pd.concat([pd.read_parquet(p) for p in (out / "chunks").glob("episodes_*.parquet")])
    # the chunks before the fault
    assert 7 not in set(kept["episode"]) and {0, 1} <= set(kept["episode"])


def test_an_output_folder_that_cannot_be_written_is_one_line_before_any_work(
    tmp_path: Path,
) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder\n")
    for module, args in [("pipelines.sweep", [SMOKE]), ("pipelines.table1", [SMOKE])]:
        assert_one_line_error(
            run_cli(module, *args, f"hydra.run.dir={blocker / 'run'}"),
            f"hydra.run.dir='{blocker / 'run'}'",
            "is a file, not a folder",
        )
    assert blocker.read_text() == "not a folder\n"


def _small_files_only() -> None:
    """Files may grow to 8 kB (Hydra's own files fit, a chunk of episodes does not): a disk that fills up."""
    # so that a write past the limit fails with EFBIG instead
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (8000, 8000))


def test_a_write_that_fails_mid_run_stops_it_with_one_line_and_the_resume_command(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipelines.sweep",
            SMOKE,
            "planner=idm1",
            "episodes=12",
            "backend.chunk_episodes=4",
            "tracking=none",
            f"hydra.run.dir={out}",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        preexec_fn=_small_files_only,
    )
    error = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert result.returncode == EXIT_RUN_FAILED and len(error) == 1, result.stderr
    assert "cannot write results in" in error[0] and "File too large" in error[0]
    assert (
        "stopped:" in result.stderr
        and "resume=true" in result.stderr
        and "Traceback" not in result.stderr
    )
    assert not (out / "episodes.parquet").exists() and (out / "chunks" / "config.json").is_file()
    resumed = run_cli(
        "pipelines.sweep",
        SMOKE,
        "planner=idm1",
        "episodes=12",
        "backend.chunk_episodes=4",
        "resume=true",
        f"hydra.run.dir={out}",
    )  # with room again, the same command finishes it
    assert resumed.returncode == 0, resumed.stderr
    assert sorted(pd.read_parquet(out / "episodes.parquet")["episode"]) == list(range(12))


TABLE1_FAULTY = [
    SMOKE,
    "planners=[idm3]",
    "planner._target_=tests.faulty.FaultyPlanner",
    "episodes=8",
    "record=none",
]


def test_table1_stops_at_a_row_whose_planner_raises(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_cli("pipelines.table1", *TABLE1_FAULTY, f"hydra.run.dir={out}")
    error = _error_lines(result.stderr)
    assert result.returncode == EXIT_RUN_FAILED and len(error) == 1, result.stderr
    assert "IDM3 on episode 3 raised IndexError" in error[0]
    assert not (out / "table1.csv").exists() and not (out / "claims.json").exists()


def test_table1_carrying_on_over_failures_shows_them_and_no_claim_holds(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_cli(
        "pipelines.table1", *TABLE1_FAULTY, "on_failure=carry_on", f"hydra.run.dir={out}"
    )
    assert result.returncode == 0, result.stderr
    table = pd.read_csv(out / "table1.csv").set_index("planner")
    assert table.loc["IDM3", "episodes"] == 7 and table.loc["IDM3", "failed_episodes"] == 1
    # the episodes that ran were safe: only the count tells
    assert table.loc["IDM3", "safety_rate"] == 1.0
    assert "| IDM3 | 7 (+1 failed) |" in (out / "table1.md").read_text()
    failures = pd.read_csv(out / "failures.csv")
    assert failures[["episode", "planner"]].values.tolist() == [[3, "IDM3"]]
    claims = json.loads((out / "claims.json").read_text())
    assert claims and not any(c["holds"] for c in claims)
    assert (
        claims[0]["text"] == "every episode of every row ran to its end"
        and "IDM3 1" in claims[0]["evidence"]
    )
    safety = next(c for c in claims if c["text"].startswith("exactly 100% safe"))
    assert safety["checked"] is False and "not checked" in safety["evidence"]
    assert "**not checked**: exactly 100% safe" in (out / "claims.md").read_text()
    assert json.loads((out / "manifest.json").read_text())["failed_episodes"] == 1

    readme = tmp_path / "README.md"
    readme.write_text("<!-- published:table1:start -->\n<!-- published:table1:end -->\n")
    publish = [
        "pipelines.publish",
        f"table1={out}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={tmp_path / 'published'}",
        f"report={tmp_path / 'report.md'}",
    ]
    assert_one_line_error(
        run_cli(*publish), f"table1='{out}'", "1 of its episodes failed", "allow_failures=true"
    )
    assert not (tmp_path / "published").exists()
    assert run_cli(*publish, "allow_failures=true").returncode == 0
    assert "not checked" in readme.read_text()
