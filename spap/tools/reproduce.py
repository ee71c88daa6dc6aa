"""Every published run made again and published, from the table of spap.config.experiments.

Each run is its pipeline's command with the run's overrides (``PublishedRun.overrides``), in its own
folder ``outputs/reproduce/NAME`` (``resume=true`` finishes an interrupted one, keeping finished rows);
then one ``pipelines.publish`` of all of them, which regenerates the pages that show them, the README's
headline and docs/reproduction.md. Each command runs as a process of its own, as a user would type it.
Before the first, the plan: each run with the wall time its published run took (and on what machine).
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from spap.config.experiments import BENCH, PUBLISHED
from spap.errors import RunFailed, UserError
from spap.tools.publish import wall_time_s

log = logging.getLogger(__name__)
REPRODUCE_DIR = Path("outputs/reproduce")  # ours: one folder per published run, git-ignored


def commands(
    names: Sequence[str], root: Path, resume: bool, extra: Sequence[str]
) -> list[list[str]]:
    """The command line of each run ``names`` (folders under ``root``)."""
    out = []
    for name in names:
        run = PUBLISHED[name]
        resumed = ["resume=true"] if resume and run.pipeline != BENCH else []
        out.append(
            [
                sys.executable,
                "-m",
                f"pipelines.{run.pipeline}",
                *run.overrides,
                *resumed,
                *extra,
                f"hydra.run.dir={root / name}",
            ]
        )
    return out


def plan(names: Sequence[str], published_dir: Path) -> list[str]:
    """What will run, each with its published run's wall time as the estimate, and the total."""
    lines, total_s, machines = [], 0.0, set()
    for index, name in enumerate(names, start=1):
        manifest_path = published_dir / name / "manifest.json"
        if manifest_path.is_file():
            manifest = json.loads(manifest_path.read_text())
            spent_s = wall_time_s(manifest)
            total_s += spent_s
            machines.add(f"{manifest.get('cpu', '?')}, {manifest.get('cpu_count', '?')} cores")
            estimate = f"about {spent_s / 60:.0f} min"
        else:
            estimate = "no published run to estimate from"
        lines.append(f"  [{index}/{len(names)}] {name} ({PUBLISHED[name].title}): {estimate}")
    where = "; ".join(sorted(machines)) or "no published run"
    return [
        f"reproduce: {len(names)} runs, about {total_s / 3600:.1f} h in all "
        f"(the published runs' wall times, on {where}):",
        *lines,
    ]


def reproduce(
    names: Sequence[str],
    root: Path = REPRODUCE_DIR,
    resume: bool = False,
    extra: Sequence[str] = (),
    publish_args: Sequence[str] = (),
    published_dir: Path = Path("outputs/published"),
) -> list[str]:
    """Run every one of ``names`` (all published runs by default), then publish them together."""
    unknown = [n for n in names if n not in PUBLISHED]
    if unknown:
        raise UserError(
            f"runs={list(names)!r} is not allowed: expected names from {', '.join(PUBLISHED)}"
        )
    for line in plan(names, published_dir):
        log.info("%s", line)
    for index, command in enumerate(commands(names, root, resume, extra), start=1):
        log.info("[%d/%d] %s", index, len(names), " ".join(command[2:]))
        if subprocess.run(command, check=False).returncode != 0:
            raise RunFailed(
                f"{names[index - 1]} did not finish ({' '.join(command[2:])}); finish it "
                "and the rest with the same command and resume=true"
            )
    publish = [
        sys.executable,
        "-m",
        "pipelines.publish",
        *(f"{n}={root / n}" for n in names),
        *publish_args,
    ]
    if subprocess.run(publish, check=False).returncode != 0:
        raise RunFailed(f"publishing failed ({' '.join(publish[2:])})")
    return list(names)
