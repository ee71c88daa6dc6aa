"""Checks shared by the schemas: each failure names the key, the value and what is allowed."""

from __future__ import annotations

from spap.errors import ConfigError


def require(condition: bool, key: str, value: object, allowed: str) -> None:
    """Raise a ConfigError naming the key, the value and what is allowed."""
    if not condition:
        raise ConfigError(key, value, allowed)


def require_all(checks: list[tuple[str, object, bool, str]]) -> None:
    """``require`` for each (key, value, condition, allowed), in order."""
    for key, value, condition, allowed in checks:
        require(condition, key, value, allowed)


def require_range(key: str, lo: float, hi: float) -> None:
    """A [low, high] pair with low <= high."""
    require(lo <= hi, key, [lo, hi], "a [low, high] pair with low <= high")
