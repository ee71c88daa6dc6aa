"""Provenance of a run: config, overrides, code version, packages, machine, wall time."""

from __future__ import annotations

import datetime as _dt
import platform
import subprocess
import time
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from spap.config.typed import plain

PACKAGES = (
    "spap",
    "numpy",
    "pandas",
    "pyarrow",
    "hydra-core",
    "omegaconf",
    "libsumo",
    "eclipse-sumo",
    "joblib",
    "scipy",
    "osqp",
    "daqp",
    "rerun-sdk",
)
REPO_ROOT = Path(__file__).resolve().parent.parent


def git_state(root: Path = REPO_ROOT) -> dict[str, Any]:
    """{'commit': sha or None, 'dirty': bool or None} of the checkout holding the code."""

    def _git(*args: str) -> str | None:
        try:
            out = subprocess.run(
                ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10
            )
        except (OSError, subprocess.TimeoutExpired):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def cpu_model() -> str:
    """The CPU's model name (Linux), else platform.processor()."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def package_versions() -> dict[str, str]:
    """Installed versions of the packages a result depends on."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


def plain_config(cfg: Any) -> dict[str, Any]:
    """A config as plain containers, interpolations resolved where they can be (a replay's planner node names
    ``${scenario...}`` keys its config does not have: those stay as written)."""
    from omegaconf.errors import InterpolationResolutionError

    try:
        return plain(cfg)
    except InterpolationResolutionError:
        return plain(cfg, resolve=False)


def utc_now() -> str:
    """Current UTC time, ISO 8601."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


@dataclass(frozen=True)
class RunStart:
    """When a run started and the code it started with (read then: the checkout may change during a long run)."""

    utc: str
    clock_s: float
    git: dict[str, Any]


def run_start() -> RunStart:
    """Call at the start of a run; pass the result to ``build_manifest`` at its end."""
    return RunStart(utc_now(), time.perf_counter(), git_state())


def build_manifest(
    pipeline: str, config: dict[str, Any], overrides: list[str], start: RunStart, **extra: Any
) -> dict[str, Any]:
    """The manifest.json content of a finished run."""
    import os

    return {
        "pipeline": pipeline,
        "config": config,
        "overrides": overrides,
        "git": start.git,
        "versions": package_versions(),
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "host": platform.node(),
        "started_utc": start.utc,
        "finished_utc": utc_now(),
        "wall_time_s": round(time.perf_counter() - start.clock_s, 3),
        **extra,
    }
