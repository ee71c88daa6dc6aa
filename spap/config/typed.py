"""A composed config as its typed schema object."""

from __future__ import annotations

from typing import Any, cast

from omegaconf import DictConfig, OmegaConf


def to_schema(cfg: DictConfig) -> Any:
    """The typed schema object of ``cfg`` (runs every ``__post_init__`` check)."""
    return OmegaConf.to_object(cfg)


def plain(node: Any, resolve: bool = True) -> dict[str, Any]:
    """A config mapping node as a plain dict (interpolations resolved unless ``resolve`` is False)."""
    return cast(dict[str, Any], OmegaConf.to_container(node, resolve=resolve))
