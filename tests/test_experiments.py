"""Table I, Fig. 2, Table II, render, runs, publish and bench through their commands, at smoke scale in SUMO."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest

from spap.experiments.paper import paper_table1, paper_table2
from tests.conftest import SMOKE, assert_no_results, assert_one_line_error, run_cli, run_process

pytestmark = pytest.mark.sumo
PAPER_ORDER = ["IDM1", "IDM2", "IDM3", "MPC", "MPC+agg", "SPAP", "SPAP+agg"]
EPISODE_COLUMNS = [
    "episode",
    "planner",
    "route",
    "q_a",
    "p1",
    "p2",
    "p3",
    "safe",
    "min_gap_m",
    "average_speed",
    "final_speed",
    "plan_time_mean_s",
    "plan_time_max_s",
]
SPEC_COLUMNS = [
    "route",
    "q_a",
    "p1",
    "p2",
    "p3",
    "lc1_m",
    "lc2_m",
    "ego_v0_mps",
    "s_gap0_m",
    "s_v0_mps",
]


def _ok(module: str, *args: str) -> str:
    result = run_cli(module, *args)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    return result.stdout + result.stderr


def test_table1_writes_the_contract_files_with_the_papers_numbers_beside_ours(
    table1_run: Path,
) -> None:
    table = pd.read_csv(table1_run / "table1.csv")
    assert list(table.columns[:8]) == [
        "planner",
        "episodes",
        "safety_rate",
        "average_speed",
        "final_speed",
        "paper_safety_rate",
        "paper_average_speed",
        "paper_final_speed",
    ]
    assert list(table["planner"]) == PAPER_ORDER == list(paper_table1()["planner"])
    paper = paper_table1().set_index("planner")
    for row in table.itertuples():
        assert row.paper_average_speed == paper.loc[row.planner, "average_speed"]
        assert row.paper_safety_rate == paper.loc[row.planner, "safety_rate"]
        assert row.safety_rate_ci_low <= row.safety_rate <= row.safety_rate_ci_high
        assert row.average_speed_ci_low < row.average_speed < row.average_speed_ci_high
    assert (table["episodes"] == 40).all() and (table["failed_episodes"] == 0).all()
    assert "| SPAP |" in (table1_run / "table1.md").read_text()
    claims = (table1_run / "claims.md").read_text()
    assert "exactly 100% safe" in claims and "claims hold" in claims
    # the same claims, for the tracking store
    structured = json.loads((table1_run / "claims.json").read_text())
    assert len(structured) == claims.count("- **") and {
        "text",
        "holds",
        "evidence",
        "checked",
    } == set(structured[0])
    assert f"{sum(c['holds'] for c in structured)} of {len(structured)} claims hold" in claims
    assert json.loads((table1_run / "manifest.json").read_text())["pipeline"] == "table1"


def test_table1_gives_final_speed_by_route_and_who_ends_ahead(table1_run: Path) -> None:
    episodes = pd.read_parquet(table1_run / "episodes.parquet")
    routes = pd.read_csv(table1_run / "by_route.csv").set_index(["planner", "route"])
    for (planner, route), group in episodes.groupby(["planner", "route"]):
        row = routes.loc[(planner, route)]
        assert row["episodes"] == len(group)
        assert row["final_speed"] == pytest.approx(group["final_speed"].mean())
        assert row["ends_ahead_share"] == pytest.approx((group["final_gap_m"] < 0).mean())
    ends = episodes.set_index(["planner", "episode"])
    assert (ends["final_gap_m"] != 0).all() and ends[
        "final_gap_m"
    ].abs().max() < 500  # d_S - d_E at the end [m]
    assert "ego ends ahead of S" in (table1_run / "table1.md").read_text()


def test_table1_rows_face_the_same_episodes_and_are_paired_against_spap(table1_run: Path) -> None:
    episodes = pd.read_parquet(table1_run / "episodes.parquet")
    assert set(EPISODE_COLUMNS) <= set(episodes.columns)
    specs = [group.set_index("episode")[SPEC_COLUMNS] for _, group in episodes.groupby("planner")]
    for spec in specs[1:]:
        pd.testing.assert_frame_equal(spec, specs[0])
    paired = pd.read_csv(table1_run / "paired_vs_spap.csv").set_index("planner")
    by = episodes.set_index(["planner", "episode"])["average_speed"]
    assert paired.loc["IDM1", "average_speed_diff"] == pytest.approx(
        (by["IDM1"] - by["SPAP"]).mean()
    )
    assert set(paired.index) == set(PAPER_ORDER) - {"SPAP"}


def test_render_rebuilds_the_tables_from_the_episodes_without_simulating(
    table1_run: Path, tmp_path: Path
) -> None:
    copy = tmp_path / "copy"
    # no rows: nothing to re-simulate
    shutil.copytree(table1_run, copy, ignore=shutil.ignore_patterns("rows"))
    for name in ("table1.csv", "table1.md", "claims.md", "claims.json", "paired_vs_spap.csv"):
        (copy / name).unlink()
    _ok("pipelines.render", f"run={copy}")
    # replay commands name the copy
    for name in (
        "table1.csv",
        "table1.md",
        "claims.md",
        "claims.json",
        "paired_vs_spap.csv",
    ):
        assert (copy / name).read_text().replace(str(copy), str(table1_run)) == (
            table1_run / name
        ).read_text(), name


def test_resume_reuses_finished_rows(table1_run: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(table1_run, copy)
    output = _ok(
        "pipelines.table1",
        SMOKE,
        "episodes=40",
        "record=unsafe",
        "record_cap=2",
        "resume=true",
        f"hydra.run.dir={copy}",
    )
    assert output.count("finished earlier, reused") == 7
    columns = [c for c in EPISODE_COLUMNS if not c.startswith("plan_time")]
    pd.testing.assert_frame_equal(
        pd.read_parquet(copy / "episodes.parquet")[columns],
        pd.read_parquet(table1_run / "episodes.parquet")[columns],
    )


def test_planner_keys_apply_to_the_rows_that_have_them(tmp_path: Path) -> None:
    out = tmp_path / "run"
    _ok(
        "pipelines.table1",
        SMOKE,
        "episodes=2",
        "planners=[idm1,spap]",
        "planner.n_samples=7",
        f"hydra.run.dir={out}",
    )
    spap = json.loads((out / "rows" / "spap" / "manifest.json").read_text())["config"]["planner"]
    idm = json.loads((out / "rows" / "idm1" / "manifest.json").read_text())["config"]["planner"]
    assert spap["n_samples"] == 7 and "n_samples" not in idm


def test_figure_p1_sweeps_p1_with_p3_fixed_and_draws_two_panels(tmp_path: Path) -> None:
    out = tmp_path / "run"
    _ok(
        "pipelines.figure_p1",
        SMOKE,
        "episodes=4",
        "planners=[idm1,spap]",
        "p1_values=[0.0,0.3,0.8]",
        f"hydra.run.dir={out}",
    )
    figure = pd.read_csv(out / "figure_p1.csv")
    assert list(figure.columns[:5]) == [
        "planner",
        "p1",
        "safety_rate",
        "average_speed",
        "final_speed",
    ]
    assert sorted(set(figure["p1"])) == [0.0, 0.3, 0.8] and set(figure["planner"]) == {
        "IDM1",
        "SPAP",
    }
    episodes = pd.read_parquet(out / "episodes.parquet")
    np.testing.assert_allclose(episodes["p1"], episodes["p1_setting"])
    np.testing.assert_allclose(episodes["p3"], 0.2)
    np.testing.assert_allclose(episodes["p2"], 0.8 - episodes["p1"], atol=1e-9)
    image = matplotlib.image.imread(out / "figure_p1.png")
    assert image.shape[1] > 1000 and image.shape[0] > 400
    assert "100% safe at every p1" in (out / "claims.md").read_text()


def test_table2_reports_time_per_step_next_to_the_papers_column(tmp_path: Path) -> None:
    out = tmp_path / "run"
    _ok(
        "pipelines.table2",
        SMOKE,
        "episodes=3",
        "n_samples_values=[5,10]",
        "timing_episodes=2",
        "timing_rounds=2",
        "sampling_check_episodes=2",
        "sampling_check_reference=100",
        f"hydra.run.dir={out}",
    )
    table = pd.read_csv(out / "table2.csv")
    assert list(table.columns[:5]) == [
        "n_samples",
        "time_cost_s",
        "safety_rate",
        "average_speed",
        "final_speed",
    ]
    assert list(table["n_samples"]) == [5, 10]
    assert (table["time_cost_s"] > table["plan_time_s"]).all() and (table["plan_time_s"] > 0).all()
    timing = pd.read_csv(out / "time_cost.csv")  # the interleaved timing is the time cost column
    assert list(timing["n_samples"]) == [5, 10] and (timing["episodes"] == 2).all()
    np.testing.assert_allclose(table["time_cost_s"], timing["step_s_median"])
    assert (table["sweep_time_cost_s"] > 0).all() and (table["timing_episodes"] == 2).all()
    assert "interleaved" in (out / "table2.md").read_text()
    paper = paper_table2().set_index("n_samples")
    assert np.isnan(table.loc[0, "paper_time_cost_s"])
    assert table.loc[1, "paper_time_cost_s"] == paper.loc[10, "time_cost_s"]
    episodes = pd.read_parquet(out / "episodes.parquet")
    np.testing.assert_allclose(
        episodes[["p1", "p2", "p3"]].to_numpy(), [[0.4, 0.4, 0.2]] * len(episodes)
    )
    saved = json.loads((out / "rows" / "n_samples_5" / "spap" / "manifest.json").read_text())[
        "config"
    ]
    assert saved["planner"]["n_samples"] == 5
    # how much the draw matters, on the sweeps' first episodes
    check = pd.read_csv(out / "sampling.csv")
    assert list(check["n_samples"]) == [5, 10] and (check["episodes"] == 2).all()
    assert (check["decisions"] == 2 * 120).all() and check["choice_changed_share"].between(
        0, 1
    ).all()
    assert "How much the draw of samples matters" in (out / "table2.md").read_text()


def test_publish_regenerates_the_readme_section_from_the_run(
    table1_run: Path, tmp_path: Path
) -> None:
    readme = tmp_path / "README.md"
    readme.write_text(
        "intro\n<!-- published:table1:start -->\nold\n<!-- published:table1:end -->\nrest\n"
    )
    report = tmp_path / "reproduction.md"
    _ok(
        "pipelines.publish",
        f"table1={table1_run}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={tmp_path / 'published'}",
        f"report={report}",
    )
    text = readme.read_text()
    assert "\nold\n" not in text and text.startswith("intro") and text.rstrip().endswith("rest")
    assert (table1_run / "table1.md").read_text().strip() in text
    # the run's provenance, as recorded
    manifest = json.loads((table1_run / "manifest.json").read_text())
    assert f"{manifest['cpu']}, {manifest['cpu_count']} cores" in text
    assert f"wall time {manifest['wall_time_s'] / 60:.1f} min" in text
    assert f"commit {manifest['git']['commit'][:10]}" in text
    assert (tmp_path / "published" / "table1" / "table1.csv").read_text() == (
        table1_run / "table1.csv"
    ).read_text()


BAD = [
    ("pipelines.table1", ["planners=[idm1,foo]"], "planners", "idm1"),
    ("pipelines.table1", ["episodes=0"], "episodes=0", "positive"),
    ("pipelines.table1", ["planner.nonsense=1"], "planner.nonsense", "a key of the rows' planners"),
    ("pipelines.table1", ["planners=[spap]", "planner.n_samples=0"], "planner.n_samples=0", ">= 1"),
    ("pipelines.figure_p1", ["p1_values=[0.2,0.9]"], "p1_values", "[0, 0.8]"),
    ("pipelines.table2", ["n_samples_values=[0]"], "n_samples_values", ">= 1"),
    (
        "pipelines.table2",
        ["scenario.route_probs=[0.5,0.6,0.2]"],
        "scenario.route_probs",
        "sum to 1",
    ),
    ("pipelines.table2", ["timing_episodes=2", "timing_rounds=3"], "timing_rounds=3", "[1, 2]"),
    (
        "pipelines.table2",
        ["sampling_check_reference=100"],
        "sampling_check_reference=100",
        ">= the largest N_s (200)",
    ),
    ("pipelines.render", ["run=/nonexistent"], "run='/nonexistent'", "finished experiment"),
    ("pipelines.bench", ["episodes=0"], "episodes=0", ">= 1"),
    ("pipelines.bench", ["episodes=3", "rounds=5"], "rounds=5", "[1, 3]"),
    (
        "pipelines.bench",
        ["reward_models=[sampled,nope]"],
        "reward_models",
        "names from sampled, adaptive, recourse",
    ),
]


@pytest.mark.parametrize(
    "module, args, names, allowed", BAD, ids=[f"{m} {' '.join(a)}" for m, a, _, _ in BAD]
)
def test_bad_input_is_one_clear_line(
    module: str, args: list[str], names: str, allowed: str, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    plain = module == "pipelines.render"  # not a Hydra command: no hydra.run.dir
    assert_one_line_error(
        run_cli(module, *args, *([] if plain else [f"hydra.run.dir={out}"])), names, allowed
    )
    assert_no_results(out)


def test_bench_writes_the_contract_keys_and_is_tracked(tmp_path: Path) -> None:
    out, store = tmp_path / "bench", f"sqlite:///{tmp_path / 'store' / 'mlflow.db'}"
    _ok(
        "pipelines.bench",
        SMOKE,
        "planners=[idm1,spap]",
        "episodes=2",
        "rounds=2",
        "speedup_episodes=4",
        "n_samples_values=[10,20]",
        "speedup_repeats=1",
        "memory_episodes=[20,60]",
        "reward_models=[recourse]",
        "reward_model_horizons_s=[3]",
        "uncertain_speed_planners=[spap,mpc]",
        "traffic_planners=[idm1,spap]",
        "traffic_vehicles=[1,2]",
        f"tracking.uri={store}",
        f"hydra.run.dir={out}",
    )
    bench = json.loads((out / "bench.json").read_text())
    # in traffic: each row against IDM1 at its K, and each planner's decision against its own at K = 1
    assert set(bench["traffic"]) == {"IDM1 K=1", "SPAP K=1", "IDM1 K=2", "SPAP K=2"}
    traffic = bench["traffic"]
    assert bench["traffic_episode_over_idm1"]["SPAP K=2"] == pytest.approx(
        traffic["SPAP K=2"]["episode_s_median"] / traffic["IDM1 K=2"]["episode_s_median"]
    )
    assert bench["traffic_episode_over_idm1"]["IDM1 K=2"] == 1.0
    assert bench["traffic_decision_over_k1"]["SPAP K=2"] == pytest.approx(
        traffic["SPAP K=2"]["decision_ms_median"] / traffic["SPAP K=1"]["decision_ms_median"]
    )
    assert bench["targets"]["traffic_decision_over_k1"]["SPAP K=4"] == 4.0
    # the bench as an MLflow run: bench.json's numbers as metrics
    from mlflow.tracking import MlflowClient

    run = MlflowClient(store).search_runs(
        [MlflowClient(store).get_experiment_by_name("bench").experiment_id]
    )[0]
    assert run.data.metrics["planners/spap/decision_ms_median"] == pytest.approx(
        bench["planners"]["SPAP"]["decision_ms_median"]
    )
    assert "bench.json" in {a.path for a in MlflowClient(store).list_artifacts(run.info.run_id)}
    assert bench["n_samples"] == 50 and bench["cpu"]
    assert set(bench["planners"]) == {"IDM1", "SPAP"} and set(bench["reward_models"]) == {
        "SPAP recourse Q 3s"
    }
    assert set(bench["uncertain_speed"]) == {"SPAP uncertain speed", "MPC uncertain speed"}
    every = {
        **bench["planners"],
        **bench["reward_models"],
        **bench["uncertain_speed"],
    }  # each over IDM1's, same run
    assert (
        set(bench["episode_over_idm1"]) == set(every) and bench["episode_over_idm1"]["IDM1"] == 1.0
    )
    spap_ratio = every["SPAP"]["episode_s_median"] / every["IDM1"]["episode_s_median"]
    assert bench["episode_over_idm1"]["SPAP"] == pytest.approx(spap_ratio)
    # docs/targets.md, printed beside the ratio
    assert bench["targets"]["episode_over_idm1"]["SPAP"] == 5.0
    assert bench["targets_met"]["episode_over_idm1.SPAP"] == (spap_ratio <= 5.0)
    assert "episode_over_idm1.IDM1" not in bench["targets_met"]
    # the bare SUMO episode, timed in the same rounds: every row's ratio to it, IDM1's target included
    bare = bench["bare_sumo_episode"]
    assert bare["episodes"] == 2 and 0 < bare["episode_s_median"]
    assert set(bench["episode_over_bare_sumo"]) == set(every)
    idm1_over_bare = every["IDM1"]["episode_s_median"] / bare["episode_s_median"]
    assert bench["episode_over_bare_sumo"]["IDM1"] == pytest.approx(idm1_over_bare)
    assert bench["targets"]["episode_over_bare_sumo"] == {
        "IDM1": 1.5,
        "SPAP": 6.0,
        "SPAP+agg": 6.0,
        "MPC": 5.0,
        "MPC+agg": 5.0,
    }
    assert bench["targets_met"]["episode_over_bare_sumo.IDM1"] == (idm1_over_bare <= 1.5)
    log_text = (out / "bench.log").read_text()
    assert "x bare SUMO" in log_text and "bare SUMO episode" in log_text
    spap_line = next(
        line for line in log_text.splitlines() if line.startswith("SPAP ") and "<= 5:" in line
    )
    verdict = "NOT met" if spap_ratio > 5.0 else "met"  # the IDM1 column's (the bare one's follows)
    assert f"{spap_ratio:.2f}" in spap_line and f"<= 5: {verdict} " in spap_line
    assert "x IDM1 episode" in log_text and "x N_s = 50" in log_text
    assert any(line.startswith("SPAP uncertain speed ") for line in log_text.splitlines())
    for entry in bench["planners"].values():
        assert (
            entry["decision_ms_median"] > 0
            and entry["decision_ms_p95"] >= entry["decision_ms_median"]
        )
        assert entry["episode_s_median"] > 0 and entry["decisions"] == 240
    assert [r["n_samples"] for r in bench["n_samples_sweep"]] == [10, 20]
    speedup = bench["speedup"]
    assert speedup["n_jobs_1_all_s"] == [speedup["n_jobs_1_s"]] and speedup["n_jobs_2_all_s"] == [
        speedup["n_jobs_2_s"]
    ]
    assert speedup["ratio"] == pytest.approx(speedup["n_jobs_1_s"] / speedup["n_jobs_2_s"])
    assert min(speedup["n_jobs_1_s"], speedup["n_jobs_2_s"]) > 0
    small, large = bench[
        "memory_at_scale"
    ]  # each sweep in a fresh process: driver and workers measured apart
    assert (small["episodes"], large["episodes"]) == (20, 60) and small["workers"] >= 2
    assert 50 < small["driver_peak_mib"] < 4096 and 50 < small["worker_peak_mib"] < 4096
    assert bench["memory_largest_over_smallest"] == pytest.approx(
        large["driver_peak_mib"] / small["driver_peak_mib"]
    )
    assert bench["worker_memory_largest_over_smallest"] == pytest.approx(
        large["worker_peak_mib"] / small["worker_peak_mib"]
    )
    assert "memory_largest_over_smallest" in bench["targets_met"]


def test_a_manifest_records_the_code_a_run_started_with(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A long run must not stamp the commit the checkout reached by its end."""
    from spap.sweep import manifest

    states = iter([{"commit": "a" * 40, "dirty": False}, {"commit": "b" * 40, "dirty": True}])
    monkeypatch.setattr(manifest, "git_state", lambda: next(states))
    start = manifest.run_start()
    manifest.git_state()  # the checkout moves on
    assert manifest.build_manifest("sweep", {}, [], start)["git"] == {
        "commit": "a" * 40,
        "dirty": False,
    }


