"""Where the Hydra configs live, and Hydra's config search path.

spap's own configs are in ``spap/conf`` inside the package (in a source checkout, a link to the
repository's top-level ``conf/``), so an installed wheel finds them as well as a checkout does.
A user adds config folders of their own (plugins: a planner or prediction config of theirs) with
Hydra's ``hydra.searchpath=[file:///path/to/myconf]`` (or ``pkg://package.conf``) on the command
line; ``set_user_searchpath`` keeps that list for the process, so that every composition (an
experiment's rows, the checks before a run) and every list of choices sees the user's configs too.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

CONF_DIR = (Path(__file__).resolve().parent.parent / "conf").resolve()
SEARCHPATH_KEY = "hydra.searchpath"
_user_searchpath: list[
    str
] = []  # this process's hydra.searchpath entries (file://DIR or pkg://MODULE)


def set_user_searchpath(entries: list[str]) -> None:
    """Remember the user's ``hydra.searchpath`` entries for the compositions of this process."""
    _user_searchpath[:] = [str(entry) for entry in entries]


def user_searchpath() -> list[str]:
    """The user's search path entries, as the command line gave them (``spap.cli.precheck`` keeps them)."""
    return list(_user_searchpath)


def searchpath_overrides() -> list[str]:
    """``hydra.searchpath=[...]`` for a composition, or nothing when the user gave no search path."""
    entries = user_searchpath()
    return [f"{SEARCHPATH_KEY}=[{','.join(entries)}]"] if entries else []


def _folder(entry: str) -> Path | None:
    """The folder a search path entry names (None for a package that does not import)."""
    if entry.startswith("file://"):
        return Path(entry[len("file://") :])
    if entry.startswith("pkg://"):
        spec = importlib.util.find_spec(entry[len("pkg://") :].replace("/", "."))
        return (
            Path(next(iter(spec.submodule_search_locations)))
            if spec and spec.submodule_search_locations
            else None
        )
    return Path(entry)


def config_folders() -> list[Path]:
    """spap's config folder, then the user's, in Hydra's search order."""
    return [CONF_DIR, *(f for f in map(_folder, user_searchpath()) if f is not None)]


def group_options(group: str) -> list[str]:
    """Config names of ``<group>/`` on the search path, the user's included (schemas, which live in code,
    are not configs to choose)."""
    folders = [folder / group for folder in config_folders() if (folder / group).is_dir()]
    names = {path.stem for folder in folders for path in folder.glob("*.yaml")}
    return sorted(names)


def shown_path(path: Path) -> str:
    """``path`` as a command printed for a user should name it: relative to the working folder when inside
    it (the same on every machine), absolute otherwise."""
    absolute = Path(path).absolute()
    try:
        return str(absolute.relative_to(Path.cwd()))
    except ValueError:
        return str(absolute)
