"""The parameters page is generated from conf/ and must match it."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from omegaconf import OmegaConf

from spap.config.experiments import PUBLISHED
from spap.tools.docs_table import parameter_rows, render
from spap.tools.publish import publish
from tests.conftest import ROOT, SMOKE, compose_config, run_process


def test_parameters_page_is_up_to_date() -> None:
    assert (ROOT / "docs" / "parameters.md").read_text() == render(), (
        "run: python -m spap.tools.docs_table"
    )


def test_every_listed_parameter_has_a_unit_a_source_and_a_reason() -> None:
    rows = parameter_rows()
    listed = {row["key"] for row in rows}
    # every scenario key a run composes is on the page (route_probs: null = sampled, no unit to give)
    composed = {f"scenario.{key}" for key in compose_config("sweep").scenario} - {
        "scenario.route_probs"
    }
    assert composed <= listed, sorted(composed - listed)
    assert {"planner.n_samples", "planner.horizon_s", "backend.chunk_episodes"} <= listed
    for row in rows:
        assert row["unit"], row
        if row["source"] == "ours":
            assert len(row["reason"]) > 5, row


# ------------------------------------------------------------------------------------- README and site
README_MAX_LINES = 150  # two screens


def _readme() -> str:
    return (ROOT / "README.md").read_text()


def test_the_readme_fits_on_two_screens() -> None:
    assert len(_readme().splitlines()) <= README_MAX_LINES


def test_every_command_the_readme_names_exists() -> None:
    text = _readme()
    makefile = (ROOT / "Makefile").read_text()
    targets = set(re.findall(r"^([a-z][\w-]*):", makefile, re.M))
    named = set(re.findall(r"`make ([a-z][\w-]*)", text)) | set(
        re.findall(r"^make ([a-z][\w-]*)", text, re.M)
    )
    assert named and named <= targets, named - targets
    pipelines = set(re.findall(r"python -m pipelines\.(\w+)", text))
    assert pipelines and all((ROOT / "pipelines" / f"{p}.py").is_file() for p in pipelines)


def test_every_relative_link_of_the_readme_and_the_pages_exists() -> None:
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    for page in pages:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" in target:
                continue
            assert (page.parent / target).exists(), f"{page.relative_to(ROOT)} links {target}"


def test_no_absolute_path_of_this_machine_is_in_the_repository() -> None:
    here = str(ROOT)
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    texts = [p for p in tracked if p.endswith((".md", ".yaml", ".toml", ".py", ".csv", ".json"))]
    offenders = [p for p in texts if (ROOT / p).is_file() and here in (ROOT / p).read_text()]
    assert not offenders


def test_the_published_pages_are_what_publish_makes_of_the_published_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every generated region (README headline and commands, the results pages, the report) is up to
    date with outputs/published/: publishing every run again changes nothing."""
    for part in ("README.md", "docs", "outputs/published"):
        source = ROOT / part
        if source.is_dir():
            shutil.copytree(source, tmp_path / part)
        else:
            shutil.copy(source, tmp_path / part)
    monkeypatch.chdir(tmp_path)
    runs = {
        n: Path("outputs/published") / n
        for n in PUBLISHED
        if (ROOT / "outputs/published" / n).is_dir()
    }
    assert set(runs) == set(PUBLISHED)
    written = publish(
        runs, Path("README.md"), Path("outputs/published"), Path("docs/reproduction.md")
    )
    assert written == [], f"out of date: {written} (run: python -m pipelines.publish again=true)"


def test_the_readme_headline_is_table1_as_published() -> None:
    table = pd.read_csv(ROOT / "outputs/published/table1/table1.csv")
    text = _readme()
    for row in table.itertuples():
        assert (
            f"| {row.planner} | {100 * row.safety_rate:.2f}% | {100 * row.paper_safety_rate:.2f}% | "
            f"{row.average_speed:.2f} | {row.paper_average_speed:.2f} |" in text
        )


@pytest.mark.sumo
def test_the_readmes_planner_example_is_a_planner(tmp_path: Path) -> None:
    """The README's planner, its config and its command, as a user would save them: a Table I row."""
    text = _readme()
    blocks = re.findall(r"```(python|yaml|bash)\n(.*?)```", text, re.S)
    code = next(body for kind, body in blocks if kind == "python" and "class Cruise" in body)
    config = next(body for kind, body in blocks if kind == "yaml" and "_target_" in body)
    command = next(
        body for kind, body in blocks if kind == "bash" and "planners=[spap,cruise]" in body
    )
    (tmp_path / "mypkg").mkdir()
    (tmp_path / "mypkg" / "__init__.py").write_text("")
    (tmp_path / "mypkg" / "cruise.py").write_text(code)
    (tmp_path / "myconf" / "planner").mkdir(parents=True)
    (tmp_path / "myconf" / "planner" / "cruise.yaml").write_text(config)
    args = [a.strip("'") for a in shlex.split(command.split("python -m pipelines.table1", 1)[1])]
    out = tmp_path / "run"
    # as typed in the folder holding mypkg/ and myconf/: PYTHONPATH=. reaches the worker processes too
    result = run_process(
        "pipelines.table1",
        *args,
        SMOKE,
        "episodes=3",
        "tracking=none",
        f"hydra.run.dir={out}",
        cwd=tmp_path,
        env={"PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"},
    )
    assert result.returncode == 0, result.stderr[-2000:]
    table = pd.read_csv(out / "table1.csv").set_index("planner")
    assert list(table.index) == ["SPAP", "Cruise"] and table.loc["Cruise", "episodes"] > 0


def test_the_site_builds_strictly_with_every_api_name(tmp_path: Path) -> None:
    """`make docs`: MkDocs in strict mode (a broken link or a missing page fails); the API reference
    lists every name spap.api exports."""
    import spap.api

    site = tmp_path / "site"
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    api = (site / "api" / "index.html").read_text()
    missing = [name for name in spap.api.__all__ if f'id="spap.api.{name}"' not in api]
    assert not missing, missing


def test_the_readmes_numbers_are_the_projects() -> None:
    """The set-up facts the README states: the Python it needs, the smoke size, the ports it names."""
    text = _readme()
    python = re.search(r'requires-python = ">=([\d.]+)"', (ROOT / "pyproject.toml").read_text())
    assert python and f"({python[1]}+)" in text
    smoke = OmegaConf.load(ROOT / "conf" / "debug" / "smoke.yaml")
    assert f"# {smoke.episodes} episodes per planner" in text
    makefile = (ROOT / "Makefile").read_text()
    for key, port in (("DOCS_PORT", 8000), ("UI_PORT", 5000)):
        assert f"{key} ?= {port}" in makefile and f"http://127.0.0.1:{port}" in text
