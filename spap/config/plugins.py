"""A config group node that names its class in ``_target_`` (planners, prediction models), typed by that class.

The class says what its config holds: its ``config_class`` (a dataclass schema, whose ``__post_init__``
checks the values) makes every key typed and checked, and unknown keys errors; a class that declares
none gets its keys as they are (a read-only DictConfig). This is how every planner is checked, the
built-in ones included, so that a user's planner from their own package is checked the same way.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigKeyError, OmegaConfBaseException

from spap.config.typed import plain
from spap.errors import ConfigError, bug_in


def import_class(key: str, target: Any) -> type:
    """The class a ``_target_`` names; a ConfigError naming the key and the import error otherwise."""
    if not isinstance(target, str) or "." not in target:
        raise ConfigError(key, target, "a dotted class path, e.g. mypackage.planners.MyPlanner")
    module_name, _, name = target.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module_name), name)
    except Exception as exc:  # ImportError, AttributeError, or whatever the module raises on import
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise ConfigError(
            key,
            target,
            f"an importable class ({type(exc).__name__}: {first}; is its package on PYTHONPATH?)",
        ) from None
    if not isinstance(cls, type):
        raise ConfigError(key, target, "a class")
    return cls


def import_subclass(group: str, target: Any, base: type) -> type:
    """The subclass of ``base`` (spap.api's Planner or PredictionModel) that ``<group>._target_`` names."""
    cls = import_class(f"{group}._target_", target)
    if not issubclass(cls, base):
        raise ConfigError(
            f"{group}._target_",
            target,
            f"a subclass of spap.api.{base.__name__} "
            f"(docs/extending.md); {cls.__name__} is not one",
        )
    return cls


def typed_node(group: str, node: Any, base: type) -> Any:
    """``node`` (a ``group`` config with ``_target_``) as its class's ``config_class``; ``base`` is the group's
    common schema, the one a class declares when it declares nothing of its own."""
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        return node  # typed already (a config rebuilt in code)
    values = plain(node) if OmegaConf.is_config(node) else dict(node or {})
    cls = import_class(f"{group}._target_", values.get("_target_"))
    schema = getattr(cls, "config_class", base)
    if schema is base:
        return _untyped(group, values, base)
    try:
        return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), values))
    # the schema's checks raise ConfigError, which passes through
    except OmegaConfBaseException as exc:
        # the schema's code raised, not its checks: a bug, reported as one
        if bug_in(exc) is not None:
            raise
        key = str(getattr(exc, "key", None) or getattr(exc, "full_key", "") or "")
        value = values.get(key)
        if isinstance(exc, ConfigKeyError):
            known = ", ".join(
                f.name for f in dataclasses.fields(schema) if not f.name.startswith("_")
            )
            raise ConfigError(
                f"{group}.{key}", value, f"a key of {schema.__name__}: {known}"
            ) from None
        reason = str(exc).splitlines()[0]
        reason = reason.replace("Invalid value assigned: ", "")
        raise ConfigError(f"{group}.{key}", value, f"a valid value ({reason})") from None


def _untyped(group: str, values: dict[str, Any], base: type) -> DictConfig:
    """A node whose class declares no schema: the base schema's keys must be there, the rest as given."""
    for field in dataclasses.fields(base):
        if field.default is dataclasses.MISSING or field.default == "???":
            if values.get(field.name) in (None, "", "???"):
                raise ConfigError(
                    f"{group}.{field.name}",
                    values.get(field.name),
                    "a value (every "
                    f"{group} config has {', '.join(f.name for f in dataclasses.fields(base))})",
                )
    node = OmegaConf.create(values)
    OmegaConf.set_readonly(node, True)
    return node
