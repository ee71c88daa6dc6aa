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
from omegaconf import OmegaConf

from spap.cli import EXIT_INTERRUPTED, EXIT_USER_ERROR
from spap.episode.simulate import TIMING_COLUMNS
from spap.sweep.chunks import ChunkStore
from tests.conftest import ROOT, SMOKE, assert_one_line_error, compose_config, run_cli

pytestmark = pytest.mark.sumo
ARGS = [SMOKE, "planner=spap", "episodes=40", "seed=4", "backend.chunk_episodes=4"]


def _start(run_dir: Path, args: list[str] = ARGS, stderr: int = subprocess.DEVNULL) -> subprocess.Popen[bytes]:
    """The sweep in a process group of its own (so that a signal reaches it and its loky workers)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "pipelines.sweep", *args, f"hydra.run.dir={run_dir}"], cwd=ROOT,
                            env=env, stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True,
                            preexec_fn=_as_from_a_terminal)


def _as_from_a_terminal() -> None:
    """Ctrl-C's default action, as a shell gives it to a foreground command: a test run in the background
    (nohup, ``&``) passes SIGINT on ignored, and Python would then never raise KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_chunks(process: subprocess.Popen[bytes], run_dir: Path, count: int) -> None:
    deadline = time.monotonic() + 120
    while len(list((run_dir / "chunks").glob("episodes_*.parquet"))) < count:
        assert process.poll() is None, "the sweep ended before it could be stopped"
        assert time.monotonic() < deadline, f"fewer than {count} chunks written within 120 s"
        time.sleep(0.05)


def test_kill_9_mid_sweep_then_resume_equals_an_uninterrupted_run(tmp_path: Path) -> None:
    killed = tmp_path / "killed"
    process = _start(killed)
    _wait_for_chunks(process, killed, 3)
    os.killpg(process.pid, signal.SIGKILL)  # the sweep and its loky workers, no clean-up
    process.wait()
    assert not (killed / "episodes.parquet").exists()
    partial = pd.concat([pd.read_parquet(p) for p in (killed / "chunks").glob("episodes_*.parquet")])
    assert 0 < len(partial) < 40

    again = run_cli("pipelines.sweep", *ARGS, f"hydra.run.dir={killed}")  # without resume=true: refused
    assert again.returncode == EXIT_USER_ERROR and "resume=true" in again.stderr

    resumed = run_cli("pipelines.sweep", *ARGS, "resume=true", f"hydra.run.dir={killed}")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(partial)} of 40 episodes already done" in resumed.stderr
    assert not (killed / "chunks").exists()

    clean = tmp_path / "clean"
    assert run_cli("pipelines.sweep", *ARGS, f"hydra.run.dir={clean}").returncode == 0  # in this process
    a = pd.read_parquet(killed / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    b = pd.read_parquet(clean / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_resume_with_different_settings_is_refused(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    store = ChunkStore(run_dir)  # what an interrupted run leaves (the kill itself: the test above)
    store.open(OmegaConf.to_container(compose_config("sweep", ARGS), resolve=True), resume=False)
    store.write([{"episode": 0, "planner": "SPAP", "safe": True}])
    other = [a if not a.startswith("seed=") else "seed=5" for a in ARGS]
    result = run_cli("pipelines.sweep", *other, "resume=true", f"hydra.run.dir={run_dir}")
    assert_one_line_error(result, "resume=true", "seed", code=EXIT_USER_ERROR)
    assert not (run_dir / "episodes.parquet").exists()


def test_ctrl_c_stops_cleanly_and_says_how_to_resume(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    long = [a if not a.startswith("episodes=") else "episodes=2000" for a in ARGS]  # still running when signalled
    process = _start(run_dir, long, stderr=subprocess.PIPE)
    _wait_for_chunks(process, run_dir, 1)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == EXIT_INTERRUPTED, stderr.decode()
    text = stderr.decode()
    assert "interrupted:" in text and "resume=true" in text and f"hydra.run.dir={run_dir}" in text
    assert "Traceback" not in text
    assert not (run_dir / "episodes.parquet").exists() and list((run_dir / "chunks").glob("episodes_*.parquet"))
    assert "interrupted:" in (run_dir / "sweep.log").read_text()
