"""Track a live pipeline run: ``with tracked(pipeline, cfg, run_dir, overrides): job()``.

The logging runs in a side process (spap.tracking.agent) so that it costs the run next to nothing
and can never take it down: whatever the store does (locked, unreachable, full), the results are
written as without tracking, and a warning says what was not tracked and how to log it afterwards
(``python -m pipelines.track run=DIR``).
"""

from __future__ import annotations

import json
import logging
import os
import select
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Iterator

from omegaconf import DictConfig, OmegaConf

from spap.config.schema import TrackingKind
from spap.errors import UserError
from spap.tracking.store import absolute_uri, mlflow_installed

log = logging.getLogger(__name__)

DEFAULT_URI = "sqlite:///outputs/mlflow.db"  # conf/tracking/mlflow.yaml's default
PARENT_ENV = "SPAP_TRACKING_PARENT"  # {"uri", "run_id"} of a multirun's parent run, for its jobs
START_TIMEOUT_S = 120.0  # [s] how long a multirun waits for its parent run to exist
INSTALL_HINT = ("tracking: mlflow is not installed, so this run is not tracked (pip install 'spap[tracking]', or "
                "tracking=none to silence this)")
HTTP_DEFAULTS = {  # ours: MLflow's own retry an unreachable server for minutes; a sweep's tracking gives up sooner
    "MLFLOW_HTTP_REQUEST_MAX_RETRIES": "3", "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": "1",
    "MLFLOW_HTTP_REQUEST_TIMEOUT": "30"}
_hinted = False


def relog_command(run_dir: Path, uri: str) -> str:
    """The command that logs a finished run directory into the store afterwards."""
    return f"python -m pipelines.track run={run_dir} tracking.uri={uri}"


def tracking_settings(cfg: DictConfig) -> dict[str, Any] | None:
    """The run's tracking node as a plain dict, or None when it logs nowhere (or MLflow is missing)."""
    global _hinted
    node = cfg.get("tracking") if isinstance(cfg, DictConfig) else None
    if node is None or node.get("name") != TrackingKind.mlflow:
        return None
    if not mlflow_installed():
        if not _hinted:
            log.warning(INSTALL_HINT)
            _hinted = True
        return None
    settings = OmegaConf.to_container(node, resolve=True)
    settings["uri"] = absolute_uri(str(settings["uri"]))
    return settings


@dataclass
class Agent:
    """A running spap.tracking.agent process and the file its problems go to."""

    process: subprocess.Popen
    errors: IO[str]


_warm: Agent | None = None  # an agent started ahead of need, importing MLflow while the command starts


def likely_uri(argv: list[str]) -> str:
    """The store a command line will log to, before its config is composed: tracking.uri=, else the default."""
    given = [a.split("=", 1)[1] for a in argv if a.lstrip("+").startswith("tracking.uri=")]
    return absolute_uri(given[-1] if given else os.environ.get("MLFLOW_TRACKING_URI") or DEFAULT_URI)


def spawn_agent(uri: str | None = None) -> Agent:
    """A new agent process, warming up (with the store at ``uri`` opened) until it is given a run."""
    errors = tempfile.TemporaryFile(mode="w+")
    env = {**HTTP_DEFAULTS, **os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [
        str(Path(__file__).resolve().parents[2]), os.environ.get("PYTHONPATH")]))}
    process = subprocess.Popen([sys.executable, "-m", "spap.tracking.agent", *([uri] if uri else [])],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=errors, text=True, env=env,
                               start_new_session=True)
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
        _warm.process.stdin.close()
        _warm = None


def _take_agent() -> Agent:
    global _warm
    agent, _warm = _warm, None
    return agent if agent is not None and agent.process.poll() is None else spawn_agent()


