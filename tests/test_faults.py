"""An episode that fails is retried once, then recorded in failures.csv; a dead worker is replaced, and a
sweep whose workers keep dying stops with one line and its finished chunks kept for resume=true.

An output folder that cannot be written is refused before any work; a write that fails mid-run (a full
disk) stops the run with one line, its finished chunks kept for resume=true.

The worker-death and full-disk tests run in processes of their own: their faults are switched on by
environment variables or limits that the loky workers must inherit when they start."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from spap.cli import EXIT_RUN_FAILED
from tests.conftest import ROOT, SMOKE, assert_one_line_error, run_cli, run_process

pytestmark = pytest.mark.sumo
FAULTY = [SMOKE, "planner=idm1", "planner._target_=tests.faulty.FaultyPlanner", "episodes=12",
          "backend.chunk_episodes=2"]


def test_failing_episode_is_retried_then_recorded_and_the_sweep_goes_on(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_cli("pipelines.sweep", *FAULTY, f"hydra.run.dir={out}")  # needs no environment: in this process
    assert result.returncode == 0, result.stderr
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert sorted(episodes["episode"]) == [k for k in range(12) if k != 3]  # 5 may fail once, then succeeds
    failures = pd.read_csv(out / "failures.csv")
    assert failures["episode"].tolist() == [3]
    assert "injected fault: episode 3 always fails" in failures.loc[0, "failed"]
    assert pd.read_csv(out / "summary.csv").loc[0, "failed_episodes"] == 1
    assert "1 episode(s) failed twice" in result.stderr


def test_a_worker_that_dies_is_replaced_and_the_sweep_completes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_process("pipelines.sweep", *FAULTY, f"hydra.run.dir={out}", env={"SPAP_TEST_KILL_MARKER": str(tmp_path)})
    assert (tmp_path / "killed").exists(), "the injected worker death did not happen"
    assert result.returncode == 0, result.stderr
    assert "a worker process died" in result.stderr
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert sorted(episodes["episode"]) == [k for k in range(12) if k != 3]
    clean = tmp_path / "clean"
    assert run_cli("pipelines.sweep", SMOKE, "planner=idm1", "episodes=12", f"hydra.run.dir={clean}").returncode == 0
    reference = pd.read_parquet(clean / "episodes.parquet").set_index("episode").drop(index=3)
    got = episodes.set_index("episode")
    pd.testing.assert_frame_equal(got[["route", "safe", "average_speed"]], reference[["route", "safe", "average_speed"]])


def test_workers_that_keep_dying_stop_the_sweep_with_one_line_and_keep_its_chunks(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_process("pipelines.sweep", *FAULTY, f"hydra.run.dir={out}",
                         env={"SPAP_TEST_KILL_MARKER": str(tmp_path), "SPAP_TEST_KILL_ALWAYS": "1"})
    assert result.stderr.count("a worker process died") == 2  # WORKER_DEATH_RETRIES, then it gives up
    assert "stopped:" in result.stderr and "resume=true" in result.stderr
    error = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert result.returncode == EXIT_RUN_FAILED and len(error) == 1 and "died 3 times" in error[0], result.stderr
    assert "Traceback" not in result.stderr
    assert not (out / "episodes.parquet").exists()
    kept = pd.concat([pd.read_parquet(p) for p in (out / "chunks").glob("episodes_*.parquet")])
    assert 7 not in set(kept["episode"]) and {0, 1} <= set(kept["episode"])  # the chunks before the fault


def test_an_output_folder_that_cannot_be_written_is_one_line_before_any_work(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder\n")
    for module, args in [("pipelines.sweep", [SMOKE]), ("pipelines.table1", [SMOKE])]:
        assert_one_line_error(run_cli(module, *args, f"hydra.run.dir={blocker / 'run'}"),
                              f"hydra.run.dir='{blocker / 'run'}'", "is a file, not a folder")
    assert blocker.read_text() == "not a folder\n"


def _small_files_only() -> None:
    """Files may grow to 8 kB (Hydra's own files fit, a chunk of episodes does not): a disk that fills up."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # so that a write past the limit fails with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (8000, 8000))


def test_a_write_that_fails_mid_run_stops_it_with_one_line_and_the_resume_command(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "pipelines.sweep", SMOKE, "planner=idm1", "episodes=12",
                             "backend.chunk_episodes=4", "tracking=none", f"hydra.run.dir={out}"], cwd=ROOT,
                            capture_output=True,
                            text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            preexec_fn=_small_files_only)
    error = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert result.returncode == EXIT_RUN_FAILED and len(error) == 1, result.stderr
    assert "cannot write results in" in error[0] and "File too large" in error[0]
    assert "stopped:" in result.stderr and "resume=true" in result.stderr and "Traceback" not in result.stderr
    assert not (out / "episodes.parquet").exists() and (out / "chunks" / "config.json").is_file()
    resumed = run_cli("pipelines.sweep", SMOKE, "planner=idm1", "episodes=12", "backend.chunk_episodes=4",
                      "resume=true", f"hydra.run.dir={out}")  # with room again, the same command finishes it
    assert resumed.returncode == 0, resumed.stderr
    assert sorted(pd.read_parquet(out / "episodes.parquet")["episode"]) == list(range(12))
