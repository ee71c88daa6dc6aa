"""A user's planner and prediction model from outside the package (examples/plugins, copied to a temporary
folder that is put on PYTHONPATH and on Hydra's search path), through every command, in SUMO; and every
way a plugin can be broken."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from spap.config.schema import ScenarioConfig
from spap.prediction.model import PredictionInput
from spap.scenario.spec import sample_episode
from tests.conftest import ROOT, SMOKE, assert_no_results, assert_one_line_error, run_process, typed
from tests.test_recording import _series

pytestmark = pytest.mark.sumo
BAD = {  # config name -> (class in tests.bad_plugins, group)
    "raises": ("Raises", "planner"),
    "returns_nan": ("ReturnsNan", "planner"),
    "returns_text": ("ReturnsText", "planner"),
    "too_strong": ("TooStrong", "planner"),
    "not_a_planner": ("NotAPlanner", "planner"),
    "missing_module": ("nowhere.Planner", "planner"),
    "bad_probs": ("BadProbabilities", "prediction"),
    "not_a_model": ("NotAPlanner", "prediction"),
}


@pytest.fixture(scope="module")
def plugins(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """examples/plugins copied outside the repository, plus configs for the broken plugins."""
    folder = tmp_path_factory.mktemp("user") / "plugins"
    shutil.copytree(ROOT / "examples" / "plugins", folder)
    for name, (cls, group) in BAD.items():
        target = cls if "." in cls else f"tests.bad_plugins.{cls}"
        (folder / "conf" / group / f"{name}.yaml").write_text(
            f"_target_: {target}\nname: {name}\n"
            + ("display_name: Bad\n" if group == "planner" else "")
        )
    (folder / "conf" / "planner" / "untyped.yaml").write_text(
        "_target_: tests.bad_plugins.Untyped\nname: untyped\ndisplay_name: Untyped\ngain_per_s: 0.5\n"
    )
    return folder


def _run(plugins: Path, module: str, *args: str):  # type: ignore[no-untyped-def]
    """``python -m module args`` in a new process, with the plugins on PYTHONPATH and on the search path."""
    return run_process(
        module,
        *args,
        f"hydra.searchpath=[file://{plugins / 'conf'}]",
        env={"PYTHONPATH": f"{plugins}:{ROOT}"},
    )


def _ok(plugins: Path, module: str, *args: str) -> str:
    result = _run(plugins, module, *args)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    return result.stdout + result.stderr


@pytest.fixture(scope="module")
def table1_with_plugin(plugins: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("table1_plugin") / "run"
    _ok(
        plugins,
        "pipelines.table1",
        SMOKE,
        "episodes=30",
        "planners=[spap,mpc_agg,most_likely]",
        "record=unsafe",
        f"hydra.run.dir={out}",
    )
    return out


def test_the_example_planner_gets_its_own_table1_row_paired_with_spap(
    table1_with_plugin: Path,
) -> None:
    table = pd.read_csv(table1_with_plugin / "table1.csv").set_index("planner")
    assert list(table.index) == ["SPAP", "MPC+agg", "MostLikely"]  # in the order of planners=[...]
    assert np.isnan(table.loc["MostLikely", "paper_average_speed"])  # not in the paper
    episodes = pd.read_parquet(table1_with_plugin / "episodes.parquet")
    specs = [
        g.set_index("episode")[["route", "q_a", "lc1_m", "s_gap0_m"]]
        for _, g in episodes.groupby("planner")
    ]
    for spec in specs[1:]:
        pd.testing.assert_frame_equal(spec, specs[0])  # the same episodes for the user's planner
    paired = pd.read_csv(table1_with_plugin / "paired_vs_spap.csv").set_index("planner")
    by = episodes.set_index(["planner", "episode"])["average_speed"]
    assert paired.loc["MostLikely", "average_speed_diff"] == pytest.approx(
        (by["MostLikely"] - by["SPAP"]).mean()
    )
    # Trusting one route is what the union sets prevent: unsafe episodes, recorded, where SPAP stays safe.
    mine = episodes[episodes["planner"] == "MostLikely"]
    assert (~mine["safe"]).sum() > 0 and episodes.loc[episodes["planner"] == "SPAP", "safe"].all()
    assert (
        len(list((table1_with_plugin / "rows" / "most_likely" / "recordings").glob("*.rrd")))
        == (~mine["safe"]).sum()
    )
    assert "| MostLikely |" in (table1_with_plugin / "table1.md").read_text()


def test_the_example_planners_episode_replays_bit_exact(
    plugins: Path, table1_with_plugin: Path, tmp_path: Path
) -> None:
    episodes = pd.read_parquet(table1_with_plugin / "rows" / "most_likely" / "episodes.parquet")
    unsafe = int(episodes.loc[~episodes["safe"], "episode"].iloc[0])
    out = tmp_path / "replay"
    _ok(
        plugins,
        "pipelines.replay",
        f"run={table1_with_plugin / 'rows' / 'most_likely'}",
        f"episode={unsafe}",
        "planner=most_likely",
        f"hydra.run.dir={out}",
    )
    replayed = json.loads((out / "episode.json").read_text())
    row = episodes.set_index("episode").loc[unsafe]
    assert replayed["safe"] is False and replayed["average_speed"] == row["average_speed"]
    # its own panel beside the built-in ones it inherits
    series = _series(out / f"most_likely_ep{unsafe}.rrd")
    assert set(series["/planner/scalars/trusted_route"].values()) <= {1.0, 2.0, 3.0}
    assert (
        series["/planner/scalars/trusted_route"]
        and "/road/union" in series
        and "/prediction/p1" in series
    )


def test_the_example_planner_and_prediction_are_benchmarked(plugins: Path, tmp_path: Path) -> None:
    out = tmp_path / "bench"
    _ok(
        plugins,
        "pipelines.bench",
        SMOKE,
        "planners=[idm1,spap,most_likely]",
        "prediction=smoothed",
        "episodes=2",
        "rounds=1",
        "speedup_episodes=2",
        "n_samples_values=[10]",
        "speedup_repeats=1",
        "memory_episodes=[4]",
        "reward_models=[]",
        f"hydra.run.dir={out}",
    )
    bench = json.loads((out / "bench.json").read_text())
    assert set(bench["planners"]) == {"IDM1", "SPAP", "MostLikely"}
    medians = {name: entry["episode_s_median"] for name, entry in bench["planners"].items()}
    assert bench["episode_over_idm1"]["MostLikely"] == pytest.approx(
        medians["MostLikely"] / medians["IDM1"], rel=1e-2
    )


def test_spap_runs_with_the_example_prediction_model(plugins: Path, tmp_path: Path) -> None:
    out = tmp_path / "table1"
    _ok(
        plugins,
        "pipelines.table1",
        SMOKE,
        "episodes=6",
        "planners=[idm1,spap]",
        "prediction=smoothed",
        "prediction.smoothing=0.9",
        f"hydra.run.dir={out}",
    )
    manifest = json.loads((out / "rows" / "spap" / "manifest.json").read_text())
    assert manifest["config"]["prediction"]["smoothing"] == 0.9
    episodes = pd.read_parquet(out / "episodes.parquet")
    spap = episodes[episodes["planner"] == "SPAP"]
    assert spap["prediction_conservative"].all()  # the true support: conservative
    # no prediction
    assert episodes.loc[episodes["planner"] == "IDM1", "prediction_conservative"].isna().all()
    replay = tmp_path / "replay"
    _ok(
        plugins,
        "pipelines.replay",
        f"run={out / 'rows' / 'spap'}",
        "episode=3",
        f"hydra.run.dir={replay}",
    )
    assert (
        json.loads((replay / "episode.json").read_text())["average_speed"]
        == spap.set_index("episode").loc[3, "average_speed"]
    )


def test_the_example_prediction_tells_smoothed_probabilities_and_sees_no_truth(
    plugins: Path,
) -> None:
    sys.path.insert(0, str(plugins))
    try:
        from spap_examples.predictions import SmoothedConfig, SmoothedPrediction
    finally:
        sys.path.remove(str(plugins))
    scenario = ScenarioConfig()
    spec = sample_episode(0, 5, scenario, typed().aggressiveness)
    seen = PredictionInput.of(spec, scenario, None)
    prediction = SmoothedPrediction(
        SmoothedConfig(_target_="x", name="smoothed", smoothing=0.3), scenario
    ).predict(seen)
    np.testing.assert_allclose(prediction.probs, 0.7 * np.asarray(spec.route_probs) + 0.1)
    assert prediction.covers(spec)
    # what a model must never see is not there
    assert not {"route", "q_a", "lc_gaps_m"} & set(vars(seen))


def test_a_plugin_schema_checks_its_keys(plugins: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert_one_line_error(
        _run(
            plugins,
            "pipelines.sweep",
            "planner=most_likely",
            "planner.trust_above=2",
            f"hydra.run.dir={out}",
        ),
        "planner.trust_above=2",
        "in [0, 1)",
    )
    assert_one_line_error(
        _run(
            plugins,
            "pipelines.sweep",
            "planner=most_likely",
            "+planner.nope=1",
            f"hydra.run.dir={out}",
        ),
        "planner.nope=1",
        "a key of MostLikelyRouteConfig",
    )
    assert_one_line_error(
        _run(
            plugins,
            "pipelines.sweep",
            "planner=spap",
            "prediction=smoothed",
            "prediction.smoothing=3",
            f"hydra.run.dir={out}",
        ),
        "prediction.smoothing=3",
        "in [0, 1]",
    )
    assert_no_results(out)


def test_a_plugin_without_a_schema_gets_its_keys_as_they_are(plugins: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    _ok(
        plugins,
        "pipelines.sweep",
        "planner=untyped",
        "planner.gain_per_s=0.8",
        "episodes=4",
        "progress=false",
        f"hydra.run.dir={out}",
    )
    assert (pd.read_parquet(out / "episodes.parquet")["planner"] == "Untyped").all()


def test_an_unknown_planner_lists_the_users_configs_too(plugins: Path, tmp_path: Path) -> None:
    result = _run(plugins, "pipelines.sweep", "planner=nope", f"hydra.run.dir={tmp_path / 'run'}")
    assert_one_line_error(result, "planner='nope'", "most_likely")
    assert "idm1" in result.stderr and "spap_schema" not in result.stderr


@pytest.mark.parametrize(
    "name, names, allowed",
    [
        (
            "missing_module",
            "planner._target_='nowhere.Planner'",
            "an importable class (ModuleNotFoundError",
        ),
        (
            "not_a_planner",
            "planner._target_='tests.bad_plugins.NotAPlanner'",
            "a subclass of spap.api.Planner",
        ),
        ("returns_nan", "planner='returns_nan'", "returned nan (float) at step 0"),
        ("returns_text", "planner='returns_text'", "returned 'fast' (str) at step 0"),
    ],
)
def test_a_broken_planner_is_one_clear_line_before_any_worker(
    plugins: Path, tmp_path: Path, name: str, names: str, allowed: str
) -> None:
    out = tmp_path / "run"
    assert_one_line_error(
        _run(plugins, "pipelines.sweep", f"planner={name}", "episodes=4", f"hydra.run.dir={out}"),
        names,
        allowed,
    )
    assert_no_results(out)


def test_a_planner_that_raises_shows_its_traceback_once_in_the_driver(
    plugins: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    result = _run(
        plugins, "pipelines.table1", SMOKE, "planners=[idm1,raises]", f"hydra.run.dir={out}"
    )
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert (
        len(errors) == 1
        and "planner='raises'" in errors[0]
        and "ValueError: my planner is broken" in errors[0]
    )
    assert (
        result.stderr.count("Traceback") == 1
        and 'raise ValueError("my planner is broken")' in result.stderr
    )
    assert (
        not (out / "rows" / "raises" / "episodes.parquet").exists()
        and not (out / "table1.csv").exists()
    )


@pytest.mark.parametrize(
    "name, names, allowed",
    [
        ("bad_probs", "prediction='bad_probs'", "must be finite, non-negative and sum to 1"),
        (
            "not_a_model",
            "prediction._target_='tests.bad_plugins.NotAPlanner'",
            "a subclass of spap.api.PredictionModel",
        ),
    ],
)
def test_a_broken_prediction_model_is_one_clear_line(
    plugins: Path, tmp_path: Path, name: str, names: str, allowed: str
) -> None:
    out = tmp_path / "run"
    assert_one_line_error(
        _run(
            plugins,
            "pipelines.sweep",
            "planner=spap",
            f"prediction={name}",
            "episodes=4",
            f"hydra.run.dir={out}",
        ),
        names,
        allowed,
    )
    assert_no_results(out)


def test_an_acceleration_out_of_bounds_is_clipped_and_counted(
    plugins: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    log = _ok(
        plugins,
        "pipelines.sweep",
        "planner=too_strong",
        "episodes=4",
        "record=none",
        f"hydra.run.dir={out}",
    )
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert (episodes["accel_clipped_steps"] > 0).all()
    assert pd.read_csv(out / "summary.csv")["accel_clipped_episodes"].iloc[0] == 4
    assert "clipped" in log and "accel_clipped_steps" in log
    built_in = _ok(
        plugins,
        "pipelines.sweep",
        "planner=mpc",
        "episodes=4",
        "record=none",
        f"hydra.run.dir={tmp_path / 'm'}",
    )
    assert "clipped" not in built_in
    assert (pd.read_parquet(tmp_path / "m" / "episodes.parquet")["accel_clipped_steps"] == 0).all()


def test_a_prediction_that_is_not_conservative_is_flagged_per_episode_and_counted(
    tmp_path: Path,
) -> None:
    from tests.conftest import run_cli

    out = tmp_path / "run"
    result = run_cli(
        "pipelines.sweep",
        SMOKE,
        "planner=mpc",
        "prediction=overconfident",
        "episodes=12",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == 0, result.stderr
    episodes = pd.read_parquet(out / "episodes.parquet")
    flagged = int((~episodes["prediction_conservative"].astype(bool)).sum())
    # a support at 20% of the truth's misses some episodes' gaps, not all
    assert 0 < flagged < len(episodes)
    assert pd.read_csv(out / "summary.csv")["unconservative_prediction_episodes"].iloc[0] == flagged