MECHANISM = [
    "selected_variants=[spap,spap_uniform,greedy,mpc,mpc_no_comfort,spap_forget]",
    "reward_horizons_s=[1,3]",
]


@pytest.fixture(scope="module")
def mechanism_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One smoke mechanism run, shared by its own test and the reproduction report's."""
    out = tmp_path_factory.mktemp("mechanism") / "run"
    _ok("pipelines.mechanism", SMOKE, "episodes=4", *MECHANISM, f"hydra.run.dir={out}")
    return out


def test_mechanism_pairs_each_variant_on_the_same_episodes_at_each_reward_horizon(
    mechanism_run: Path,
) -> None:
    out = mechanism_run
    results = pd.read_csv(out / "mechanism.csv")
    assert sorted(zip(results["variant"], results["reward_horizon_s"])) == [
        ("greedy", -1.0),
        ("mpc", -1.0),
        ("mpc_no_comfort", -1.0),
        ("spap", 1.0),
        ("spap", 3.0),
        ("spap_forget", 1.0),
        ("spap_uniform", 1.0),
        ("spap_uniform", 3.0),
    ]  # spap_forget fixes its reward horizon at 1 s
    saved = json.loads(
        (out / "rows" / "spap_uniform" / "reward_horizon_3s" / "manifest.json").read_text()
    )["config"]
    assert saved["prediction"]["name"] == "uniform" and saved["planner"]["reward_horizon_s"] == 3.0
    # only the comparisons among the selected variants
    paired = pd.read_csv(out / "mechanism_paired.csv")
    assert {(a, b) for a, b in zip(paired["a"], paired["b"])} == {
        ("spap", "spap_uniform"),
        ("spap", "greedy"),
        ("spap", "mpc"),
        ("greedy", "mpc"),
        ("spap", "spap_forget"),
        ("spap", "mpc_no_comfort"),
        ("greedy", "mpc_no_comfort"),
        ("mpc_no_comfort", "mpc"),
    }
    assert list(paired.loc[paired["b"] == "spap_forget", "reward_horizon_s"]) == [
        1.0
    ]  # only where both ran
    row = paired[
        (paired["a"] == "spap") & (paired["b"] == "greedy") & (paired["reward_horizon_s"] == 3.0)
    ].iloc[0]
    spap = pd.read_parquet(
        out / "rows" / "spap" / "reward_horizon_3s" / "episodes.parquet"
    ).set_index("episode")
    greedy = pd.read_parquet(out / "rows" / "greedy" / "episodes.parquet").set_index("episode")
    assert list(spap.index) == list(greedy.index) == [0, 1, 2, 3]
    diff = spap["average_speed"] - greedy["average_speed"]
    assert row["average_speed_diff"] == pytest.approx(diff.mean())
    assert row["identical_episodes"] == int((diff == 0).sum())
    # neither has a reward horizon
    assert len(paired[(paired["a"] == "greedy") & (paired["b"] == "mpc")]) == 1
    assert "Greedy faster than MPC (paired" in (out / "claims.md").read_text()


