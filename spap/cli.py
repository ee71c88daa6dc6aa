"""Command-line plumbing shared by the pipelines: config checks, one-line user errors, Hydra entry points.

Before Hydra starts a run, ``precheck`` composes the same config with the same overrides (for a
multirun, every job's) and converts it to the typed schemas, so that a bad key, value or group option
ends the program with one line naming the key, the value and what is allowed, exit code 2, no
traceback and no result file. Inside a run, the library logs (Hydra's job log, ``<job name>.log`` in
the run directory, holds every message; the console shows them without decoration).
"""

from __future__ import annotations

import re
import signal
import sys
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from spap.config.paths import CONF_DIR, SEARCHPATH_KEY, group_options, set_user_searchpath
from spap.config.typed import to_schema
from spap.errors import RunFailed, UserError, bug_in, exception_chain
from spap.sweep.lock import RunLock
from spap.sweep.outputs import unwritable_reason

EXIT_USER_ERROR = 2
# the run could not finish for a reason not in the input (spap.errors.RunFailed)
EXIT_RUN_FAILED = 1
# checking the command line hit a bug in spap (or a plugin), not a mistake in the input
EXIT_BUG = 3
# 130, what a shell reports for Ctrl-C (128 + SIGTERM = 143 for SIGTERM)
EXIT_INTERRUPTED = 128 + signal.SIGINT
MULTIRUN_FLAGS = ("--multirun", "-m")
_HYDRA_FLAGS_THAT_SKIP_CHECK = {
    "--hydra-help",
    "--info",
    "-i",
    "--cfg",
    "-c",
    "--version",
    "--shell-completion",
    "-sc",
    "--resolve",
    "-p",
    "--package",
    "--config-path",
    "-cp",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--experimental-rerun",
}


def _override_value(overrides: list[str], key: str) -> str | None:
    for item in overrides:
        name, sep, value = item.lstrip("+~").partition("=")
        if sep and name == key:
            return value
    return None


def describe_error(exc: BaseException, overrides: list[str]) -> str:
    """One line for a config composition or validation failure."""
    chain = exception_chain(exc)
    for node in chain:
        if isinstance(node, UserError):
            return str(node)
    text = str(exc)
    missing = re.search(r"Could not find '([^'/]+)/([^']+)'", text)
    if missing:
        group, value = missing.groups()
        allowed = ", ".join(group_options(group))
        return f"{group}={value!r} is not allowed: expected one of {allowed}"
    for node in chain:
        key = getattr(node, "full_key", None)
        if not key:
            continue
        if type(node).__name__ == "MissingMandatoryValue":
            return f"{key} is required: give {key}=VALUE on the command line"
        value = _override_value(overrides, key)
        first = str(node).splitlines()[0]
        if "not in" in first:
            parent = key.rsplit(".", 1)[0] if "." in key else ""
            where = f" in {parent}" if parent else ""
            return f"{key}={value!r} is not allowed: unknown key{where} (see docs/parameters.md)"
        reason = re.sub(
            r"^Value '.*?' of type '.*?' could not be converted to (\w+)",
            r"a value of type \1",
            first,
        )
        reason = reason.replace("Invalid value assigned: ", "")
        reason = re.sub(r"^Invalid value '.*?', expected ", "", reason)  # an enum: "one of [a, b]"
        return f"{key}={value!r} is not allowed: expected {reason}"
    parse = re.search(r"Error parsing override '([^']*)'", text)
    if parse:
        return f"could not parse the override {parse.group(1)!r}: write key=value (see docs/parameters.md)"
    return text.splitlines()[0] if text else type(exc).__name__


def fail(message: str) -> None:
    """Print ``error: message`` to stderr and exit with the user-error code."""
    print(f"error: {message}", file=sys.stderr)
    sys.exit(EXIT_USER_ERROR)


@contextmanager
def user_errors(overrides: list[str] | None = None) -> Iterator[None]:
    """Turn UserError (and config validation errors) inside a run into ``fail``; a RunFailed (SUMO, storage,
    workers, an episode that raised) into one line and exit 1; Ctrl-C into exit 130 and SIGTERM into 143
    (the run has said how to resume)."""
    from omegaconf.errors import OmegaConfBaseException

    try:
        yield
    except UserError as exc:
        fail(str(exc))
    except RunFailed as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(EXIT_RUN_FAILED)
    except KeyboardInterrupt as exc:
        sys.exit(128 + getattr(exc, "signum", signal.SIGINT))
    except OmegaConfBaseException as exc:
        fail(describe_error(exc, overrides or []))


