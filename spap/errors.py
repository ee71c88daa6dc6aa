"""User-facing errors: one line naming the key, the value and what is allowed."""

from __future__ import annotations


class UserError(Exception):
    """A mistake in the user's input; printed as one line, exit code 2, no traceback."""


class ConfigError(UserError, ValueError):
    """A config value outside what is allowed."""

    def __init__(self, key: str, value: object, allowed: str) -> None:
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key}={value!r} is not allowed: expected {allowed}")


class SimulationError(RuntimeError):
    """A failure inside the simulator, re-raised as a plain picklable error."""


class PlannerError(RuntimeError):
    """A planner broke its contract: it returned something other than a finite acceleration."""


class PredictionError(PlannerError):
    """A prediction model broke its contract: it returned something other than a valid P."""