def test_the_uncertain_speed_experiment_sets_each_variants_box(tmp_path: Path) -> None:
    """Variants with their own scenario keys (S's box) on the same episodes; N_s compared within each box."""
    out = tmp_path / "run"
    _ok(
        "pipelines.uncertain_speed",
        SMOKE,
        "episodes=3",
        "selected_variants=[n10_w0,n50_w0,n10_w50,n50_w50,mpc]",
        "reward_horizons_s=[3]",
        "tracking=none",
        f"hydra.run.dir={out}",
    )
    rows = out / "rows"
    narrow = json.loads((rows / "n50_w50" / "reward_horizon_3s" / "manifest.json").read_text())[
        "config"
    ]
    point = json.loads((rows / "n10_w0" / "reward_horizon_3s" / "manifest.json").read_text())[
        "config"
    ]
    assert (
        narrow["scenario"]["s_speed_gain_box_per_s"] == [0.3, 1.25]
        and narrow["planner"]["n_samples"] == 50
    )
    assert (
        point["scenario"]["s_speed_gain_box_per_s"] is None and point["planner"]["n_samples"] == 10
    )
    assert json.loads((rows / "mpc" / "manifest.json").read_text())["config"]["scenario"][
        "s_accel_max_box_mps2"
    ] == [0.5, 3.0]  # the experiment's scenario: uncertain_speed's box
    boxed = pd.read_parquet(rows / "n50_w50" / "reward_horizon_3s" / "episodes.parquet")
    assert (
        boxed["s_speed_gain_per_s"].between(0.3, 1.25).all()
        and boxed["s_speed_gain_per_s"].nunique() == 3
    )
    assert (
        pd.read_parquet(rows / "n10_w0" / "reward_horizon_3s" / "episodes.parquet")[
            "s_speed_gain_per_s"
        ]
        == 0.5
    ).all()
    paired = pd.read_csv(out / "uncertain_speed_paired.csv")
    assert {(a, b) for a, b in zip(paired["a"], paired["b"])} == {
        ("n50_w0", "n10_w0"),
        ("n50_w50", "n10_w50"),
    }
    assert "SPAP N_s=50 w=0.5 faster than SPAP N_s=10 w=0.5" in (out / "claims.md").read_text()
    assert (out / "uncertain_speed.md").is_file() and (out / "uncertain_speed.csv").is_file()


