"""Publish finished runs: copy their files into outputs/published/ and regenerate the pages that show them.

A run's results section sits between ``<!-- published:NAME:start -->`` and ``<!-- published:NAME:end -->``
markers in a documentation page (``docs/``; docs/results/paper.md holds Table I, Fig. 2 and Table II);
this module rewrites what is between them from the run's files (tables, claims, machine, wall time,
commit), so no published number is typed by hand. The README's short headline (``published:headline``)
comes from Table I, and its reproduction commands' wall times (``published:commands``) from every
published manifest. Figures are copied under ``docs/figures/NAME/`` so that the site shows them.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from spap.config.experiments import BENCH, EXPERIMENTS, PAPER_EXPERIMENTS, PUBLISHED
from spap.errors import UserError
from spap.experiments.claims import report
from spap.sweep.outputs import FAILURES_FILE, atomic_write_text, read_failures
from spap.tools.bench import format_bench
from spap.tools.reproduction import Published, render_report

PUBLISHED_DIR = Path("outputs/published")
DOCS_DIR = Path("docs")  # the documentation pages (MkDocs' docs_dir)
FIGURES = "figures"  # under DOCS_DIR: each published run's figures, FIGURES/NAME/FILE
HEADLINE = "headline"  # the README's marker name of Table I's headline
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


def _section(name: str, folder: Path, page_dir: Path, docs_dir: Path) -> str:
    manifest = json.loads((folder / "manifest.json").read_text())
    lines = [_provenance(manifest, name), ""]
    run = PUBLISHED[name]
    if run.pipeline == BENCH:
        lines += ["```", format_bench(json.loads((folder / "bench.json").read_text())), "```"]
        return "\n".join(lines)
    experiment = EXPERIMENTS[run.pipeline]
    for figure in (f for f in experiment.files if f.endswith(".png")):
        where = os.path.relpath(docs_dir / FIGURES / name / figure, page_dir)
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


def headline(folder: Path, readme_dir: Path, docs_dir: Path) -> str:
    """The README's headline: Table I ours beside the paper's, how many of its claims hold, where the rest is."""
    table = pd.read_csv(folder / "table1.csv")
    manifest = json.loads((folder / "manifest.json").read_text())
    claims = Published(folder.parent).claims(folder.name)
    held = sum(claim.holds for claim in claims)
    results = os.path.relpath(docs_dir / "results" / "paper.md", readme_dir)
    report_page = os.path.relpath(docs_dir / "reproduction.md", readme_dir)
    lines = [
        "| planner | safety rate | paper | average speed (m/s) | paper | final speed (m/s) | paper |",
        "|---|---|---|---|---|---|---|",
        *(
            f"| {r.planner} | {100 * r.safety_rate:.2f}% | {100 * r.paper_safety_rate:.2f}% | "
            f"{r.average_speed:.2f} | {r.paper_average_speed:.2f} | {r.final_speed:.2f} | "
            f"{r.paper_final_speed:.2f} |"
            for r in table.itertuples()
        ),
        "",
        f"{int(table['episodes'].min()):,} episodes per planner, the same for all; "
        f"{manifest.get('wall_time_s', float('nan')) / 60:.0f} min on {manifest.get('cpu_count', '?')} cores "
        f"({manifest.get('cpu', '?')}). {held} of {len(claims)} of the paper's Table I claims hold on this run "
        f"([the claims, intervals and paired differences]({results}); [what reproduces and why]({report_page})).",
    ]
    return "\n".join(lines)


COMMANDS = "commands"  # the README's marker name of the reproduction commands and their wall times
PAPER_COMMANDS = {  # the README's reproduction commands: published run -> (command, what it makes)
    "table1": ("make reproduce", "Table I: 7 planners x 10,000 paired episodes"),
    "figure_p1": ("python -m pipelines.figure_p1", "Fig. 2: safety and speed against p1"),
    "table2": ("python -m pipelines.table2", "Table II: SPAP against N_s, with its time cost"),
}


def wall_time_s(manifest: dict[str, Any]) -> float:
    """[s] A run's wall time: a resumed run's manifest times its last part; its rows' sweeps add up every part."""
    return max(
        float(manifest.get("wall_time_s", 0.0)), float(manifest.get("rows_wall_time_s") or 0.0)
    )


def published_manifests(published_dir: Path) -> dict[str, dict[str, Any]]:
    """The manifest of every run published in ``published_dir``, by name (in the registry's order)."""
    paths = {name: published_dir / name / "manifest.json" for name in PUBLISHED}
    return {name: json.loads(path.read_text()) for name, path in paths.items() if path.is_file()}


def commands(published_dir: Path) -> str:
    """The README's reproduction commands with the wall time of each published run (and of them all)."""
    manifests = published_manifests(published_dir)
    lines = ["| command | what it makes | wall time (published run) |", "|---|---|---|"]
    for name, (command, what) in PAPER_COMMANDS.items():
        spent = (
            f"{wall_time_s(manifests[name]) / 60:.0f} min" if name in manifests else "not published"
        )
        lines.append(f"| `{command}` | {what} | {spent} |")
    total_h = sum(wall_time_s(m) for m in manifests.values()) / 3600
    lines.append(
        f"| `make reproduce-all` | every published run ({len(manifests)} of {len(PUBLISHED)} published), "
        f"then the report and the docs | {total_h:.1f} h in all |"
    )
    cores = {m.get("cpu_count") for m in manifests.values()}
    shown = ", ".join(str(c) for c in sorted(cores, key=str))
    lines += ["", f"Wall times on {shown} cores, as each run's manifest records."]
    return "\n".join(lines)


