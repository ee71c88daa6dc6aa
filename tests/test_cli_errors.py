"""Bad input through the real command line: one clear line, exit 2, no traceback, no result file."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import run_cli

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
]


@pytest.mark.parametrize("args, names, allowed", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_is_one_clear_line(args: list[str], names: str, allowed: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_cli("pipelines.sweep", *args, f"hydra.run.dir={out}")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and names in lines[0] and allowed in lines[0]
    assert "Traceback" not in result.stderr + result.stdout
    assert not out.exists() or not any(out.glob("*.parquet")) and not (out / "summary.csv").exists()
