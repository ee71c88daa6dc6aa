"""Interrupted runs: a killed sweep resumes to exactly the uninterrupted result; resuming with other settings is
refused; Ctrl-C and SIGTERM stop cleanly and say how to resume; damaged or foreign chunks are set aside and run
again; a live run's directory is refused to a second run, a killed run's lock is not."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from omegaconf import OmegaConf

from spap.cli import EXIT_INTERRUPTED, EXIT_USER_ERROR
from spap.episode.simulate import TIMING_COLUMNS
from spap.sweep.chunks import FINGERPRINT_KEY, SET_ASIDE_DIR, ChunkStore
from tests.conftest import (
    ROOT,
    SMOKE,
    assert_one_line_error,
    compose_config,
    run_cli,
    untracked,
    wait_for_chunks,
)

pytestmark = pytest.mark.sumo
ARGS = [SMOKE, "planner=spap", "episodes=40", "seed=4", "backend.chunk_episodes=4"]
LONG = [
    a if not a.startswith("episodes=") else "episodes=2000" for a in ARGS
]  # still running when signalled


def _start(
    run_dir: Path, args: list[str] = ARGS, stderr: int = subprocess.DEVNULL
) -> subprocess.Popen[bytes]:
    """The sweep in a process group of its own (so that a signal reaches it and its loky workers)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipelines.sweep",
            *untracked("pipelines.sweep", tuple(args)),
            f"hydra.run.dir={run_dir}",
        ],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=stderr,
        start_new_session=True,
        preexec_fn=_as_from_a_terminal,
    )


