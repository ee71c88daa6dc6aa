"""Fixtures that compose the real config tree under conf/, and run the pipelines as a user would.

``run_cli`` runs a pipeline's ``main`` in this process (the same code path as the command line: the
precheck, Hydra, the job, one-line errors and exit codes; only the interpreter start is saved), so the
loky workers and their SUMO stay warm between tests. ``run_process`` starts a real ``python -m`` for
what needs a process of its own (signals, environment variables read by workers, a clean start).
"""

from __future__ import annotations

import contextlib
import copy
import functools
import importlib
import io
import os
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hypothesis import HealthCheck, settings
from omegaconf import DictConfig

from spap.config.paths import CONF_DIR
from spap.config.store import register_configs
from spap.config.typed import to_schema

ROOT = Path(__file__).resolve().parent.parent
SMOKE = "debug=smoke"  # conf/debug/smoke.yaml: the size tests and users share for a quick run
register_configs()
# No wall-time limit on an example or on drawing it: speed is measured by the bench, never asserted in a test;
# on a shared machine a first call that loads compiled code from numba's cache takes far longer than the rest.
settings.register_profile("spap", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("spap")


def compose_config(name: str = "sweep", overrides: list[str] | None = None) -> DictConfig:
    """The config ``name`` composed from conf/ with ``overrides`` (a fresh copy: tests may change it)."""
    return copy.deepcopy(_composed(name, tuple(overrides or [])))


@functools.cache
def _composed(name: str, overrides: tuple[str, ...]) -> DictConfig:
    """Each composition once per session (one costs ~0.2 s; the suite asks for the same ones many times)."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(name, overrides=list(overrides))


def typed(name: str = "sweep", overrides: list[str] | None = None):  # type: ignore[no-untyped-def]
    """The schema object of a composed config."""
    return to_schema(compose_config(name, overrides))


@dataclass(frozen=True)
class CliResult:
    """What a command left: its exit code and what it wrote (as subprocess.CompletedProcess names them)."""

    returncode: int
    stdout: str
    stderr: str


HYDRA_PIPELINES = {
    f"pipelines.{name}"
    for name in ("sweep", "table1", "figure_p1", "table2", "mechanism", "bench", "replay")
}
# no test run ever logs into outputs/
TRACKING_STORE = Path(tempfile.mkdtemp(prefix="spap-tests-mlflow-"))
os.environ["MLFLOW_TRACKING_URI"] = f"sqlite:///{TRACKING_STORE}/mlflow.db"


def untracked(module: str, args: tuple[str, ...]) -> tuple[str, ...]:
    """``args`` with tracking=none for a Hydra pipeline, unless the test sets tracking itself (the tracking tests
    do; everywhere else MLflow's ~3 s start would only slow the suite down)."""
    if module in HYDRA_PIPELINES and not any(a.lstrip("+").startswith("tracking") for a in args):
        return (*args, "tracking=none")
    return args


def run_cli(module: str, *args: str) -> CliResult:
    """``python -m module args`` run in this process: ``module.main()`` with ``sys.argv`` set (untracked unless
    the args set tracking)."""
    args = untracked(module, args)
    main = importlib.import_module(module).main
    out, err = io.StringIO(), io.StringIO()
    argv, code = sys.argv, 0
    sys.argv = [module, *args]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main()
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except Exception:  # what the interpreter would print before exiting with 1
                err.write(traceback.format_exc())
                code = 1
    finally:
        sys.argv = argv
    return CliResult(code, out.getvalue(), err.getvalue())


def run_process(
    module: str,
    *args: str,
    cwd: Path = ROOT,
    timeout: float = 600,
    env: dict[str, str] | None = None,
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m module args`` in a new process, as a user would (untracked unless the args set tracking)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", module, *untracked(module, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def wait_for_chunks(
    process: subprocess.Popen[bytes], run_dir: Path, count: int, timeout_s: float = 120
) -> None:
    """Until the sweep ``process`` has written ``count`` chunk files into ``run_dir`` (it must still be running)."""
    deadline = time.monotonic() + timeout_s
    while len(list((run_dir / "chunks").glob("episodes_*.parquet"))) < count:
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        assert time.monotonic() < deadline, (
            f"fewer than {count} chunks written within {timeout_s:g} s"
        )
        time.sleep(0.05)


def assert_one_line_error(
    result: CliResult | subprocess.CompletedProcess[str], *fragments: str, code: int = 2
) -> str:
    """The command failed with ``code`` and printed one line, ``error: ...``, holding every fragment."""
    assert result.returncode == code, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert "Traceback" not in result.stderr + result.stdout
    return lines[0]


def assert_no_results(run_dir: Path) -> None:
    """A failed command left no result file that could pass for a finished run."""
    assert not run_dir.exists() or (
        not any(run_dir.glob("*.csv")) and not any(run_dir.glob("*.parquet"))
    ), sorted(run_dir.iterdir())


@pytest.fixture
def scenario():  # type: ignore[no-untyped-def]
    """The default scenario schema."""
    return typed().scenario


@pytest.fixture
def aggressiveness():  # type: ignore[no-untyped-def]
    return typed().aggressiveness


@pytest.fixture
def sweep_cfg():  # type: ignore[no-untyped-def]
    """A composer of smoke-scale sweep configs: sweep_cfg('planner=idm3', ...)."""

    def _make(*overrides: str) -> DictConfig:
        return compose_config("sweep", [SMOKE, *overrides])

    return _make


TABLE1_SMOKE = [
    "episodes=40",
    "record=unsafe",
    "record_cap=2",
]  # after SMOKE: all seven planners, 40 episodes


@pytest.fixture(scope="session")
def table1_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One Table I run of every planner on the same 40 episodes, by the real command in its own process;
    shared by the tests of experiments, rendering, recordings and replay."""
    out = tmp_path_factory.mktemp("table1") / "run"
    result = run_process("pipelines.table1", SMOKE, *TABLE1_SMOKE, f"hydra.run.dir={out}")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    return out
