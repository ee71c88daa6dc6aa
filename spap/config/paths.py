"""Where the Hydra configs live: ``spap/conf`` inside the package (in a source checkout, a link to the
repository's top-level ``conf/``), so an installed wheel finds them as well as a checkout does."""

from __future__ import annotations

from pathlib import Path

CONF_DIR = (Path(__file__).resolve().parent.parent / "conf").resolve()


def group_options(group: str) -> list[str]:
    """Config names available in ``conf/<group>/`` (schemas, which live in Hydra's ConfigStore, excluded)."""
    folder = CONF_DIR / group
    return sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []
