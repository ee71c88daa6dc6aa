"""Publish finished runs: copy their tables into outputs/published/ and regenerate the README's results.

The README's results sections sit between ``<!-- published:NAME:start -->`` and
``<!-- published:NAME:end -->`` markers; this module rewrites what is between them
from the run directories (tables, claims, machine, wall time, commit), so no
published number is typed by hand.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from spap.config.experiments import BENCH, EXPERIMENTS, PAPER_EXPERIMENTS, PUBLISHED
from spap.errors import UserError
from spap.experiments.claims import report
from spap.sweep.outputs import FAILURES_FILE, atomic_write_text, read_failures
from spap.tools.bench import format_bench
from spap.tools.reproduction import Published, render_report

PUBLISHED_DIR = Path("outputs/published")
# copied when a run has it: the failed episodes of a run published with allow_failures=true
OPTIONAL_FILES = [FAILURES_FILE]
PUBLISHABLE = list(PUBLISHED)  # the names `pipelines.publish` takes, NAME=DIR
REPORT = Path("docs/reproduction.md")  # regenerated from the published runs by every publish


def _provenance(manifest: dict[str, Any], name: str) -> str:
    git = manifest.get("git") or {}
    commit = (git.get("commit") or "unknown")[:10] + (
        " (uncommitted changes)" if git.get("dirty") else ""
    )
    minutes = manifest.get("wall_time_s", float("nan")) / 60
    rows_s = manifest.get("rows_wall_time_s")
    rows_note = (
        f" (its rows' sweeps: {rows_s / 60:.1f} min in all, resumed parts included)"
        if rows_s
        else ""
    )
    if "resume=true" in manifest.get("overrides", []):
        rows_note += "; the wall time is the last, resumed, part's"
    overrides = " ".join(manifest.get("overrides", [])) or "none"
    return (
        f"`{PUBLISHED[name].shown_command}`, overrides: `{overrides}`; {manifest.get('cpu', '?')}, "
        f"{manifest.get('cpu_count', '?')} cores, Python {manifest.get('versions', {}).get('python', '?')}, "
        f"SUMO {manifest.get('versions', {}).get('libsumo', '?')}; wall time {minutes:.1f} min{rows_note}; "
        f"commit {commit}; finished {manifest.get('finished_utc', '?')}."
    )


def _check_variant(name: str, run_dir: Path) -> None:
    """A variant's run must be its experiment's, with the variant's overrides."""
    run = PUBLISHED[name]
    manifest = json.loads((run_dir / "manifest.json").read_text())
    overrides = manifest.get("overrides", [])
    given = [o.lstrip("+") for o in overrides]
    if manifest.get("pipeline") != run.pipeline or not all(o in given for o in run.overrides):
        raise UserError(
            f"{name}={str(run_dir)!r} is not allowed: expected a {run.pipeline} run with the "
            f"override(s) {' '.join(run.overrides)} (this is a {manifest.get('pipeline')} run with "
            f"overrides: {' '.join(overrides) or 'none'})"
        )


def _section(name: str, folder: Path, readme_dir: Path) -> str:
    manifest = json.loads((folder / "manifest.json").read_text())
    lines = [_provenance(manifest, name), ""]
    run = PUBLISHED[name]
    if run.pipeline == BENCH:
        lines += ["```", format_bench(json.loads((folder / "bench.json").read_text())), "```"]
        return "\n".join(lines)
    experiment = EXPERIMENTS[run.pipeline]
    for figure in (f for f in experiment.files if f.endswith(".png")):
        where = (folder / figure).resolve().relative_to(readme_dir)
        lines += [f"![{experiment.title} reproduced]({where})", ""]
    lines += [(folder / f"{run.pipeline}.md").read_text().strip(), ""]
    # claims.md without its title, written from the run's claims.json
    claims = report("", Published(folder.parent).claims(name)).rstrip().splitlines()[1:]
    whose = "The paper's claims" if run.pipeline in PAPER_EXPERIMENTS else "Our checks"
    lines += [f"{whose} on this run (written by the pipeline to `claims.md`):", *claims]
    return "\n".join(lines)


def _replacement(section: str) -> Callable[[re.Match[str]], str]:
    """What re.sub puts in place of a match: ``section`` as it is (no backslash escapes read in it)."""
    return lambda _match: section


def relative_paths(text: str, root: Path) -> str:
    """``text`` with every absolute path inside the folder ``root`` written relative to it."""
    return text.replace(f"{root}/", "")


def failed_episodes(run_dir: Path) -> int:
    """How many episodes failed in a finished run (its failures.csv; its manifest for a sweep's list)."""
    failed = len(read_failures(run_dir))
    recorded = json.loads((run_dir / "manifest.json").read_text()).get("failed_episodes", 0)
    return max(failed, len(recorded) if isinstance(recorded, list) else int(recorded))


def publish(
    runs: dict[str, Path],
    readme: Path,
    published_dir: Path = PUBLISHED_DIR,
    report: Path | None = REPORT,
    allow_failures: bool = False,
) -> list[str]:
    """Copy each run's files to ``published_dir/NAME/``, rewrite its README section (a variant has none) and
    (unless ``report`` is None) regenerate docs/reproduction.md from everything published; names published.
    A run with failed episodes is refused unless ``allow_failures`` (its claims then say "not checked")."""
    text = readme.read_text()
    for name, run_dir in runs.items():  # every run checked before anything is copied
        run = PUBLISHED[name]
        missing = [f for f in run.files if not (run_dir / f).is_file()]
        if missing:
            raise UserError(
                f"{name}={str(run_dir)!r} is not allowed: expected a finished {run.pipeline} run "
                f"(missing {', '.join(missing)})"
            )
        if run.is_variant:
            _check_variant(name, run_dir)
        failed = failed_episodes(run_dir)
        if failed and not allow_failures:
            raise UserError(
                f"{name}={str(run_dir)!r} is not allowed: {failed} of its episodes failed "
                f"({FAILURES_FILE}), so none of its claims holds; fix the cause and run it again, or "
                "publish it anyway with allow_failures=true"
            )
    for name, run_dir in runs.items():
        target = published_dir / name
        target.mkdir(parents=True, exist_ok=True)
        present = [f for f in OPTIONAL_FILES if (run_dir / f).is_file()]
        for file in [*PUBLISHED[name].files, *present]:
            # the repository's own paths as relative ones: the same on every machine
            if file.endswith(".md"):
                (target / file).write_text(
                    relative_paths((run_dir / file).read_text(), readme.resolve().parent)
                )
            else:
                shutil.copyfile(run_dir / file, target / file)
        start, end = f"<!-- published:{name}:start -->", f"<!-- published:{name}:end -->"
        pattern = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
        if PUBLISHED[name].is_variant and not pattern.search(text):
            continue  # a variant without a README section is published in the report only
        if not pattern.search(text):
            raise UserError(
                f"{name} cannot be published: {readme} has no '{start}' ... '{end}' section"
            )
        body = _section(name, target, readme.resolve().parent)
        text = pattern.sub(_replacement(f"{start}\n{body}\n{end}"), text)
    atomic_write_text(readme, text)
    if report is not None:
        atomic_write_text(report, render_report(published_dir))
    return list(runs)
