"""The tracking agent started ahead of need: the first thing a pipeline command does (standard library
only, and the plain table of spap.config.experiments).

``python -m pipelines.NAME`` spends its first 1-2 s importing spap, Hydra, NumPy and SUMO on one core;
an agent started before that imports MLflow (~3 s of CPU) on the other, so that the tracking costs the
run as little as it can. ``pipelines/__init__.py`` calls ``warm_start_for_command`` under ``-m``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from importlib.util import find_spec
from pathlib import Path
from typing import IO

from spap.config.defaults import DEFAULT_TRACKING_URI
from spap.config.experiments import TRACKED_PIPELINES

DEFAULT_URI = DEFAULT_TRACKING_URI
TRACKED_COMMANDS = {f"pipelines.{name}" for name in TRACKED_PIPELINES}
HTTP_DEFAULTS = {  # ours: MLflow's own retry an unreachable server for minutes; a run's tracking gives up sooner
    "MLFLOW_HTTP_REQUEST_MAX_RETRIES": "3",
    "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": "1",
    "MLFLOW_HTTP_REQUEST_TIMEOUT": "30",
}


def mlflow_installed() -> bool:
    """Whether the tracking extra (mlflow) is installed, without importing it."""
    return find_spec("mlflow") is not None


def absolute_uri(uri: str, cwd: Path | None = None) -> str:
    """``uri`` with a relative SQLite path made absolute (from ``cwd``, default the working folder)."""
    prefix = "sqlite:///"
    if uri.startswith(prefix) and not uri.startswith(prefix + "/"):
        return prefix + str(((cwd or Path.cwd()) / uri[len(prefix) :]).resolve())
    return uri


def default_uri() -> str:
    """The store a command uses when not told: MLFLOW_TRACKING_URI, else outputs/mlflow.db (absolute)."""
    return absolute_uri(os.environ.get("MLFLOW_TRACKING_URI") or DEFAULT_URI)


def likely_uri(argv: list[str]) -> str:
    """The store a command line will log to, before its config is composed: tracking.uri=, else the default."""
    given = [a.split("=", 1)[1] for a in argv if a.lstrip("+").startswith("tracking.uri=")]
    return absolute_uri(given[-1]) if given else default_uri()


@dataclass
class Agent:
    """A running spap.tracking.agent process and the file its problems go to."""

    process: subprocess.Popen
    errors: IO[str]


_warm: Agent | None = None  # the agent started ahead of need, warming up


def spawn_agent(uri: str | None = None) -> Agent:
    """A new agent process, warming up (with the store at ``uri`` opened) until it is given a run."""
    errors = tempfile.TemporaryFile(mode="w+")
    env = {
        **HTTP_DEFAULTS,
        **os.environ,
        "PYTHONPATH": os.pathsep.join(
            filter(None, [str(Path(__file__).resolve().parents[2]), os.environ.get("PYTHONPATH")])
        ),
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "spap.tracking.agent", *([uri] if uri else [])],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=errors,
        text=True,
        env=env,
        start_new_session=True,
    )
    return Agent(process, errors)


def start_warm_agent(argv: list[str] | None = None) -> None:
    """Start an agent now, ahead of the run, unless the command line turns tracking off or MLflow is missing."""
    global _warm
    if _warm is None and "tracking=none" not in (argv or []) and mlflow_installed():
        _warm = spawn_agent(likely_uri(argv or []))


def stop_warm_agent() -> None:
    """Let an agent that was started ahead but not needed end (a multirun's last job has run)."""
    global _warm
    if _warm is not None:
        if _warm.process.stdin is not None:
            _warm.process.stdin.close()
        _warm = None


def take_agent() -> Agent:
    """The warm agent if there is one (a new one if not), for a run to log through."""
    global _warm
    agent, _warm = _warm, None
    return agent if agent is not None and agent.process.poll() is None else spawn_agent()


def warm_start_for_command(orig_argv: list[str]) -> None:
    """``python -m pipelines.NAME ARGS``: start the agent if NAME is a tracked pipeline."""
    if "-m" in orig_argv:
        at = orig_argv.index("-m")
        if orig_argv[at + 1 : at + 2] and orig_argv[at + 1] in TRACKED_COMMANDS:
            start_warm_agent(orig_argv[at + 2 :])
