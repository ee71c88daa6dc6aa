"""The mutation tool's runner: numba's on-disk cache checks only a function's own file, so a mutant of a
module must clear the caches of the compiled code that imports it, or that code keeps the unmutated
functions compiled in."""

from __future__ import annotations

from pathlib import Path

from spap.tools.mutation import REPO, clear_stale_caches, compiled_dependents

NJIT = "from numba import njit\n\n\n@njit(cache=True)\ndef {name}():\n    return {body}\n"


def _tree(root: Path) -> None:
    package = root / "spap" / "x"
    package.mkdir(parents=True)
    (package / "a.py").write_text(NJIT.format(name="f", body="1"))
    (package / "b.py").write_text("from spap.x.a import f\n" + NJIT.format(name="g", body="f()"))
    (package / "c.py").write_text("from spap.x.b import g\n" + NJIT.format(name="h", body="g()"))
    (package / "d.py").write_text("from spap.x.a import f\n\n\ndef plain():\n    return f()\n")
    (package / "e.py").write_text(NJIT.format(name="k", body="2"))


def test_compiled_dependents_are_the_compiled_files_importing_it_directly_or_not(
    tmp_path: Path,
) -> None:
    _tree(tmp_path)
    found = compiled_dependents("spap/x/a.py", tmp_path)
    assert [p.name for p in found] == ["b.py", "c.py"]  # not d (plain) nor e (no import)
    assert [p.name for p in compiled_dependents("spap/x/c.py", tmp_path)] == []


def test_a_mutants_run_clears_its_dependents_caches_and_keeps_the_others(tmp_path: Path) -> None:
    _tree(tmp_path)
    cache = tmp_path / "spap" / "x" / "__pycache__"
    cache.mkdir()
    names = [
        "a.f-4.py311.nbi",
        "b.g-5.py311.nbi",
        "b.g-5.py311.1.nbc",
        "c.h-5.py311.nbi",
        "e.k-4.py311.nbi",
    ]
    for name in names:
        (cache / name).write_bytes(b"")
    clear_stale_caches("spap/x/a.py", tmp_path)
    assert sorted(p.name for p in cache.iterdir()) == ["a.f-4.py311.nbi", "e.k-4.py311.nbi"]


def test_the_kernels_dependents_in_spap_are_found() -> None:
    names = {p.name for p in compiled_dependents("spap/planners/kernels.py", REPO)}
    assert {"fused.py", "qp_rows.py", "joint_reward.py"} <= names