def _pages(readme: Path, docs_dir: Path, report: Path | None) -> list[Path]:
    """The files that may hold results sections: the README and every documentation page but the report."""
    pages = sorted(docs_dir.rglob("*.md")) if docs_dir.is_dir() else []
    skip = report.resolve() if report is not None else None
    return [readme, *(p for p in pages if p.resolve() != skip)]


def _copy_run(name: str, run_dir: Path, target: Path, repo_root: Path) -> None:
    """The run's published files into ``target`` (``.md`` with the repository's paths relative)."""
    target.mkdir(parents=True, exist_ok=True)
    present = [f for f in OPTIONAL_FILES if (run_dir / f).is_file()]
    for file in [*PUBLISHED[name].files, *present]:
        source, copy = run_dir / file, target / file
        if source.resolve() == copy.resolve():
            continue  # published again from its published copy
        if file.endswith(".md"):
            copy.write_text(relative_paths(source.read_text(), repo_root))
        else:
            shutil.copyfile(source, copy)


def publish(
    runs: dict[str, Path],
    readme: Path,
    published_dir: Path = PUBLISHED_DIR,
    report: Path | None = REPORT,
    allow_failures: bool = False,
    docs_dir: Path = DOCS_DIR,
) -> list[str]:
    """Copy each run's files to ``published_dir/NAME/`` and its figures to ``docs_dir/figures/NAME/``, rewrite
    its section in whichever pages hold its markers (a variant may have none) and, for Table I, the README's
    headline; (unless ``report`` is None) regenerate docs/reproduction.md from everything published.
    Returns the files rewritten. A run with failed episodes is refused unless ``allow_failures`` (its claims
    then say "not checked")."""
    pages = _pages(readme, docs_dir, report)
    texts = {page: page.read_text() for page in pages}
    for name, run_dir in runs.items():  # every run checked before anything is copied
        run = PUBLISHED[name]
        # a published copy was checked when it was published (an older one may lack a newer file)
        again = run_dir.resolve() == (published_dir / name).resolve()
        missing = [f for f in run.files if not (run_dir / f).is_file()]
        if missing and not again:
            raise UserError(
                f"{name}={str(run_dir)!r} is not allowed: expected a finished {run.pipeline} run "
                f"(missing {', '.join(missing)})"
            )
        if run.is_variant:
            _check_variant(name, run_dir)
        elif not any(_pattern(name).search(text) for text in texts.values()):
            raise UserError(
                f"{name} cannot be published: no page in {docs_dir}/ (nor {readme}) has a "
                f"'<!-- published:{name}:start -->' ... '<!-- published:{name}:end -->' section"
            )
        failed = failed_episodes(run_dir)
        if failed and not allow_failures:
            raise UserError(
                f"{name}={str(run_dir)!r} is not allowed: {failed} of its episodes failed "
                f"({FAILURES_FILE}), so none of its claims holds; fix the cause and run it again, or "
                "publish it anyway with allow_failures=true"
            )
    root = readme.resolve().parent
    for name, run_dir in runs.items():
        target = published_dir / name
        _copy_run(name, run_dir, target, root)
        for figure in (f for f in PUBLISHED[name].files if f.endswith(".png")):
            (docs_dir / FIGURES / name).mkdir(parents=True, exist_ok=True)
            shutil.copyfile(target / figure, docs_dir / FIGURES / name / figure)
        for page, text in texts.items():
            if _pattern(name).search(text):
                body = _section(name, target, page.resolve().parent, docs_dir.resolve())
                texts[page] = _with_section(text, name, body)
        for page, text in texts.items():
            if name == "table1" and _pattern(HEADLINE).search(text):
                body = headline(target, page.resolve().parent, docs_dir.resolve())
                texts[page] = _with_section(text, HEADLINE, body)
    for page, text in texts.items():
        if _pattern(COMMANDS).search(text):
            texts[page] = _with_section(text, COMMANDS, commands(published_dir))
    written = [page for page in pages if texts[page] != page.read_text()]
    for page in written:
        atomic_write_text(page, texts[page])
    if report is not None:
        before = report.read_text() if report.is_file() else None
        atomic_write_text(report, render_report(published_dir))
        if report.read_text() != before:
            written.append(report)
    return [str(page) for page in written]


def _markers(name: str) -> tuple[str, str]:
    """The comments around a page's section ``name``."""
    return f"<!-- published:{name}:start -->", f"<!-- published:{name}:end -->"


def _pattern(name: str) -> re.Pattern[str]:
    start, end = _markers(name)
    return re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)


def _with_section(text: str, name: str, body: str) -> str:
    start, end = _markers(name)
    return _pattern(name).sub(_replacement(f"{start}\n{body}\n{end}"), text)
