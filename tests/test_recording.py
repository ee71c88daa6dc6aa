"""Rerun recordings read back, record= selection in sweeps, and bit-for-bit replay of any episode."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from spap.cli import EXIT_USER_ERROR
from spap.sweep.pipeline import run as run_sweep_pipeline
from spap.sweep.runner import TIMING_COLUMNS
from tests.conftest import compose_config, run_cli

pytestmark = pytest.mark.sumo
PLANNER_ENTITIES = {"/prediction/p1", "/prediction/p2", "/prediction/p3", "/gap/worst_case", "/planner/candidates",
                    "/road/union"}
COMMON_ENTITIES = {"/road/lanes", "/road/ego", "/road/s", "/speed/ego", "/speed/s", "/accel/ego", "/gap/actual",
                   "/episode"}


def _series(path: Path) -> dict[str, dict[int, float]]:
    """{entity: {step: value}} of every Scalars entity, plus the entity set under key '' (as keys)."""
    from rerun.chunk import RrdReader

    out: dict[str, dict[int, float]] = {}
    for chunk in RrdReader(str(path)).stream():
        values = out.setdefault(chunk.entity_path, {})
        batch = chunk.to_record_batch()
        if "Scalars:scalars" not in batch.schema.names:
            continue
        for step, value in zip(batch.column("step").to_pylist(), batch.column("Scalars:scalars").to_pylist()):
            values[int(step)] = float(value[0])
    return out


def _texts(path: Path, entity: str) -> list[str]:
    from rerun.chunk import RrdReader

    texts = []
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path == entity:
            texts += [t[0] for t in chunk.to_record_batch().column("TextLog:text").to_pylist()]
    return texts


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One small recorded sweep per planner family, in real SUMO."""
    runs = {}
    for planner, record in [("spap", "[2,9]"), ("idm1", "unsafe"), ("mpc", "[4]")]:
        run_dir = tmp_path_factory.mktemp(planner)
        cfg = compose_config("sweep", [f"planner={planner}", "episodes=40", "n_jobs=2", "progress=false",
                                       f"record={record}", "record_cap=2"])
        run_sweep_pipeline(cfg, run_dir)
        runs[planner] = run_dir
    return runs


def test_spap_recording_holds_the_planners_reasoning_and_the_episode(sweeps: dict[str, Path]) -> None:
    run_dir = sweeps["spap"]
    row = pd.read_parquet(run_dir / "episodes.parquet").set_index("episode").loc[9]
    series = _series(run_dir / "recordings" / "spap_ep9.rrd")
    assert COMMON_ENTITIES | PLANNER_ENTITIES | {"/events"} <= set(series)
    speeds = series["/speed/ego"]
    assert sorted(speeds) == list(range(121))  # steps 0..120
    assert np.mean([speeds[k] for k in range(1, 121)]) == pytest.approx(row["average_speed"], abs=1e-12)
    assert speeds[120] == pytest.approx(row["final_speed"], abs=1e-12)
    assert len(series["/accel/ego"]) == 120  # one decision per control step
    probs = np.array([[series[f"/prediction/p{i}"][k] for i in (1, 2, 3)] for k in range(120)])
    np.testing.assert_allclose(probs.sum(axis=1), 1.0)
    if row["route"] > 1:  # Fig. 3: route 1 drops out once S is in the ego's lane
        assert probs[-1, 0] == 0.0
    events = _texts(run_dir / "recordings" / "spap_ep9.rrd", "/events")
    assert any("S changes lane 0 -> 1" in text for text in events)


def test_mpc_recording_shows_its_branches_and_worst_case_gap(sweeps: dict[str, Path]) -> None:
    series = _series(sweeps["mpc"] / "recordings" / "mpc_ep4.rrd")
    assert {"/planner/candidates", "/road/plan", "/road/union", "/prediction/p1"} <= set(series)
    worst = series["/gap/worst_case"]
    assert len(worst) >= 100 and all(gap > 10.0 for gap in worst.values() if gap < 100.0)  # above d_m


def test_idm_recording_has_no_planner_panels_and_unsafe_episodes_are_capped(sweeps: dict[str, Path]) -> None:
    run_dir = sweeps["idm1"]
    episodes = pd.read_parquet(run_dir / "episodes.parquet")
    unsafe = episodes.loc[~episodes["safe"], "episode"].tolist()
    files = sorted((run_dir / "recordings").glob("*.rrd"))
    assert len(unsafe) >= 2 and [f.name for f in files] == sorted(f"idm1_ep{k}.rrd" for k in unsafe[:2])
    series = _series(files[0])
    assert COMMON_ENTITIES <= set(series) and not PLANNER_ENTITIES & set(series)
    texts = _texts(files[0], "/events")
    assert any(text.startswith("unsafe") for text in texts)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["recorded_episodes"] == unsafe[:2]


def test_record_none_writes_no_recordings(tmp_path: Path) -> None:
    run_sweep_pipeline(compose_config("sweep", ["planner=idm1", "episodes=30", "n_jobs=1", "progress=false",
                                                "record=none"]), tmp_path)
    assert not (tmp_path / "recordings").exists()


@pytest.mark.parametrize("planner, episode", [("spap", 9), ("idm1", 5), ("mpc", 4)])
def test_replay_reproduces_the_runs_row_bit_for_bit(sweeps: dict[str, Path], planner: str, episode: int,
                                                   tmp_path: Path) -> None:
    out = tmp_path / "replay"
    result = run_cli("pipelines.replay", f"run={sweeps[planner]}", f"episode={episode}", f"planner={planner}",
                     f"hydra.run.dir={out}")
    assert result.returncode == 0, result.stderr
    replayed = json.loads((out / "episode.json").read_text())
    row = pd.read_parquet(sweeps[planner] / "episodes.parquet").set_index("episode").loc[episode]
    for key, value in row.items():
        if key in TIMING_COLUMNS:
            continue
        assert replayed[key] == (None if isinstance(value, float) and np.isnan(value) else value), key
    assert set(replayed) == set(row.index) | {"episode"}
    assert (out / f"{planner}_ep{episode}.rrd").is_file()
    assert f"rerun {out / f'{planner}_ep{episode}.rrd'}" in result.stderr


@pytest.mark.parametrize("args, message", [
    (["run=/nonexistent/run", "episode=1"], "run='/nonexistent/run'"),
    (["episode=1"], "run is required"),
    (["RUN", "episode=999"], "episode=999"),
    (["RUN"], "episode is required"),
    (["RUN", "episode=1", "planner=spap"], "planner='spap'"),
    (["RUN", "episode=1", "planner=nope"], "planner='nope'"),
])
def test_bad_replay_input_is_one_clear_line(sweeps: dict[str, Path], args: list[str], message: str,
                                            tmp_path: Path) -> None:
    args = [f"run={sweeps['idm1']}" if a == "RUN" else a for a in args]
    out = tmp_path / "replay"
    result = run_cli("pipelines.replay", *args, f"hydra.run.dir={out}")
    assert result.returncode == EXIT_USER_ERROR, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr and not (out / "episode.json").exists()
