"""backend=dask gives the loky results, on a LocalCluster and on a separately started scheduler + workers."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from spap.episode.simulate import TIMING_COLUMNS
from spap.sweep.runner import run_sweep
from tests.conftest import SMOKE, assert_one_line_error, run_cli, typed

pytestmark = pytest.mark.sumo
BASE = [SMOKE, "planner=spap", "episodes=16", "seed=2", "backend.chunk_episodes=3"]


def _frame(*overrides: str) -> pd.DataFrame:
    return run_sweep(typed(overrides=[*BASE, *overrides])).drop(columns=list(TIMING_COLUMNS))


@pytest.fixture(scope="module")
def loky_result() -> pd.DataFrame:
    return _frame("n_jobs=1")


def test_dask_local_cluster_equals_loky(loky_result: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(_frame("backend=dask", "n_jobs=2"), loky_result, check_exact=True)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_dask_on_a_separately_started_cluster_equals_loky(loky_result: pd.DataFrame) -> None:
    dask = str(Path(sys.executable).with_name("dask"))
    address = f"tcp://127.0.0.1:{_free_port()}"
    port = address.rsplit(":", 1)[1]
    started = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        started.append(subprocess.Popen([dask, "worker", address, "--nworkers", "2", "--nthreads", "1",
                                         "--no-dashboard", "--host", "127.0.0.1"],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        from dask.distributed import Client

        deadline = time.monotonic() + 60
        with Client(address, timeout=30) as client:
            while len(client.scheduler_info()["workers"]) < 2:
                assert time.monotonic() < deadline, "dask workers did not start"
                time.sleep(0.2)
        result = _frame("backend=dask", f"backend.address={address}")
        pd.testing.assert_frame_equal(result, loky_result, check_exact=True)
    finally:
        for process in reversed(started):
            os.killpg(process.pid, signal.SIGTERM)
            process.wait(timeout=30)


@pytest.mark.parametrize("args, message", [
    (["backend=dask", "backend.address=tcp://127.0.0.1:1", "backend.connect_timeout_s=1"], "no dask scheduler answers"),
    (["backend=dask", "backend.address=localhost"], "tcp://HOST:8786"),
    (["backend.address=tcp://127.0.0.1:8786"], "backend=dask"),
])
def test_bad_dask_settings_are_one_clear_line(args: list[str], message: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert_one_line_error(run_cli("pipelines.sweep", "planner=idm1", "episodes=5", *args, f"hydra.run.dir={out}"),
                          message)
    assert not (out / "episodes.parquet").exists()