class Terminated(KeyboardInterrupt):
    """SIGTERM (a batch scheduler's stop, ``kill PID``), handled as Ctrl-C: finished chunks kept, resume told."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"signal {signum}")
        self.signum = signum


def _terminate(signum: int, _frame: object) -> None:
    raise Terminated(signum)


def job_overrides(argv: list[str]) -> list[list[str]]:
    """The overrides of every job the command line asks for: one list, or one per multirun job (``-m``)."""
    overrides = [
        arg
        for arg in argv
        if arg not in MULTIRUN_FLAGS and not arg.lstrip("+~").startswith("hydra.")
    ]
    if not any(arg in MULTIRUN_FLAGS for arg in argv):
        return [overrides]
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def searchpath_argument(argv: list[str]) -> list[str]:
    """The entries of a ``hydra.searchpath=[...]`` argument (the user's config folders), or []."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    for arg in argv:
        if arg.lstrip("+").split("=", 1)[0] == SEARCHPATH_KEY:
            try:
                value = OverridesParser.create().parse_override(arg.lstrip("+")).value()
            except Exception:
                fail(
                    f"{arg!r} is not allowed: expected {SEARCHPATH_KEY}=[file:///path/to/conf,pkg://package.conf]"
                )
            entries = [str(entry) for entry in (value if isinstance(value, list) else [value])]
            for entry in entries:
                if not entry.startswith(("file://", "pkg://")):
                    fail(
                        f"{SEARCHPATH_KEY}={entries!r} is not allowed: expected entries file://DIR or pkg://MODULE"
                    )
                if entry.startswith("file://") and not Path(entry[len("file://") :]).is_dir():
                    fail(
                        f"{SEARCHPATH_KEY}={entries!r} is not allowed: {entry[len('file://') :]} is not a folder"
                    )
            return entries
    return []


def precheck(
    config_name: str, argv: list[str], validate: Callable[[DictConfig], Any] = to_schema
) -> None:
    """Compose ``config_name`` with the overrides of every job of ``argv`` (and the user's search path) and
    validate it, or ``fail``."""
    set_user_searchpath(searchpath_argument(argv))
    if any(arg.split("=", 1)[0] in _HYDRA_FLAGS_THAT_SKIP_CHECK for arg in argv):
        return
    from spap.config.compose import compose_config

    overrides: list[str] = [arg for arg in argv if arg not in MULTIRUN_FLAGS]
    try:
        for overrides in job_overrides(argv):
            validate(compose_config(config_name, overrides))
    except Exception as exc:
        bug = bug_in(exc)
        if bug is None:
            fail(describe_error(exc, overrides))
        first = str(bug).splitlines()[0] if str(bug) else ""
        print(traceback.format_exc().rstrip(), file=sys.stderr)  # what a bug report needs
        print(
            f"error: checking the command line hit a bug in spap or in a plugin, not a mistake in the input: "
            f"{type(bug).__name__}: {first} (traceback above)",
            file=sys.stderr,
        )
        sys.exit(EXIT_BUG)


def task_overrides() -> list[str]:
    """The command-line overrides of the running Hydra job ([] outside Hydra)."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return []
    return list(HydraConfig.get().overrides.task)


def hydra_output_dir() -> Path:
    """The running job's output directory (``hydra.run.dir``)."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def hydra_command(
    config_name: str,
    validate: Callable[[DictConfig], Any],
    job: Callable[[DictConfig, Path, list[str]], Any],
    rewrite: Callable[[str], str] | None = None,
) -> None:
    """A pipeline's ``main``: ``rewrite`` each argument, ``precheck`` the command line (one-line errors before
    any work), then hand over to Hydra, which calls ``job(cfg, output_dir, overrides)`` with user errors
    turned into one line, and the run tracked (``tracking=``, spap.tracking). The log file is named after the
    config's ``hydra.job.name``."""
    from hydra import main as hydra_main

    from spap.config.store import register_configs
    from spap.tracking.warm import start_warm_agent

    register_configs()
    if rewrite is not None:
        sys.argv = [sys.argv[0], *map(rewrite, sys.argv[1:])]
    # imports MLflow on the idle core while this process starts the run
    pipeline = config_name.rsplit("/", 1)[-1]
    if any(arg in HELP_ARGS for arg in sys.argv[1:]):
        _print_hydra_help(config_name, pipeline, [a for a in sys.argv[1:] if a not in HELP_ARGS])
        sys.exit(0)
    start_warm_agent(sys.argv[1:])
    precheck(config_name, sys.argv[1:], validate=validate)
    run_dir = _override_value(sys.argv[1:], "hydra.run.dir")
    # before Hydra writes its files there
    if run_dir and not any(arg in MULTIRUN_FLAGS for arg in sys.argv[1:]):
        problem = unwritable_reason(Path(run_dir))
        if problem:
            fail(f"hydra.run.dir={run_dir!r} is not allowed: {problem}")
        try:
            RunLock.check_free(Path(run_dir))
        except UserError as exc:
            fail(str(exc))
    signal.signal(signal.SIGTERM, _terminate)

    @hydra_main(config_path=str(CONF_DIR), config_name=config_name, version_base="1.3")
    def _main(cfg: DictConfig) -> None:
        from spap.tracking.session import tracked

        overrides = task_overrides()
        with user_errors(overrides), tracked(pipeline, cfg, hydra_output_dir(), overrides):
            job(cfg, hydra_output_dir(), overrides)

    _main()


