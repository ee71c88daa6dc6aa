"""Rerun recordings read back, record= selection in sweeps, and bit-for-bit replay of any episode."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from spap.episode.simulate import TIMING_COLUMNS
from spap.sweep.pipeline import run as run_sweep_pipeline
from spap.sweep.saved import sweep_config_from_saved
from tests.conftest import SMOKE, assert_one_line_error, compose_config, run_cli, run_process

pytestmark = pytest.mark.sumo
PLANNER_ENTITIES = {
    "/prediction/p1",
    "/prediction/p2",
    "/prediction/p3",
    "/gap/worst_case",
    "/planner/candidates",
    "/road/union",
}
COMMON_ENTITIES = {
    "/road/lanes",
    "/road/ego",
    "/road/s",
    "/speed/ego",
    "/speed/s",
    "/accel/ego",
    "/gap/actual",
    "/episode",
}


def _series(path: Path) -> dict[str, dict[int, float]]:
    """{entity: {step: value}} of every Scalars entity, plus the entity set under key '' (as keys)."""
    from rerun.chunk import RrdReader

    out: dict[str, dict[int, float]] = {}
    for chunk in RrdReader(str(path)).stream():
        values = out.setdefault(chunk.entity_path, {})
        batch = chunk.to_record_batch()
        if "Scalars:scalars" not in batch.schema.names:
            continue
        for step, value in zip(
            batch.column("step").to_pylist(), batch.column("Scalars:scalars").to_pylist()
        ):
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
    for planner, record in [
        ("spap", "[2,9]"),
        ("idm1", "unsafe"),
        ("mpc", "[4]"),
        ("greedy", "[3]"),
    ]:
        run_dir = tmp_path_factory.mktemp(planner)
        cfg = compose_config(
            "sweep",
            [SMOKE, f"planner={planner}", "episodes=40", f"record={record}", "record_cap=2"],
        )
        run_sweep_pipeline(cfg, run_dir)
        runs[planner] = run_dir
    return runs


def test_spap_recording_holds_the_planners_reasoning_and_the_episode(
    sweeps: dict[str, Path],
) -> None:
    run_dir = sweeps["spap"]
    row = pd.read_parquet(run_dir / "episodes.parquet").set_index("episode").loc[9]
    series = _series(run_dir / "recordings" / "spap_ep9.rrd")
    assert COMMON_ENTITIES | PLANNER_ENTITIES | {"/events"} <= set(series)
    speeds = series["/speed/ego"]
    assert sorted(speeds) == list(range(121))  # steps 0..120
    assert np.mean([speeds[k] for k in range(1, 121)]) == pytest.approx(
        row["average_speed"], abs=1e-12
    )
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
    # above d_m
    assert len(worst) >= 100 and all(gap > 10.0 for gap in worst.values() if gap < 100.0)


def test_idm_recording_has_no_planner_panels_and_unsafe_episodes_are_capped(
    sweeps: dict[str, Path],
) -> None:
    run_dir = sweeps["idm1"]
    episodes = pd.read_parquet(run_dir / "episodes.parquet")
    unsafe = episodes.loc[~episodes["safe"], "episode"].tolist()
    files = sorted((run_dir / "recordings").glob("*.rrd"))
    assert len(unsafe) >= 2 and [f.name for f in files] == sorted(
        f"idm1_ep{k}.rrd" for k in unsafe[:2]
    )
    series = _series(files[0])
    assert COMMON_ENTITIES <= set(series) and not PLANNER_ENTITIES & set(series)
    texts = _texts(files[0], "/events")
    assert any(text.startswith("unsafe") for text in texts)
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["recorded_episodes"] == unsafe[:2]


def test_record_none_writes_no_recordings(tmp_path: Path) -> None:
    run_sweep_pipeline(
        compose_config("sweep", [SMOKE, "planner=idm1", "episodes=30", "n_jobs=1"]), tmp_path
    )
    assert not (tmp_path / "recordings").exists()


def _assert_replayed(out: Path, row: pd.Series) -> None:
    replayed = json.loads((out / "episode.json").read_text())
    for key, value in row.items():
        if key in TIMING_COLUMNS:
            continue
        assert replayed[key] == (None if isinstance(value, float) and np.isnan(value) else value), (
            key
        )
    assert set(replayed) == set(row.index) | {"episode"}


def test_greedy_recording_shows_safety_eval_and_its_choice(sweeps: dict[str, Path]) -> None:
    path = sweeps["greedy"] / "recordings" / "greedy_ep3.rrd"
    series = _series(path)
    assert COMMON_ENTITIES | PLANNER_ENTITIES <= set(series)
    row = pd.read_parquet(sweeps["greedy"] / "episodes.parquet").set_index("episode").loc[3]
    assert np.mean([series["/speed/ego"][k] for k in range(1, 121)]) == pytest.approx(
        row["average_speed"], abs=1e-12
    )


@pytest.mark.parametrize("planner, episode", [("spap", 9), ("idm1", 5), ("mpc", 4), ("greedy", 3)])
def test_replay_reproduces_the_runs_row_bit_for_bit(
    sweeps: dict[str, Path], planner: str, episode: int, tmp_path: Path
) -> None:
    out = tmp_path / "replay"
    result = run_cli(
        "pipelines.replay",
        f"run={sweeps[planner]}",
        f"episode={episode}",
        f"planner={planner}",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == 0, result.stderr
    _assert_replayed(
        out, pd.read_parquet(sweeps[planner] / "episodes.parquet").set_index("episode").loc[episode]
    )
    assert (out / f"{planner}_ep{episode}.rrd").is_file()
    assert f"rerun {out / f'{planner}_ep{episode}.rrd'}" in result.stderr
    # the job log holds the run's messages
    assert "identical to the run's row" in (out / "replay.log").read_text()


def test_replay_of_a_table1_row_directory_in_a_fresh_process(
    table1_run: Path, tmp_path: Path
) -> None:
    """A row of an experiment is a run of its own (docs: run=DIR/rows/spap)."""
    out = tmp_path / "replay"
    episodes = pd.read_parquet(table1_run / "rows" / "spap_agg" / "episodes.parquet").set_index(
        "episode"
    )
    result = run_process(
        "pipelines.replay",
        f"run={table1_run / 'rows' / 'spap_agg'}",
        "episode=17",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == 0, result.stderr
    _assert_replayed(out, episodes.loc[17])
    assert (out / "spap_agg_ep17.rrd").is_file()


def test_replay_that_does_not_reproduce_its_row_says_so(
    sweeps: dict[str, Path], tmp_path: Path
) -> None:
    """A run whose row was changed after the fact (or a non-deterministic simulation) fails loudly."""
    run_dir = tmp_path / "run"
    shutil.copytree(sweeps["idm1"], run_dir)
    episodes = pd.read_parquet(run_dir / "episodes.parquet")
    episodes.loc[episodes["episode"] == 5, "average_speed"] += 1e-9
    episodes.to_parquet(run_dir / "episodes.parquet", index=False)
    result = run_cli(
        "pipelines.replay", f"run={run_dir}", "episode=5", f"hydra.run.dir={tmp_path / 'out'}"
    )
    assert_one_line_error(result, "episode 5 of IDM1", "average_speed", "not deterministic", code=1)


def test_a_run_without_its_manifest_is_read_from_hydras_saved_config(
    sweeps: dict[str, Path], tmp_path: Path
) -> None:
    """An interrupted run has no manifest.json yet; Hydra's .hydra/config.yaml (interpolations resolved) serves."""
    cfg = compose_config("sweep", [SMOKE, "planner=spap", "scenario.min_gap_m=12"])
    run_dir = tmp_path / "run"
    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    saved = sweep_config_from_saved(run_dir)
    # ${scenario.min_gap_m}
    assert saved.planner.safety_threshold_m == 12.0 and saved.scenario.min_gap_m == 12.0
    assert saved == OmegaConf.to_object(cfg)
    with_manifest = sweep_config_from_saved(sweeps["spap"])
    assert with_manifest.episodes == 40 and with_manifest.planner.name == "spap"


