"""A composed config as its typed schema object."""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, OmegaConf


def to_schema(cfg: DictConfig) -> Any:
    """The typed schema object of ``cfg`` (runs every ``__post_init__`` check)."""
    return OmegaConf.to_object(cfg)