def planner_key(arg: str) -> str:
    """``planner.KEY=V`` sets a key of an experiment's rows' planners; the experiment's ``planner`` node starts
    empty, so Hydra needs it as ``++planner.KEY=V``."""
    return f"++{arg}" if arg.startswith("planner.") else arg


def experiment_command(name: str) -> None:
    """``python -m pipelines.<name>`` for an experiment of ``spap.config.experiments``."""
    from spap.experiments.pipeline import run, validator

    hydra_command(f"experiment/{name}", validator(name), partial(run, name), rewrite=planner_key)


HELP_ARGS = ("--help", "-h", "help=true")


def key_values(
    argv: list[str],
    allowed: dict[str, str | None],
    described: dict[str, str] | None = None,
    usage: str = "",
) -> dict[str, str]:
    """``key=value`` arguments of a plain (non-Hydra) command; ``allowed`` maps each key to its default
    (None: required). Anything else is a user error. ``--help`` (or ``help=true``) prints ``usage`` and
    each key with its default and its line of ``described``, and exits 0."""
    if any(arg in HELP_ARGS for arg in argv):
        print_help(allowed, described or {}, usage)
        sys.exit(0)
    values: dict[str, str] = {}
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep or key not in allowed:
            fail(f"{arg!r} is not allowed: expected {' '.join(f'{k}=...' for k in allowed)}")
        values[key] = value
    for key, default in allowed.items():
        if key not in values:
            if default is None:
                fail(f"{key} is required: give {key}=VALUE on the command line")
            else:
                values[key] = default
    return values


def _print_hydra_help(config_name: str, pipeline: str, argv: list[str]) -> None:
    """A Hydra command's ``--help``: its usage, groups and every key with its comment (the other arguments
    are applied first, so ``planner=mpc --help`` shows MPC's keys)."""
    from spap.config.compose import compose_config
    from spap.tools.help import render_help

    set_user_searchpath(searchpath_argument(argv))
    try:
        cfg = compose_config(config_name, [a for a in argv if a not in MULTIRUN_FLAGS])
    except Exception as exc:
        fail(describe_error(exc, argv))
    print(render_help(pipeline, config_name, cfg))


HELP_KEY_WIDTH = 40  # columns a key=default takes in --help before its description moves down


def print_help(allowed: dict[str, str | None], described: dict[str, str], usage: str) -> None:
    """A command's usage, then one line per key: ``key=DEFAULT`` (``required``) and what it is."""
    if usage.strip():
        print(usage.strip(), end="\n\n")
    print("keys:")
    shown = {k: f"{k}=" + ("(required)" if d is None else d) for k, d in allowed.items()}
    width = min(max(map(len, shown.values())) + 2, HELP_KEY_WIDTH)
    for key, text in shown.items():
        what = described.get(key, "")
        if len(text) >= width and what:  # a long default: its description on the next line
            print(f"  {text}\n  {'':<{width}} {what}")
        else:
            print(f"  {text:<{width}} {what}".rstrip())