@pytest.mark.parametrize(
    "args, message",
    [
        (["run=/nonexistent/run", "episode=1"], "run='/nonexistent/run'"),
        (["episode=1"], "run is required"),
        (["RUN", "episode=999"], "episode=999"),
        (["RUN"], "episode is required"),
        (["RUN", "episode=1", "planner=spap"], "planner='spap'"),
        (["RUN", "episode=1", "planner=nope"], "planner='nope'"),
        (["RUN", "episode=1", "planners=[idm1,mpc]"], "has no run of planner"),
        (["RUN", "episode=1", "planner=idm1", "planners=[idm1,mpc]"], "give no planner"),
    ],
)
def test_bad_replay_input_is_one_clear_line(
    sweeps: dict[str, Path], args: list[str], message: str, tmp_path: Path
) -> None:
    args = [f"run={sweeps['idm1']}" if a == "RUN" else a for a in args]
    out = tmp_path / "replay"
    assert_one_line_error(run_cli("pipelines.replay", *args, f"hydra.run.dir={out}"), message)
    assert not (out / "episode.json").exists()


def test_replaying_fig2s_folder_without_a_point_names_its_points(tmp_path: Path) -> None:
    """Fig. 2's rows are points (rows/p1_0.400/<planner>): the folder itself is not one run to replay."""
    run = tmp_path / "figure_p1"
    for point in ("p1_0.000", "p1_0.400"):
        (run / "rows" / point / "spap").mkdir(parents=True)
        (run / "rows" / point / "spap" / "manifest.json").write_text("{}")
    for args in ([], ["planner=spap"]):
        result = run_cli(
            "pipelines.replay",
            f"run={run}",
            "episode=1",
            *args,
            f"hydra.run.dir={tmp_path / 'out'}",
        )
        assert_one_line_error(result, "not allowed", f"give run={run}/rows/POINT")
        assert "p1_0.000, p1_0.400" in result.stderr
