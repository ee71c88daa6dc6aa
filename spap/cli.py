"""Command-line plumbing shared by the pipelines: config checks and one-line user errors.

Before Hydra starts a run, ``precheck`` composes the same config with the same
overrides and converts it to the typed schemas, so that a bad key, value or
group option ends the program with one line naming the key, the value and what
is allowed, exit code 2, no traceback and no result file.
"""

from __future__ import annotations

import re
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

from omegaconf import DictConfig, OmegaConf

from spap.errors import UserError

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
EXIT_USER_ERROR = 2
_HYDRA_FLAGS_THAT_SKIP_CHECK = {"--help", "-h", "--hydra-help", "--info", "-i", "--cfg", "-c", "--version",
                                "--shell-completion", "-sc", "--multirun", "-m", "--resolve", "-p", "--package",
                                "--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd",
                                "--experimental-rerun"}


def group_options(group: str) -> list[str]:
    """Config names available in ``conf/<group>/`` (schemas excluded)."""
    folder = CONF_DIR / group
    return sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []


def _override_value(overrides: list[str], key: str) -> str | None:
    for item in overrides:
        name, sep, value = item.lstrip("+~").partition("=")
        if sep and name == key:
            return value
    return None


def describe_error(exc: BaseException, overrides: list[str]) -> str:
    """One line for a config composition or validation failure."""
    chain = []
    node: BaseException | None = exc
    while node is not None and node not in chain:
        chain.append(node)
        node = node.__cause__ or node.__context__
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
            return f"{key}={value!r} is not allowed: unknown key{f' in {parent}' if parent else ''} (see docs/parameters.md)"
        reason = re.sub(r"^Value '.*?' of type '.*?' could not be converted to (\w+)", r"a value of type \1", first)
        reason = reason.replace("Invalid value assigned: ", "")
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
    """Turn UserError (and config validation errors) inside a run into ``fail``."""
    try:
        yield
    except UserError as exc:
        fail(str(exc))
    except Exception as exc:
        from omegaconf.errors import OmegaConfBaseException

        if isinstance(exc, OmegaConfBaseException):
            fail(describe_error(exc, overrides or []))
        raise


def to_schema(cfg: DictConfig) -> Any:
    """The typed schema object of ``cfg`` (runs every ``__post_init__`` check)."""
    return OmegaConf.to_object(cfg)


def precheck(config_name: str, argv: list[str], validate: Callable[[DictConfig], Any] = to_schema) -> None:
    """Compose ``config_name`` with ``argv``'s overrides and validate it, or ``fail``."""
    if any(arg.split("=", 1)[0] in _HYDRA_FLAGS_THAT_SKIP_CHECK for arg in argv):
        return
    from hydra import compose, initialize_config_dir

    overrides = [arg for arg in argv if not arg.lstrip("+~").startswith("hydra.")]
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            validate(compose(config_name, overrides=overrides))
    except Exception as exc:  # every failure here is the user's input
        fail(describe_error(exc, overrides))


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


def hydra_command(config_name: str, validate: Callable[[DictConfig], Any],
                  job: Callable[[DictConfig, Path, list[str]], Any], rewrite: Callable[[str], str] | None = None) -> None:
    """A pipeline's ``main``: ``rewrite`` each argument, ``precheck`` the command line (one-line errors before
    any work), then hand over to Hydra, which calls ``job(cfg, output_dir, overrides)`` with user errors
    turned into one line. The log file is named after the config's ``hydra.job.name``."""
    from hydra import main as hydra_main

    from spap.config.store import register_configs

    register_configs()
    if rewrite is not None:
        sys.argv = [sys.argv[0], *map(rewrite, sys.argv[1:])]
    precheck(config_name, sys.argv[1:], validate=validate)

    @hydra_main(config_path=str(CONF_DIR), config_name=config_name, version_base="1.3")
    def _main(cfg: DictConfig) -> None:
        overrides = task_overrides()
        with user_errors(overrides):
            job(cfg, hydra_output_dir(), overrides)

    _main()


def key_values(argv: list[str], allowed: dict[str, str | None]) -> dict[str, str]:
    """``key=value`` arguments of a plain (non-Hydra) command; ``allowed`` maps each key to its default
    (None: required). Anything else is a user error."""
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
            values[key] = default
    return values
