"""Differences between two resolved configs (plain nested dicts), key by dotted key."""

from __future__ import annotations

from typing import Any

ABSENT = "<absent>"  # shown for a key that one config lacks


def flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    """``{"planner.n_samples": 50, ...}`` of a nested dict; non-dict values are leaves."""
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flatten(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def differences(a: dict[str, Any], b: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """(dotted key, value in a, value in b) for every key whose values differ, sorted by key."""
    return [(key, va, vb) for key, (va, vb) in spread([a, b])]


def spread(configs: list[dict[str, Any]]) -> list[tuple[str, list[Any]]]:
    """(dotted key, its value in each config) for every key not the same in all of ``configs``, sorted by key."""
    flat = [flatten(config) for config in configs]
    keys = sorted(set().union(*flat)) if flat else []
    rows = [(key, [f.get(key, ABSENT) for f in flat]) for key in keys]
    return [(key, values) for key, values in rows if any(v != values[0] for v in values[1:])]
