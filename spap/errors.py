"""The errors a run can end with, one class per cause, so that each is reported as what it is.

- ``UserError``: the user's input (a key, a value, a folder); one line naming the key, the value
  and what is allowed, exit code 2.
- ``RunFailed``: the run could not finish for a reason outside the input; one line, exit code 1,
  every finished chunk kept for ``resume=true``. Its kinds: ``SimulationError`` (SUMO failed),
  ``StorageError`` (results cannot be written: a full disk, a quota, a folder gone read-only),
  ``BackendError`` (worker processes died, no dask worker connected) and ``EpisodeFailed`` (a
  planner, prediction model or kernel raised on an episode: a bug in code, not in the input).
- ``PlannerError``: a planner or prediction model broke its contract (returned something other
  than a finite acceleration or a valid P).
"""

from __future__ import annotations

from pathlib import Path


class UserError(Exception):
    """A mistake in the user's input; printed as one line, exit code 2, no traceback."""


class ConfigError(UserError, ValueError):
    """A config value outside what is allowed."""

    def __init__(self, key: str, value: object, allowed: str) -> None:
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key}={value!r} is not allowed: expected {allowed}")


class RunFailed(RuntimeError):
    """The run stopped for a reason outside the user's input; printed as one line, exit code 1."""


class SimulationError(RunFailed):
    """A failure inside the simulator, re-raised as a plain picklable error (may be transient)."""


class StorageError(RunFailed):
    """Results could not be written (no space, a quota, a folder gone read-only)."""


class BackendError(RunFailed):
    """The workers are gone: processes that kept dying, or no dask worker connected."""


class EpisodeFailed(RunFailed):
    """Code raised on an episode (a planner, a prediction model, a kernel): a bug, so never retried."""


class PlannerError(RuntimeError):
    """A planner broke its contract: it returned something other than a finite acceleration."""


class PredictionError(PlannerError):
    """A prediction model broke its contract: it returned something other than a valid P."""


def bug_in(exc: BaseException) -> BaseException | None:
    """The exception in ``exc``'s chain that shows composing and validating a config failed on code, not on
    input: one that neither OmegaConf nor Hydra raised, in a chain without a UserError (OmegaConf wraps what
    a schema's ``__post_init__`` raises, so a TypeError there arrives as a ConfigTypeError; its own
    conversion of a bad value raises a ValueError inside OmegaConf, which is input). None: the input."""
    import hydra
    import omegaconf

    libraries = tuple(str(Path(module.__file__ or "").parent) for module in (hydra, omegaconf))
    chain = exception_chain(exc)
    if any(isinstance(n, UserError) for n in chain):
        return None
    # innermost
    return next((n for n in reversed(chain) if not _raised_in(n).startswith(libraries)), None)


def _raised_in(exc: BaseException) -> str:
    """The file of the innermost frame of ``exc``'s traceback outside Python's standard library ('' if none):
    where the code that raised it was (an enum's KeyError for a bad name is OmegaConf's, not enum.py's)."""
    import sysconfig

    stdlib = sysconfig.get_paths()["stdlib"]
    found, tb = "", exc.__traceback__
    while tb is not None:
        name = tb.tb_frame.f_code.co_filename
        if not name.startswith(stdlib):
            found = name
        tb = tb.tb_next
    return found


def exception_chain(exc: BaseException) -> list[BaseException]:
    """``exc`` and what it was raised from or during, outermost first."""
    chain: list[BaseException] = []
    node: BaseException | None = exc
    while node is not None and node not in chain:
        chain.append(node)
        node = node.__cause__ or node.__context__
    return chain
