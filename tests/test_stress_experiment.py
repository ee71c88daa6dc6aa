"""``python -m pipelines.stress`` end to end in SUMO at smoke scale: its rows, tables, figure and claims, resume,
the replay of a perturbed episode, and its bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import SMOKE, assert_no_results, assert_one_line_error, run_cli

pytestmark = pytest.mark.sumo

ARGS = (
    SMOKE,
    "episodes=6",
    "planners=[idm1,spap,mpc]",
    "selected_perturbations=[actuation_delay,position_noise_bounded]",
    "margin.planners=[spap]",
    "margin.margins_m=[2.0]",
)


@pytest.fixture(scope="module")
def stress_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("stress") / "run"
    result = run_cli("pipelines.stress", *ARGS, f"hydra.run.dir={out}")
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def test_a_stress_run_has_every_size_of_every_perturbation_for_every_planner(
    stress_run: Path,
) -> None:
    table = pd.read_csv(stress_run / "stress.csv")
    bare = table[table["margin_m"] == 0]
    for name, sizes in (
        ("actuation_delay", [0, 1, 2, 3, 5]),
        ("position_noise_bounded", [0, 0.5, 1, 2, 4]),
    ):
        mine = bare[bare["perturbation"] == name]
        assert sorted(set(mine["size"])) == sizes
        assert set(mine["planner"]) == {"IDM1", "SPAP", "MPC"}
        assert (mine["episodes"] == 6).all()
    # size 0 is the one unperturbed run, the same numbers under every perturbation
    zero = bare[bare["size"] == 0].set_index(["perturbation", "planner"])
    columns = ["safety_rate", "average_speed", "smallest_gap_m"]
    pd.testing.assert_frame_equal(
        zero.loc["actuation_delay", columns], zero.loc["position_noise_bounded", columns]
    )
    # the margin rows: SPAP at each perturbation's largest size and unperturbed
    margins = table[table["margin_m"] == 2.0]
    assert set(zip(margins["perturbation"], margins["size"])) == {
        ("none", 0.0),
        ("actuation_delay", 5.0),
        ("position_noise_bounded", 4.0),
    }
    assert set(margins["planner"]) == {"SPAP"}
    costs = pd.read_csv(stress_run / "stress_margin.csv")
    assert len(costs) == 3 and (costs["episodes"] == 6).all()
    assert (stress_run / "stress.png").stat().st_size > 10_000


def test_every_row_runs_the_same_episodes(stress_run: Path) -> None:
    episodes = pd.read_parquet(stress_run / "episodes.parquet")
    by_row = episodes.groupby(["perturbation", "size", "planner", "margin_m"])["episode"]
    assert all(sorted(ids) == list(range(6)) for _, ids in by_row)
    # the draws are the episodes' own: route and S's start are the same in every row
    first = episodes.groupby("episode")[["route", "s_gap0_m", "q_a"]].nunique()
    assert (first == 1).all().all()


def test_the_claims_name_the_theorem_each_perturbation_and_the_margins(stress_run: Path) -> None:
    claims = json.loads((stress_run / "claims.json").read_text())
    texts = [c["text"] for c in claims]
    assert texts[0].startswith("SPAP, MPC 100% safe without perturbation") and claims[0]["holds"]
    assert sum("stay 100% safe at every size" in t for t in texts) == 2
    assert sum(t.startswith("a margin on the safety threshold") for t in texts) == 2
    assert "claims hold" in (stress_run / "claims.md").read_text()


def test_a_resumed_stress_run_reuses_its_finished_rows(stress_run: Path) -> None:
    before = (stress_run / "stress.csv").read_text()
    result = run_cli("pipelines.stress", *ARGS, "resume=true", f"hydra.run.dir={stress_run}")
    assert result.returncode == 0, result.stderr[-2000:]
    log = (stress_run / "stress.log").read_text()
    assert (
        log.count("finished earlier, reused") == 30
    )  # 3 unperturbed + 2 x 4 sizes x 3 + 3 margin rows
    after = pd.read_csv(stress_run / "stress.csv")
    timing = [c for c in after.columns if "time" in c]
    pd.testing.assert_frame_equal(
        pd.read_csv(pd.io.common.StringIO(before)).drop(columns=timing), after.drop(columns=timing)
    )


def test_a_perturbed_episode_replays_identically(stress_run: Path, tmp_path: Path) -> None:
    """The row's saved config holds its stress keys: the replay re-simulates the delayed episode as it ran."""
    row = stress_run / "rows" / "actuation_delay" / "2" / "spap"
    assert (
        json.loads((row / "manifest.json").read_text())["config"]["stress"]["actuation_delay_steps"]
        == 2
    )
    result = run_cli(
        "pipelines.replay", f"run={row}", "episode=3", f"hydra.run.dir={tmp_path / 'replay'}"
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "identical to the run's row" in result.stdout + result.stderr


@pytest.mark.parametrize(
    "args, names, allowed",
    [
        (
            ["perturbations.actuation_delay.sizes=[0,2,1]"],
            "perturbations.actuation_delay.sizes",
            "ascending",
        ),
        (
            ["perturbations.actuation_delay.sizes=[1,2]"],
            "perturbations.actuation_delay.sizes",
            "starting at 0",
        ),
        (
            ["perturbations.actuation_delay.key=warp"],
            "perturbations.actuation_delay.key",
            "a stress key",
        ),
        (["selected_perturbations=[nonsense]"], "selected_perturbations", "names from"),
        (["margin.planners=[idm1]"], "margin.planners", "safety_threshold_m"),
        (["margin.margins_m=[2,1]"], "margin.margins_m", "ascending"),
        (["stress.actuation_delay_steps=-1"], "stress.actuation_delay_steps=-1", ">= 0"),
        (["stress.s_position_noise_m=-0.5"], "stress.s_position_noise_m=-0.5", ">= 0"),
    ],
)
def test_bad_stress_input_is_one_clear_line(
    args: list[str], names: str, allowed: str, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    result = run_cli(
        "pipelines.stress", SMOKE, "planners=[idm1,spap]", *args, f"hydra.run.dir={out}"
    )
    assert_one_line_error(result, names, allowed)
    assert_no_results(out)


def test_a_stressed_recording_shows_what_the_planner_saw_and_asked_for(tmp_path: Path) -> None:
    """Episode 2 of SPAP with S's position seen through 1 m of noise and a one-step actuation delay: the
    recording holds S as seen beside S, what SPAP asked for beside what was applied a step later, and names
    the perturbations at step 0."""
    from spap.sim.dynamics import bounded_accel
    from spap.sweep.pipeline import run as run_sweep
    from tests.conftest import compose_config
    from tests.test_recording import _series, _texts

    keys = ["stress.s_position_noise_m=1.0", "stress.actuation_delay_steps=1"]
    cfg = compose_config("sweep", [SMOKE, "planner=spap", "episodes=3", "record=[2]", *keys])
    run_sweep(cfg, tmp_path)
    path = tmp_path / "recordings" / "spap_ep2.rrd"
    series = _series(path)
    assert {"/road/s_seen", "/gap/seen", "/accel/ego_planned"} <= set(series)
    seen, actual = series["/gap/seen"], series["/gap/actual"]
    assert 0 < max(abs(seen[k] - actual[k]) for k in seen) <= 1.0
    planned, applied = series["/accel/ego_planned"], series["/accel/ego"]
    assert applied[0] == 0.0
    speed = series["/speed/ego"]
    for k in range(1, 120):  # the last step's plan, within the speed bounds [0, v_max] of this step
        assert applied[k] == pytest.approx(bounded_accel(speed[k], planned[k - 1], 0.1, 30.0)), k
    assert sum(planned[k] != applied[k] for k in range(120)) > 10
    assert any(
        "actuation_delay_steps=1" in t and "s_position_noise_m=1.0" in t
        for t in _texts(path, "/events")
    )


def test_two_stress_runs_compare_row_by_row(stress_run: Path, tmp_path: Path) -> None:
    import shutil

    copy = tmp_path / "again"
    shutil.copytree(stress_run, copy)
    result = run_cli("pipelines.runs", "compare", str(stress_run), str(copy))
    assert result.returncode == 0, result.stderr[-2000:]
    assert "actuation_delay" in result.stdout and "paired_episodes" in result.stdout


def test_the_reports_reading_says_where_each_planner_first_broke(tmp_path: Path) -> None:
    """docs/reproduction.md's stress reading, on a built run: 100 % up to the size before the first unsafe
    one, the follower's rate there, the smallest margin that restored 100 %, and the tally."""
    from spap.tools.stress_reading import stress_reading

    rows = []
    for planner, unsafe in (("SPAP", [0, 0, 3]), ("MPC", [0, 0, 0]), ("IDM3", [0, 0, 0])):
        for size, bad in zip([0.0, 1.0, 2.0], unsafe):
            rows.append(
                {
                    "perturbation": "none" if size == 0 else "actuation_delay",
                    "size": size,
                    "unit": "steps",
                    "planner": planner,
                    "margin_m": 0.0,
                    "episodes": 100,
                    "safety_rate": 1 - bad / 100,
                    "safety_rate_ci_low": 0.9,
                    "safety_rate_ci_high": 1.0,
                    "unsafe_episodes": bad,
                    "smallest_gap_m": {"SPAP": 10.0, "MPC": 10.05, "IDM3": 24.7}[planner],
                }
            )
    pd.DataFrame(rows).to_csv(tmp_path / "stress.csv", index=False)
    margin = {"perturbation": "actuation_delay", "size": 2.0, "planner": "SPAP", "episodes": 100}
    pd.DataFrame(
        [
            {**margin, "margin_m": 1.0, "safety_rate": 0.99, "safety_rate_without": 0.97},
            {**margin, "margin_m": 2.0, "safety_rate": 1.0, "safety_rate_without": 0.97},
        ]
    ).assign(
        average_speed_diff=[-0.1, -0.2],
        average_speed_diff_ci_low=[-0.15, -0.25],
        average_speed_diff_ci_high=[-0.05, -0.15],
    ).to_csv(tmp_path / "stress_margin.csv", index=False)
    text = "\n".join(stress_reading(tmp_path))
    assert (
        "| SPAP | 1 steps | 2 steps: 97.00 % [90.00, 100.00] | 100.00 % | 2 m, -0.20 [-0.25, -0.15] m/s |"
        in text
    )
    assert "| MPC | 2 steps | never, at every size measured | - | - |" in text
    assert "SPAP lost its 100 % first under 1, MPC under 0" in text
    assert (
        "smallest gap to S in the ego's lane over all episodes was SPAP 10.000 m, MPC 10.050 m"
        in text
    )
    assert (
        "- actuation_delay: SPAP broke first, at 2 steps; MPC held at every size measured." in text
    )
