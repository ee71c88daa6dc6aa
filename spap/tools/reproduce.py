"""Every published run made again and published, from the table of spap.config.experiments.

Each run is its pipeline's command with the run's overrides (``PublishedRun.overrides``), in its own
folder ``outputs/reproduce/NAME`` (``resume=true`` finishes an interrupted one, keeping finished rows);
then one ``pipelines.publish`` of all of them, which regenerates the pages that show them, the README's
headline and docs/reproduction.md. Each command runs as a process of its own, as a user would type it.
Before the first, the plan: each run with an estimate, its published run's wall time scaled by this
machine's speed (30 IDM1 episodes in SUMO against the published bench's IDM1 episode).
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
from spap.tools.publish import published_manifests, wall_time_s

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


CALIBRATION_EPISODES = (
    30  # ours: IDM1 episodes timed on this machine to scale the published wall times
)


def machine_factor(published_dir: Path) -> float | None:
    """This machine's IDM1 episode time (SUMO, one process) over the published bench's: the published wall
    times times this are the estimate here. None without a published bench (or if timing fails)."""
    bench = published_dir / BENCH / "bench.json"
    if not bench.is_file():
        return None
    try:
        published_s = json.loads(bench.read_text())["planners"]["IDM1"]["episode_s_median"]
        from spap.config.compose import compose_config
        from spap.config.typed import to_schema
        from spap.episode.timing import time_interleaved

        config = to_schema(compose_config("sweep", ["planner=idm1", "tracking=none"]))
        local = time_interleaved({"IDM1": config}, CALIBRATION_EPISODES, 1)["IDM1"]
        return float(local["episode_s_median"]) / float(published_s)
    except Exception as exc:  # an estimate only: the runs themselves say what is wrong
        log.warning("could not time this machine (%s): the estimates are the published times", exc)
        return None


def plan(
    names: Sequence[str],
    published_dir: Path,
    factor: float | None = None,
    extra: Sequence[str] = (),
) -> list[str]:
    """What will run, each with its estimate (its published run's wall time, times ``factor``: this machine
    against the published bench's), and the total; the estimates are of the published scale, which
    overrides in ``extra`` may change."""
    scale = 1.0 if factor is None else factor
    manifests = published_manifests(published_dir)
    lines, total_s, machines = [], 0.0, set()
    for index, name in enumerate(names, start=1):
        if name in manifests:
            manifest = manifests[name]
            spent_s = wall_time_s(manifest) * scale
            total_s += spent_s
            machines.add(f"{manifest.get('cpu', '?')}, {manifest.get('cpu_count', '?')} cores")
            estimate = f"about {spent_s / 60:.0f} min"
        else:
            estimate = "no published run to estimate from"
        lines.append(f"  [{index}/{len(names)}] {name} ({PUBLISHED[name].title}): {estimate}")
    if not machines:
        return [
            f"reproduce: {len(names)} runs, no estimate (no published run in {published_dir}):",
            *lines,
        ]
    basis = f"the published runs' wall times on {'; '.join(sorted(machines))}" + (
        "" if factor is None else f", times {factor:.2f} for this machine (its IDM1 episode time)"
    )
    if extra:
        basis += f"; at the published scale, which {' '.join(extra)} may change"
    return [f"reproduce: {len(names)} runs, about {total_s / 3600:.1f} h in all ({basis}):", *lines]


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
    for line in plan(names, published_dir, machine_factor(published_dir), extra):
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
