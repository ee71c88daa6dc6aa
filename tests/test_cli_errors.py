"""Bad input through the command line: one clear line, exit 2, no traceback, no result file (also in a multirun)."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from spap.cli import EXIT_BUG
from tests.conftest import ROOT, assert_no_results, assert_one_line_error, run_cli, run_process

CASES = [
    (["planner=foo"], "planner='foo'", "idm1, idm2, idm3"),
    (["prediction=psychic"], "prediction='psychic'", "oracle"),
    (["episodes=abc"], "episodes='abc'", "Integer"),
    (["episodes=0"], "episodes=0", "positive"),
    (["episodes=-5"], "episodes=-5", "positive"),
    (["n_jobs=0"], "n_jobs=0", "positive"),
    (["seed=-1"], "seed=-1", "non-negative"),
    (["scenario.route_probs=[0.5,0.2,0.2]"], "scenario.route_probs", "sum to 1"),
    (["scenario.route_probs=[0.5,0.5]"], "scenario.route_probs", "3 probabilities"),
    (["scenario.route_probs=[1.2,-0.2,0]"], "scenario.route_probs", "non-negative"),
    (["scenario.desired_speed=45"], "scenario.desired_speed", "speed_limit_mps"),
    (["scenario.nonsense=1"], "scenario.nonsense", "unknown key"),
    (["nonsense=1"], "nonsense", "unknown key"),
    (["episodes=="], "episodes==", "key=value"),
    (["planner=spap", "planner.n_samples=0"], "planner.n_samples=0", ">= 1"),
    (["planner=spap", "planner.accel_step_mps2=0.7"], "planner.accel_step_mps2", "divide"),
    (["planner=mpc", "planner.margin_m=-1"], "planner.margin_m=-1", "> 0"),
    (["record=sometimes"], "record='sometimes'", "unsafe, none, all"),
    (["episodes=10", "record=[3,99]"], "record=[3, 99]", "episode ids in [0, 9]"),
    (["stress.actuation_lag_s=-0.1"], "stress.actuation_lag_s=-0.1", ">= 0"),
    (["stress.braking_shortfall_mps2=7"], "stress.braking_shortfall_mps2=7", "some braking"),
    (["stress.lc_noise_excess_m=15"], "stress.lc_noise_excess_m", "before the ramp"),
    (["stress.observation_noise=laser"], "stress.observation_noise", "uniform"),
    (["on_failure=sometimes"], "on_failure='sometimes'", "stop, carry_on"),
    (["stress.actuation_delay_steps=1.5"], "stress.actuation_delay_steps", "Integer"),
    (["scenario=traffic", "scenario.vehicles=0"], "scenario.vehicles=0", "in 1..8"),
    (["scenario.vehicles=9"], "scenario.vehicles=9", "in 1..8"),
    (["scenario.vehicles=2.5"], "scenario.vehicles", "Integer"),
    (["scenario.traffic_gap0_m=[90,20]"], "scenario.traffic_gap0_m", "low <= high"),
    (["scenario.traffic_gap0_m=[2,90]"], "scenario.traffic_gap0_m", "vehicle_length_m"),
    (
        ["scenario=traffic", "planner=spap", "planner.reward_model=recourse"],
        "planner.reward_model='recourse'",
        "sampled with scenario.vehicles=3",
    ),
    (
        ["scenario=traffic", "planner=mpc", "planner.qp_solver=osqp"],
        "planner.qp_solver='osqp'",
        "daqp with scenario.vehicles=3",
    ),
    (
        ["scenario=uncertain_speed", "scenario.vehicles=2", "planner=spap"],
        "scenario.vehicles=2",
        "uncertain S speed",
    ),
    (
        ["scenario=traffic", "planner=idm1", "stress.actuation_delay_steps=1"],
        "stress.actuation_delay_steps=1",
        "off with scenario.vehicles=3",
    ),
    (
        ["planner=idm1", "scenario.vehicles=8", "episodes=5"],
        "scenario.traffic_gap0_m",
        "room for 8 vehicles",
    ),
]


@pytest.mark.parametrize("args, names, allowed", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_is_one_clear_line(
    args: list[str], names: str, allowed: str, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    assert_one_line_error(run_cli("pipelines.sweep", *args, f"hydra.run.dir={out}"), names, allowed)
    assert_no_results(out)


def test_bad_input_from_a_fresh_process_is_one_clear_line(tmp_path: Path) -> None:
    """The same, through a real ``python -m`` (the interpreter, imports and exit code of a user's shell)."""
    out = tmp_path / "run"
    assert_one_line_error(
        run_process("pipelines.sweep", "planner=foo", f"hydra.run.dir={out}"),
        "planner='foo'",
        "idm1",
    )
    assert_no_results(out)


@pytest.mark.parametrize(
    "args, names, allowed",
    [
        (["-m", "planner=idm1,foo", "episodes=2"], "planner='foo'", "idm1, idm2, idm3"),
        (["--multirun", "episodes=5,0"], "episodes=0", "positive"),
        (["-m", "planner=idm1", "episodes=2", "seed=1,-2"], "seed=-2", "non-negative"),
    ],
    ids=["group option", "value", "second key"],
)
def test_bad_input_in_a_multirun_is_one_clear_line_before_any_job(
    args: list[str], names: str, allowed: str, tmp_path: Path
) -> None:
    """Every job of ``-m`` is checked before the first runs: no job of a bad sweep leaves results."""
    out = tmp_path / "multi"
    line = assert_one_line_error(
        run_cli("pipelines.sweep", *args, f"hydra.sweep.dir={out}"), names, allowed
    )
    assert "schema" not in line  # the choices are the config files, not Hydra's stored schemas
    assert not out.exists()


@pytest.mark.sumo
def test_a_good_multirun_runs_every_job(tmp_path: Path) -> None:
    out = tmp_path / "multi"
    result = run_cli(
        "pipelines.sweep",
        "-m",
        "planner=idm1,idm3",
        "debug=smoke",
        "episodes=3",
        f"hydra.sweep.dir={out}",
    )
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["0", "1"]
    for job in ("0", "1"):
        assert (out / job / "episodes.parquet").is_file() and (out / job / "sweep.log").is_file()
    # a swept key the table has too is override.KEY
    summary = pd.read_csv(out / "multirun_summary.csv")
    assert list(summary["override.planner"]) == ["idm1", "idm3"] and list(summary["planner"]) == [
        "IDM1",
        "IDM3",
    ]


def test_a_bug_met_while_checking_the_command_line_is_reported_as_a_bug_not_as_bad_input(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    result = run_cli(
        "pipelines.sweep",
        "planner=idm1",
        "planner._target_=tests.faulty.BrokenCheckPlanner",
        f"hydra.run.dir={out}",
    )
    assert result.returncode == EXIT_BUG, result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "a bug in spap or in a plugin" in last
    assert "TypeError: injected bug in a config check" in last
    assert "Traceback (most recent call last)" in result.stderr and "__post_init__" in result.stderr
    assert not out.exists()


COMMANDS = sorted(p.stem for p in (ROOT / "pipelines").glob("*.py") if p.stem != "__init__")


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_a_help_that_lists_its_keys(command: str) -> None:
    """``--help`` (or ``help=true``) exits 0 and lists the command's keys, one line each with what it is."""
    for flag in ("--help", "help=true") if command == "sweep" else ("--help",):
        result = run_cli(f"pipelines.{command}", flag)
        assert result.returncode == 0, result.stderr[-2000:]
        assert "keys" in result.stdout and "Traceback" not in result.stderr
    lines = result.stdout.splitlines()
    keyed = [line for line in lines if re.match(r"^  [\w.]+=", line)]
    assert keyed
    described = [line for line in keyed if len(line.split(None, 1)) == 2]
    assert len(described) >= 0.6 * len(keyed), [line for line in keyed if line not in described]


def test_a_hydra_commands_help_follows_its_other_arguments() -> None:
    """``planner=mpc --help`` shows MPC's keys with their comments (units and reasons)."""
    text = run_cli("pipelines.sweep", "planner=mpc", "--help").stdout
    assert "planner.qp_solver=daqp" in text and "[s]" in text
    assert "aggressiveness_schema" not in text  # the schemas are not options
