"""A non-editable install works from any folder: the wheel carries the configs, the network and the paper's
tables, and the pipelines find them through the package."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.sumo


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel of this checkout, built from a copy of it (a build leaves build/ behind in its source tree)."""
    source = tmp_path_factory.mktemp("source") / "spap"
    shutil.copytree(
        ROOT,
        source,
        symlinks=True,
        ignore=shutil.ignore_patterns(
            ".git",
            ".venv",
            "outputs",
            "build",
            "*.egg-info",
            "__pycache__",
            ".pytest_cache",
            ".hypothesis",
        ),
    )
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--quiet",
            "-w",
            str(out),
            str(source),
        ],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    (found,) = out.glob("spap-*.whl")
    return found


def test_the_wheel_holds_the_configs_the_network_and_the_papers_tables(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {
        "spap/conf/sweep.yaml",
        "spap/conf/planner/spap.yaml",
        "spap/conf/experiment/table1.yaml",
        "spap/conf/hydra/job_logging/spap.yaml",
        "spap/conf/debug/smoke.yaml",
        "spap/network/highway.net.xml",
        "spap/data/paper_table1.csv",
        "pipelines/sweep.py",
    } <= names
    assert {
        f"spap/conf/{p.relative_to(ROOT / 'conf')}" for p in (ROOT / "conf").rglob("*.yaml")
    } <= names


def test_a_sweep_runs_from_another_folder_with_only_the_wheel_installed(
    wheel: Path, tmp_path: Path
) -> None:
    """The wheel unpacked alone on the path (``-S``: no .pth files, so not this checkout's editable install),
    the dependencies from this environment, the working directory elsewhere."""
    site = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--quiet",
            "--target",
            str(site),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(
            [str(site), sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
        ),
    }
    where = subprocess.run(
        [sys.executable, "-S", "-c", "import spap.config.paths as p; print(p.CONF_DIR)"],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert where.returncode == 0, where.stderr
    assert Path(where.stdout.strip()) == site / "spap" / "conf"
    out = elsewhere / "run"
    result = subprocess.run(
        [
            sys.executable,
            "-S",
            "-m",
            "pipelines.sweep",
            "planner=spap",
            "debug=smoke",
            "tracking=none",
            f"hydra.run.dir={out}",
        ],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert len(pd.read_parquet(out / "episodes.parquet")) == 8 and (out / "sweep.log").is_file()
