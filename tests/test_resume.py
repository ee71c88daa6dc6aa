"""A killed sweep resumes to exactly the uninterrupted result; resuming with other settings is refused."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from spap.cli import EXIT_USER_ERROR
from spap.sweep.runner import TIMING_COLUMNS
from tests.conftest import ROOT, run_cli

pytestmark = pytest.mark.sumo
ARGS = ["planner=spap", "episodes=60", "seed=4", "n_jobs=2", "backend.chunk_episodes=4", "record=none",
        "progress=false"]


def _start(run_dir: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "pipelines.sweep", *ARGS, f"hydra.run.dir={run_dir}"], cwd=ROOT,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


def test_kill_9_mid_sweep_then_resume_equals_an_uninterrupted_run(tmp_path: Path) -> None:
    killed = tmp_path / "killed"
    process = _start(killed)
    deadline = time.monotonic() + 120
    while len(list((killed / "chunks").glob("episodes_*.parquet"))) < 3:
        assert process.poll() is None, "the sweep ended before it could be killed"
        assert time.monotonic() < deadline, "no chunks written within 120 s"
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the sweep and its loky workers, no clean-up
    process.wait()
    assert not (killed / "episodes.parquet").exists()
    partial = pd.concat([pd.read_parquet(p) for p in (killed / "chunks").glob("episodes_*.parquet")])
    assert 0 < len(partial) < 60

    again = run_cli("pipelines.sweep", *ARGS, f"hydra.run.dir={killed}")  # without resume=true: refused
    assert again.returncode == EXIT_USER_ERROR and "resume=true" in again.stderr

    resumed = run_cli("pipelines.sweep", *ARGS, "resume=true", f"hydra.run.dir={killed}")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(partial)} of 60 episodes already done" in resumed.stderr
    assert not (killed / "chunks").exists()

    clean = tmp_path / "clean"
    assert run_cli("pipelines.sweep", *ARGS, f"hydra.run.dir={clean}").returncode == 0
    a = pd.read_parquet(killed / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    b = pd.read_parquet(clean / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_resume_with_different_settings_is_refused(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    process = _start(run_dir)
    deadline = time.monotonic() + 120
    while not list((run_dir / "chunks").glob("episodes_*.parquet")):
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    other = [a if not a.startswith("seed=") else "seed=5" for a in ARGS]
    result = run_cli("pipelines.sweep", *other, "resume=true", f"hydra.run.dir={run_dir}")
    assert result.returncode == EXIT_USER_ERROR
    assert result.stderr.strip().splitlines() == [result.stderr.strip()] and "seed" in result.stderr
    assert not (run_dir / "episodes.parquet").exists()


def test_ctrl_c_stops_cleanly_and_says_how_to_resume(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    process = subprocess.Popen([sys.executable, "-m", "pipelines.sweep", *ARGS, f"hydra.run.dir={run_dir}"], cwd=ROOT,
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while not list((run_dir / "chunks").glob("episodes_*.parquet")):
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr.decode()
    text = stderr.decode()
    assert "interrupted:" in text and "resume=true" in text and f"hydra.run.dir={run_dir}" in text
    assert "Traceback" not in text
    assert not (run_dir / "episodes.parquet").exists() and list((run_dir / "chunks").glob("episodes_*.parquet"))
