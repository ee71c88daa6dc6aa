"""The layers of spap point one way: every import (those inside functions too) goes to a lower layer or
stays inside its own package, and no module imports itself back through others."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tests.conftest import ROOT

# Rank of each top-level part of spap (and of pipelines/): a module may import a lower rank, or its own
# package. Two packages of the same rank may not import each other.
RANKS = {
    "spap": 0,  # the package itself (its version); only this exact module, see part_of
    "spap.errors": 0,
    "spap.network": 0,  # foundation: user errors, the road network's files and geometry
    "spap.config": 1,  # every schema, the config directory, typed configs
    "spap.scenario": 2,  # domain: the episode's draw, lanes, the state, S's driver, Eq. 6
    "spap.sim": 3,
    "spap.prediction": 3,
    "spap.planners": 4,
    "spap.episode": 5,  # orchestration: one episode (simulate, record, time), then many
    "spap.sweep": 6,
    "spap.experiments": 7,  # tooling: the paper's artefacts, then benchmarks, replay, publishing
    "spap.tools": 8,
    "spap.tracking": 8,  # MLflow: runs logged and read back
    "spap.cli": 9,  # the command line
    "spap.api": 9,  # what a user's planner or prediction model imports (nothing in spap imports it)
    "pipelines": 10,
}
NEVER = {
    "spap.planners": ["spap.sim"],
    "spap.prediction": ["spap.sim"],
}  # planners never touch the simulator


def part_of(module: str) -> str:
    """The RANKS key that ``module`` belongs to."""
    for part in sorted(RANKS, key=len, reverse=True):
        if module == part or (part != "spap" and module.startswith(part + ".")):
            return part
    raise KeyError(f"{module} is in no layer: add it to RANKS")


def modules() -> dict[str, Path]:
    """Every module of spap and pipelines by dotted name (packages by their own name)."""
    found = {}
    for top in ("spap", "pipelines"):
        for path in (ROOT / top).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def imports(module: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The known modules ``module`` imports anywhere in its file (a name imported from a package counts as
    the submodule it names, if there is one)."""
    targets = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
                base = ".".join(here[: len(here) - node.level + 1] + ([base] if base else []))
            names = [base, *(f"{base}.{alias.name}" for alias in node.names)]
        for name in names:
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name and name != module:
                targets.add(name)
    return targets


GRAPH = {name: imports(name, path, modules()) for name, path in modules().items()}


def test_every_module_is_in_a_layer() -> None:
    for name in GRAPH:
        part_of(name)


@pytest.mark.parametrize("module", sorted(GRAPH))
def test_imports_point_down_the_layers(module: str) -> None:
    here = part_of(module)
    for target in GRAPH[module]:
        there = part_of(target)
        assert there == here or RANKS[there] < RANKS[here], (
            f"{module} (layer {here}) imports {target} (layer {there})"
        )
        assert not any(there == banned for banned in NEVER.get(here, [])), (
            f"{module} imports {target}"
        )


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle() -> None:
    # a package's __init__ importing its own submodules is not a cycle of the layering
    graph = {m: {t for t in targets if not m.startswith(t + ".")} for m, targets in GRAPH.items()}
    assert cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