def _as_from_a_terminal() -> None:
    """Ctrl-C's default action, as a shell gives it to a foreground command: a test run in the background
    (nohup, ``&``) passes SIGINT on ignored, and Python would then never raise KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_kill_9_mid_sweep_then_resume_equals_an_uninterrupted_run(tmp_path: Path) -> None:
    killed = tmp_path / "killed"
    process = _start(killed)
    wait_for_chunks(process, killed, 3)
    os.killpg(process.pid, signal.SIGKILL)  # the sweep and its loky workers, no clean-up
    process.wait()
    assert not (killed / "episodes.parquet").exists()
    partial = pd.concat(
        [pd.read_parquet(p) for p in (killed / "chunks").glob("episodes_*.parquet")]
    )
    assert 0 < len(partial) < 40

    # without resume=true: refused
    again = run_cli("pipelines.sweep", *ARGS, f"hydra.run.dir={killed}")
    assert again.returncode == EXIT_USER_ERROR and "resume=true" in again.stderr

    resumed = run_cli("pipelines.sweep", *ARGS, "resume=true", f"hydra.run.dir={killed}")
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(partial)} of 40 episodes already done" in resumed.stderr
    assert not (killed / "chunks").exists()

    clean = tmp_path / "clean"
    # in this process
    assert run_cli("pipelines.sweep", *ARGS, f"hydra.run.dir={clean}").returncode == 0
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
    process = _start(run_dir, LONG, stderr=subprocess.PIPE)
    wait_for_chunks(process, run_dir, 1)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == EXIT_INTERRUPTED, stderr.decode()
    text = stderr.decode()
    assert "interrupted:" in text and "resume=true" in text and f"hydra.run.dir={run_dir}" in text
    assert "Traceback" not in text
    assert not (run_dir / "episodes.parquet").exists() and list(
        (run_dir / "chunks").glob("episodes_*.parquet")
    )
    assert "interrupted:" in (run_dir / "sweep.log").read_text()


@pytest.mark.parametrize("to_group", [False, True], ids=["to the sweep", "to its process group"])
def test_sigterm_stops_like_ctrl_c(tmp_path: Path, to_group: bool) -> None:
    """What a batch scheduler sends (to the job's processes) or ``kill PID`` (to one)."""
    run_dir = tmp_path / "run"
    process = _start(run_dir, LONG, stderr=subprocess.PIPE)
    wait_for_chunks(process, run_dir, 1)
    (os.killpg if to_group else os.kill)(process.pid, signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    text = stderr.decode()
    assert process.returncode == 128 + signal.SIGTERM, text
    assert "interrupted:" in text and "resume=true" in text and "Traceback" not in text
    assert not (run_dir / "episodes.parquet").exists() and list(
        (run_dir / "chunks").glob("episodes_*.parquet")
    )


def _resolved(args: list[str]) -> dict:
    return OmegaConf.to_container(compose_config("sweep", args), resolve=True)


def test_damaged_and_foreign_chunks_are_set_aside_and_their_episodes_run_again(
    tmp_path: Path,
) -> None:
    args = [SMOKE, "planner=spap", "episodes=16", "seed=6", "backend.chunk_episodes=4"]
    clean = tmp_path / "clean"
    assert run_cli("pipelines.sweep", *args, f"hydra.run.dir={clean}").returncode == 0
    rows = pd.read_parquet(clean / "episodes.parquet").to_dict("records")
    # what an interrupted run of ``args`` leaves: four finished chunks ...
    run_dir = tmp_path / "run"
    store = ChunkStore(run_dir)
    store.open(_resolved(args), resume=False)
    for first in (0, 4, 8, 12):
        store.write(rows[first : first + 4])
    chunks = run_dir / "chunks"
    name = "episodes_{:07d}_{:07d}.parquet".format
    truncated = chunks / name(4, 7)  # ... then damaged: a chunk cut short,
    truncated.write_bytes(truncated.read_bytes()[:100])
    other = ChunkStore(tmp_path / "other")  # one from a run with another seed,
    other.open(_resolved([*args, "seed=7"]), resume=False)
    other.write(rows[8:12])
    (other.directory / name(8, 11)).replace(chunks / name(8, 11))
    # and one whose episodes are not those its name says
    (chunks / name(0, 3)).replace(chunks / name(12, 15))
    result = run_cli("pipelines.sweep", *args, "resume=true", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr
    for file, reason in [
        (name(4, 7), "cannot be read"),
        (name(8, 11), "another config"),
        (name(12, 15), "not those its name says"),
    ]:
        assert f"set aside chunk {file}: it" in result.stderr and reason in result.stderr, (
            file,
            result.stderr,
        )
        assert (run_dir / SET_ASIDE_DIR / file).is_file()
    # nothing was merged from them
    assert "resuming: 0 of 16 episodes already done" not in result.stderr
    a = pd.read_parquet(run_dir / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    b = pd.read_parquet(clean / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_a_live_runs_directory_is_refused_and_a_killed_runs_lock_is_not(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    process = _start(run_dir)
    wait_for_chunks(process, run_dir, 1)
    # alive (it holds the lock) but frozen, so it cannot finish meanwhile
    os.killpg(process.pid, signal.SIGSTOP)
    try:
        for module, args in [
            ("pipelines.sweep", ARGS),
            ("pipelines.sweep", [*ARGS, "resume=true"]),
            ("pipelines.table1", [SMOKE]),
        ]:
            assert_one_line_error(
                run_cli(module, *args, f"hydra.run.dir={run_dir}"),
                "is writing there now",
                f"a sweep (pid {process.pid}",
            )
        assert not (run_dir / "episodes.parquet").exists() and not (run_dir / "table1.csv").exists()
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    assert (run_dir / ".spap.lock").is_file()  # left behind by the killed run ...
    resumed = run_cli("pipelines.sweep", *ARGS, "resume=true", f"hydra.run.dir={run_dir}")
    assert resumed.returncode == 0, resumed.stderr  # ... but the kernel dropped its lock
    assert (
        len(pd.read_parquet(run_dir / "episodes.parquet")) == 40
        and not (run_dir / ".spap.lock").exists()
    )


def test_resuming_with_another_chunk_size_fills_the_gaps_and_keeps_episode_order(
    tmp_path: Path,
) -> None:
    """Chunks of 4 with a gap, finished in chunks of 6: one new chunk spans the gap (4..7 and 12..13), so the
    merged table cannot be the chunks end to end and is sorted instead; it equals an uninterrupted run."""
    args = [SMOKE, "planner=spap", "episodes=16", "seed=6", "backend.chunk_episodes=4"]
    clean = tmp_path / "clean"
    assert run_cli("pipelines.sweep", *args, f"hydra.run.dir={clean}").returncode == 0
    rows = pd.read_parquet(clean / "episodes.parquet").to_dict("records")
    run_dir = tmp_path / "run"
    store = ChunkStore(run_dir)
    store.open(_resolved(args), resume=False)
    store.write(rows[0:4])
    store.write(rows[8:12])
    result = run_cli(
        "pipelines.sweep",
        *args,
        "backend.chunk_episodes=6",
        "resume=true",
        f"hydra.run.dir={run_dir}",
    )
    assert result.returncode == 0, result.stderr
    assert "resuming: 8 of 16 episodes already done" in result.stderr
    a = pd.read_parquet(run_dir / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    b = pd.read_parquet(clean / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def _rows(first: int, planner: str, conservative: bool | None, gap_m: float | None) -> list[dict]:
    """Rows shaped like a sweep's: ints, floats (NaN), a string, a bool and a column that may be None; an
    unsafe step count of None when ``gap_m`` is 0 (pandas makes that integer column a float one)."""
    return [
        {
            "episode": first + k,
            "planner": planner,
            "safe": k % 3 != 0,
            "unsafe_steps": None if gap_m == 0.0 and k == 2 else k % 3,
            "min_gap_m": float("nan") if k == 1 else (gap_m if k == 2 else 10.0 + k),
            "prediction_conservative": conservative,
        }
        for k in range(5)
    ]


@pytest.mark.parametrize(
    "chunks",
    [
        pytest.param(
            [("IDM1", None, 3.0)] * 3, id="a column of None: arrow's null type throughout"
        ),
        pytest.param([("SPAP", True, 3.0), ("SPAP", False, 4.0)], id="bools"),
        pytest.param(
            [("SPAP", None, 3.0), ("SPAP", True, 3.0)], id="None first, a bool later: pandas again"
        ),
        pytest.param(
            [("MPC", True, 3.0), ("MPC", True, None)], id="a None float: null, as pandas makes it"
        ),
        pytest.param(
            [("MPC", True, 3.0), ("MPC", True, 0.0)], id="a None integer: pandas types it again"
        ),
    ],
)
def test_every_chunk_is_stored_as_pandas_would_store_its_rows(
    tmp_path: Path, chunks: list[tuple[str, bool | None, float | None]]
) -> None:
    """ChunkStore.write builds later chunks straight from the rows in the first one's schema: each chunk file
    holds exactly the table pandas makes of its rows (types, values, metadata and the run's fingerprint)."""
    store = ChunkStore(tmp_path)
    store.open({"episodes": 100, "seed": 0}, resume=False)
    for index, (planner, conservative, gap_m) in enumerate(chunks):
        rows = _rows(10 * index, planner, conservative, gap_m)
        store.write(rows)
        expected = pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False)
        got = pq.read_table(store.files()[index])
        assert got.schema.metadata[FINGERPRINT_KEY] == store.fingerprint
        assert got.replace_schema_metadata(
            {k: v for k, v in got.schema.metadata.items() if k != FINGERPRINT_KEY}
        ).equals(expected, check_metadata=True)
