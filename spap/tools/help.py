"""``--help`` of the Hydra commands: the command's usage, its config groups, and every key of its
composed config with its value and the comment its YAML file gives it (unit and reason)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from spap.config.paths import CONF_DIR, group_options
from spap.tools.docs_table import key_prefix

_KEY_LINE = re.compile(r"^(?P<indent>\s*)(?P<key>[A-Za-z_]\w*):[^#]*#\s*(?P<comment>.+)$")
GROUPS = (
    "planner",
    "prediction",
    "aggressiveness",
    "stress",
    "scenario",
    "backend",
    "tracking",
    "debug",
)


def key_comments(own: str = "sweep", conf_dir: Path = CONF_DIR) -> dict[str, str]:
    """{dotted key: its YAML comment} over every config file: the command's ``own`` file first (its top-level
    keys are its own), then a group's option named ``default`` where it has one, then the rest."""
    comments: dict[str, str] = {}
    files = sorted(
        conf_dir.rglob("*.yaml"),
        key=lambda p: (p != conf_dir / f"{own}.yaml", p.stem != "default", str(p)),
    )
    for path in files:
        name = str(path.relative_to(conf_dir))
        if name.startswith("hydra/"):
            continue
        prefix = key_prefix(name)
        for line in path.read_text().splitlines():
            match = _KEY_LINE.match(line)
            if match and not match["indent"]:
                comments.setdefault(prefix + match["key"], match["comment"].strip())
    return comments


def _leaves(node: Any, prefix: str = "") -> list[tuple[str, Any]]:
    if isinstance(node, dict):
        out: list[tuple[str, Any]] = []
        for key, value in node.items():
            if str(key).startswith("_"):
                continue
            out += _leaves(value, f"{prefix}{key}.")
        return out
    return [(prefix.rstrip("."), node)]


def render_help(pipeline: str, config_name: str, cfg: DictConfig) -> str:
    """The help text of ``python -m pipelines.<pipeline>`` over its composed config ``cfg`` (from the
    config file ``config_name``)."""
    module = importlib.import_module(f"pipelines.{pipeline}")
    usage = (module.__doc__ or "").strip()
    lines = [usage, ""] if usage else []
    lines += ["config groups (group=option):"]
    present = [g for g in GROUPS if g in cfg or g == "debug"]
    for group in present:
        options = [o for o in group_options(group) if not o.endswith("_schema")]
        lines.append(f"  {group}: {', '.join(options)}")
    container = OmegaConf.to_container(cfg, resolve=False, enum_to_str=True)
    comments = key_comments(config_name)
    leaves = [(k, v) for k, v in _leaves(container) if not k.startswith("hydra.")]
    width = min(max(len(f"{k}={v}") for k, v in leaves) + 2, 60)
    lines += ["", "keys (key=value as composed; override any of them, e.g. episodes=100):"]
    for key, value in leaves:
        shown = f"{key}={value}"
        comment = comments.get(key, "")
        lines.append(f"  {shown:<{width}} {comment}".rstrip())
    lines += ["", "Every key, its unit and whether the paper or we chose it: docs/parameters.md."]
    return "\n".join(lines)