BAD_MECHANISM = [
    (["selected_variants=[spap,nope]"], "selected_variants", "names from spap"),
    (["variants.spap.nonsense=1"], "variants.spap.nonsense='1'", "unknown key in variants.spap"),
    (["+variants.spap.nonsense=1"], "variants.spap.nonsense=1", "a key of planner spap: "),
    (["variants.spap.planner=foo"], "variants.spap.planner='foo'", "one of greedy"),
    (["comparisons=[[spap,nope]]"], "comparisons", "pairs of two different variants"),
    (
        ["readings.probabilities=[spap,mpc_forget]"],
        "readings.probabilities",
        "each [A, B] one of comparisons",
    ),
    (["reward_horizons_s=[0]"], "reward_horizons_s", "horizons > 0 s"),
    (
        ["+variants.spap.prediction_keys={nope:1}"],
        "variants.spap.prediction_keys.nope=1",
        "a prediction key: name",
    ),
    (
        ["+variants.spap.scenario_keys={nope:1}"],
        "variants.spap.scenario_keys.nope=1",
        "a scenario key: episode_s",
    ),
]


@pytest.mark.parametrize(
    "args, names, allowed", BAD_MECHANISM, ids=[" ".join(a) for a, _, _ in BAD_MECHANISM]
)
def test_bad_mechanism_input_is_one_clear_line(
    args: list[str], names: str, allowed: str, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    assert_one_line_error(
        run_cli("pipelines.mechanism", *args, f"hydra.run.dir={out}"), names, allowed
    )
    assert_no_results(out)


def test_the_reproduction_report_holds_every_claim_the_pipelines_check(
    table1_run: Path, mechanism_run: Path, tmp_path: Path
) -> None:
    mechanism = mechanism_run
    readme = tmp_path / "README.md"
    readme.write_text(
        "<!-- published:table1:start -->\n<!-- published:table1:end -->\n"
        "<!-- published:mechanism:start -->\n<!-- published:mechanism:end -->\n"
    )
    report = tmp_path / "reproduction.md"
    _ok(
        "pipelines.publish",
        f"table1={table1_run}",
        f"mechanism={mechanism}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={tmp_path / 'published'}",
        f"report={report}",
    )
    text = report.read_text()
    for run in (table1_run, mechanism):
        claims = [
            line for line in (run / "claims.md").read_text().splitlines() if line.startswith("- **")
        ]
        assert claims and all(line in text for line in claims)
    assert "## Fig. 2" in text and "Not published yet" in text  # a run not published says so
    paired = pd.read_csv(mechanism / "mechanism_paired.csv").set_index(
        ["a", "b", "reward_horizon_s"]
    )
    row = paired.loc[("spap", "spap_uniform", 1.0)]
    # numbers from the run
    assert f"{row.average_speed_diff:+.3f} [{row.average_speed_diff_ci_low:+.3f}" in text
    assert (
        "SPAP - MPC at the 1 s reward horizon" in text
        and "not published yet (S's speed uncertain" in text
    )


def test_a_recourse_run_is_published_in_the_report_beside_the_default(
    table1_run: Path, tmp_path: Path
) -> None:
    recourse = tmp_path / "recourse"
    _ok(
        "pipelines.table1",
        SMOKE,
        "episodes=3",
        "planners=[mpc_agg,spap,spap_agg]",
        "planner.reward_model=recourse",
        f"hydra.run.dir={recourse}",
    )
    readme = tmp_path / "README.md"
    readme.write_text("<!-- published:table1:start -->\n<!-- published:table1:end -->\n")
    published, report = tmp_path / "published", tmp_path / "reproduction.md"
    wrong = run_cli(
        "pipelines.publish",
        f"table1={table1_run}",
        f"table1_recourse={table1_run}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={published}",
        f"report={report}",
    )
    assert_one_line_error(wrong, "table1_recourse=", "planner.reward_model=recourse")
    assert not published.exists() and not report.exists()  # checked before anything is copied
    _ok(
        "pipelines.publish",
        f"table1={table1_run}",
        f"table1_recourse={recourse}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={published}",
        f"report={report}",
    )
    text = report.read_text()
    claims = [
        line
        for line in (recourse / "claims.md").read_text().splitlines()
        if line.startswith("- **")
    ]
    assert claims and all(line in text for line in claims)
    assert "## Table I, recourse Q (ours)" in text and "| Table I | " in text
    spap = pd.read_csv(recourse / "table1.csv").set_index("planner").loc["SPAP"]
    assert (
        f"SPAP {pd.read_csv(table1_run / 'table1.csv').set_index('planner').loc['SPAP', 'average_speed']:.2f}"
        in text
    )
    assert f"{spap.average_speed:.2f} / {spap.final_speed:.2f} (recourse)" in text
    # lists only what is missing
    assert "Fig. 2, recourse Q (ours) at full scale: not published yet" not in text
    assert (
        "Fig. 2, recourse Q (ours), Table II, recourse Q (ours), Table I, S's speed uncertain (ours)"
        in text
    )
    # a variant has no README section
    assert readme.read_text().count("published:table1_recourse") == 0


def test_an_uncertain_speed_table1_is_published_in_its_readme_section(
    table1_run: Path, tmp_path: Path
) -> None:
    run = tmp_path / "uncertain"
    _ok(
        "pipelines.table1",
        SMOKE,
        "episodes=3",
        "planners=[mpc,spap]",
        "scenario=uncertain_speed",
        f"hydra.run.dir={run}",
    )
    readme = tmp_path / "README.md"
    readme.write_text(
        "<!-- published:table1_uncertain_speed:start -->\n<!-- published:table1_uncertain_speed:end -->\n"
    )
    published, report = tmp_path / "published", tmp_path / "reproduction.md"
    wrong = run_cli(
        "pipelines.publish",
        f"table1_uncertain_speed={table1_run}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={published}",
        f"report={report}",
    )
    assert_one_line_error(wrong, "table1_uncertain_speed=", "scenario=uncertain_speed")
    _ok(
        "pipelines.publish",
        f"table1_uncertain_speed={run}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={published}",
        f"report={report}",
    )
    section = readme.read_text()
    assert (
        "overrides: `SMOKE".replace("SMOKE", SMOKE) in section
        and "scenario=uncertain_speed" in section
    )
    assert (
        "ego ends ahead of S" in section
        and (published / "table1_uncertain_speed" / "by_route.csv").is_file()
    )
    assert "## Table I, S's speed uncertain (ours)" in report.read_text()


def test_reproduce_makes_a_published_run_with_its_reading_and_publishes_it(tmp_path: Path) -> None:
    """pipelines.reproduce (make reproduce-all): each run is its pipeline with the overrides the registry
    gives it, and the publish that follows accepts it as that variant (its manifest holds them)."""
    readme = tmp_path / "README.md"
    readme.write_text("intro\n")
    folder, published = tmp_path / "runs", tmp_path / "published"
    extra = (
        f"{SMOKE} episodes=3 n_samples_values=[5,10] timing_episodes=2 timing_rounds=2 "
        "sampling_check_episodes=2 sampling_check_reference=100 tracking=none progress=false"
    )
    result = run_process(
        "pipelines.reproduce",
        "runs=table2_uncertain_speed_1s",
        f"extra={extra}",
        f"folder={folder}",
        f"readme={readme}",
        f"docs={tmp_path / 'docs'}",
        f"published={published}",
        f"report={tmp_path / 'report.md'}",
    )
    assert result.returncode == 0, result.stderr[-3000:]
    manifest = json.loads((folder / "table2_uncertain_speed_1s" / "manifest.json").read_text())
    assert manifest["pipeline"] == "table2"
    assert {"scenario=uncertain_speed", "++planner.reward_horizon_s=1"} <= set(
        manifest["overrides"]
    )
    assert (published / "table2_uncertain_speed_1s" / "table2.csv").is_file()
    assert (
        "Table II, S's speed uncertain, reward horizon 1 s (ours)"
        in (tmp_path / "report.md").read_text()
    )


def test_reproduce_names_an_unknown_run_in_one_line(tmp_path: Path) -> None:
    result = run_cli("pipelines.reproduce", "runs=table1,table9", f"folder={tmp_path / 'runs'}")
    assert_one_line_error(
        result, "runs=['table1', 'table9']", "expected names from table1, figure_p1"
    )
    assert not (tmp_path / "runs").exists()