class Session:
    """One agent process logging one run."""

    def __init__(self, settings: dict[str, Any], pipeline: str, config: dict[str, Any], run_dir: Path,
                 overrides: list[str], parent_id: str | None = None, continue_run: bool = True,
                 experiment: str | None = None) -> None:
        """``experiment``: the MLflow experiment when tracking.experiment is null (default: ``pipeline``)."""
        self.uri, self.run_dir = settings["uri"], Path(run_dir)
        self.timeout_s = float(settings.get("finish_timeout_s", 300.0))
        agent = _take_agent()
        self.process, self.errors = agent.process, agent.errors
        start = {"uri": self.uri, "experiment": settings.get("experiment") or experiment or pipeline,
                 "run_dir": str(self.run_dir),
                 "pipeline": pipeline, "config": config, "overrides": overrides, "parent_id": parent_id,
                 "continue_run": continue_run,
                 "limits": {k: settings[k] for k in ("recordings_copied_max", "file_copied_max_mb") if k in settings}}
        self._send(start)
        self.run_id: str | None = None

    def _send(self, message: dict[str, Any]) -> bool:
        try:
            self.process.stdin.write(json.dumps(message, default=str) + "\n")
            self.process.stdin.flush()
            return True
        except (BrokenPipeError, OSError, ValueError):
            return False

    def wait_started(self, timeout_s: float = START_TIMEOUT_S) -> str | None:
        """The run's id once the agent has created it (None if it failed or took longer than ``timeout_s``)."""
        ready, _, _ = select.select([self.process.stdout], [], [], timeout_s)
        line = self.process.stdout.readline() if ready else ""
        self.run_id = json.loads(line)["run_id"] if line.strip() else None
        return self.run_id

    def finish(self, status: str) -> bool:
        """Tell the agent how the run ended and wait for its logging; warn (never raise) if it failed."""
        self._send({"status": status})
        try:
            self.process.stdin.close()
        except OSError:
            pass
        try:
            code = self.process.wait(timeout=self.timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            return self._warn(f"the tracking store at {self.uri} did not answer within {self.timeout_s:g} s "
                              "(tracking.finish_timeout_s)")
        if code != 0:
            self.errors.seek(0)
            lines = [line.strip() for line in self.errors.read().splitlines() if line.strip()]
            return self._warn(lines[-1] if lines else f"the tracking process exited with code {code}")
        return True

    def _warn(self, reason: str) -> bool:
        if not (self.run_dir / "manifest.json").is_file():
            log.warning("tracking: this run was not logged to %s: %s", self.uri, reason)
            return False
        log.warning("tracking: this run was not (fully) logged to %s: %s. The results are complete in %s; "
                    "log them later with\n  %s", self.uri, reason, self.run_dir, relog_command(self.run_dir, self.uri))
        return False


def _status(exc: BaseException | None) -> str:
    if exc is None:
        return "FINISHED"
    if isinstance(exc, UserError):
        return "REFUSED"
    if isinstance(exc, KeyboardInterrupt):
        return "KILLED"
    if isinstance(exc, SystemExit):
        return "FINISHED" if exc.code in (0, None) else "FAILED"
    return "FAILED"


def parent_run(uri: str) -> str | None:
    """The multirun parent's run id for a job logging to ``uri`` (None outside a tracked multirun)."""
    try:
        parent = json.loads(os.environ.get(PARENT_ENV, "{}"))
    except ValueError:
        return None
    return parent.get("run_id") if parent.get("uri") == uri else None


@contextmanager
def tracked(pipeline: str, cfg: DictConfig, run_dir: Path, overrides: list[str]) -> Iterator[None]:
    """Log the run of ``pipeline`` in ``run_dir`` as it happens (nothing when tracking is off)."""
    settings = tracking_settings(cfg)
    if settings is None:
        yield
        return
    config = OmegaConf.to_container(cfg, resolve=True)
    parent_id = parent_run(settings["uri"])
    session = Session(settings, pipeline, config, run_dir, overrides, parent_id,
                      continue_run=bool(cfg.get("resume", False)))  # a resume continues the run; a rerun is new
    if parent_id is not None:
        start_warm_agent()  # a multirun: the next job's agent warms up during this job
    try:
        yield
    except BaseException as exc:
        session.finish(_status(exc))
        raise
    session.finish("FINISHED")
