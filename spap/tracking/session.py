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
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from spap.config.schema import TrackingKind
from spap.config.typed import plain
from spap.errors import UserError
from spap.sweep.manifest import plain_config, utc_now
from spap.tracking.warm import absolute_uri, mlflow_installed, start_warm_agent, take_agent

log = logging.getLogger(__name__)

PARENT_ENV = "SPAP_TRACKING_PARENT"  # {"uri", "run_id"} of a multirun's parent run, for its jobs
START_TIMEOUT_S = 120.0  # [s] how long a multirun waits for its parent run to exist
INSTALL_HINT = (
    "tracking: mlflow is not installed, so this run is not tracked (pip install 'spap[tracking]', or "
    "tracking=none to silence this)"
)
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
    settings = plain(node)
    settings["uri"] = absolute_uri(str(settings["uri"]))
    return settings


class Session:
    """One agent process logging one run."""

    def __init__(
        self,
        settings: dict[str, Any],
        pipeline: str,
        config: dict[str, Any],
        run_dir: Path,
        overrides: list[str],
        parent_id: str | None = None,
        continue_run: bool = True,
        experiment: str | None = None,
    ) -> None:
        """``experiment``: the MLflow experiment when tracking.experiment is null (default: ``pipeline``)."""
        self.uri, self.run_dir = settings["uri"], Path(run_dir)
        self.timeout_s = float(settings.get("finish_timeout_s", 300.0))
        agent = take_agent()
        self.process, self.errors = agent.process, agent.errors
        start = {
            "uri": self.uri,
            "experiment": settings.get("experiment") or experiment or pipeline,
            "run_dir": str(self.run_dir),
            "pipeline": pipeline,
            "started_utc": utc_now(),  # the command's clock: the agent may read this line seconds later
            "config": config,
            "overrides": overrides,
            "parent_id": parent_id,
            "continue_run": continue_run,
            "limits": {
                k: settings[k]
                for k in ("recordings_copied_max", "file_copied_max_mb")
                if k in settings
            },
        }
        self._send(start)
        self.run_id: str | None = None

    def _send(self, message: dict[str, Any]) -> bool:
        if self.process.stdin is None:
            return False
        try:
            self.process.stdin.write(json.dumps(message, default=str) + "\n")
            self.process.stdin.flush()
            return True
        except (BrokenPipeError, OSError, ValueError):
            return False

    def wait_started(self, timeout_s: float = START_TIMEOUT_S) -> str | None:
        """The run's id once the agent has created it (None if it failed or took longer than ``timeout_s``)."""
        stdout = self.process.stdout
        if stdout is None:
            return None
        ready, _, _ = select.select([stdout], [], [], timeout_s)
        line = stdout.readline() if ready else ""
        self.run_id = json.loads(line)["run_id"] if line.strip() else None
        return self.run_id

    def finish(self, status: str) -> bool:
        """Tell the agent how the run ended and wait for its logging; warn (never raise) if it failed."""
        self._send({"status": status})
        try:
            if self.process.stdin is not None:
                self.process.stdin.close()
        except OSError:
            pass
        try:
            code = self.process.wait(timeout=self.timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            return self._warn(
                f"the tracking store at {self.uri} did not answer within {self.timeout_s:g} s "
                "(tracking.finish_timeout_s)"
            )
        if code != 0:
            self.errors.seek(0)
            lines = [line.strip() for line in self.errors.read().splitlines() if line.strip()]
            return self._warn(
                lines[-1] if lines else f"the tracking process exited with code {code}"
            )
        return True

    def _warn(self, reason: str) -> bool:
        if not (self.run_dir / "manifest.json").is_file():
            log.warning("tracking: this run was not logged to %s: %s", self.uri, reason)
            return False
        log.warning(
            "tracking: this run was not (fully) logged to %s: %s. The results are complete in %s; "
            "log them later with\n  %s",
            self.uri,
            reason,
            self.run_dir,
            relog_command(self.run_dir, self.uri),
        )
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
    config = plain_config(cfg)
    parent_id = parent_run(settings["uri"])
    session = Session(
        settings,
        pipeline,
        config,
        run_dir,
        overrides,
        parent_id,
        continue_run=bool(cfg.get("resume", False)),
    )  # a resume continues the run; a rerun is new
    if parent_id is not None:
        start_warm_agent()  # a multirun: the next job's agent warms up during this job
    try:
        yield
    except BaseException as exc:
        session.finish(_status(exc))
        raise
    session.finish("FINISHED")
