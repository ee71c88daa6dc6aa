"""The mutation tool's runner: numba's on-disk cache checks only a function's own file, so a mutant of a
module must clear the caches of the compiled code that imports it, or that code keeps the unmutated
functions compiled in."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from spap.tools import mutation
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


def _compile(root: Path, code: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in ``root``'s tree as a mutant's tests run: ``MUTANT_ENV``, the bounds-checked cache."""
    env = {
        **os.environ,
        **mutation.MUTANT_ENV,
        "PYTHONPATH": str(root),
        "NUMBA_CACHE_DIR": str(root / mutation.BOUNDSCHECKED_CACHE),
    }
    return subprocess.run(
        [sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True
    )


def test_a_mutants_run_clears_its_dependents_caches_and_keeps_the_others(tmp_path: Path) -> None:
    """numba writes the cache where the runner looks for it, and a mutant of a clears b's and c's only."""
    _tree(tmp_path)
    done = _compile(tmp_path, "import spap.x.c, spap.x.e; spap.x.c.h(); spap.x.e.k()")
    assert done.returncode == 0, done.stderr

    def cached() -> set[str]:
        found = (tmp_path / mutation.BOUNDSCHECKED_CACHE).rglob("*.nbi")
        return {p.name.split(".")[0] for p in found}

    assert cached() == {"a", "b", "c", "e"}
    clear_stale_caches("spap/x/a.py", tmp_path)
    assert cached() == {"a", "e"}


def test_a_mutant_reading_past_an_arrays_end_fails_as_numpy_would(tmp_path: Path) -> None:
    """Compiled code in a mutant's run is bounds-checked: a loop mutated one step too far raises IndexError
    instead of reading whatever lies past the array."""
    (tmp_path / "spap" / "x").mkdir(parents=True)
    (tmp_path / "spap" / "x" / "a.py").write_text(
        "import numpy as np\nfrom numba import njit\n\n\n@njit(cache=True)\ndef f(n):\n"
        "    x = np.zeros(n)\n    total = 0.0\n    for i in range(n + 1):\n        total += x[i]\n"
        "    return total\n"
    )
    done = _compile(tmp_path, "import spap.x.a; spap.x.a.f(3)")
    assert done.returncode != 0 and "IndexError" in done.stderr


def test_the_kernels_dependents_in_spap_are_found() -> None:
    names = {p.name for p in compiled_dependents("spap/planners/kernels.py", REPO)}
    assert {"fused.py", "qp_rows.py", "joint_reward.py"} <= names


def _session(root: Path, name: str) -> Path:
    """A cosmic-ray session over ``spap/x/a.py`` with two comparisons (the project's operators only)."""
    (root / "spap" / "x").mkdir(parents=True, exist_ok=True)
    (root / "spap" / "x" / "a.py").write_text("def f(x):\n    return x < 1 and x > -1\n")
    config = root / "cr.toml"
    config.write_text(
        '[cosmic-ray]\nmodule-path = "spap/x/a.py"\ntimeout = 10\nexcluded-modules = []\n'
        'test-command = "true"\n[cosmic-ray.distributor]\nname = "local"\n'
    )
    session = root / f"{name}.sqlite"
    cosmic_ray = Path(sys.executable).parent / "cosmic-ray"
    subprocess.run([str(cosmic_ray), "init", str(config), str(session)], cwd=root, check=True)
    mutation._skip_unrun("spap/x/a.py", session, root)
    return session


def test_a_new_session_resumes_from_the_recorded_outcomes_of_the_same_sources(
    tmp_path: Path,
) -> None:
    """The sessions are local; the outcomes recorded in docs/mutation.json let a run on another machine
    go on where the last one stopped, survivors and their lines included."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

    first = _session(tmp_path, "first")
    with use_db(str(first), WorkDB.Mode.open) as db:
        items = db.pending_work_items
        assert len(items) >= 4  # < and > into their boundaries and opposites
        for k, item in enumerate(items[:-1]):  # the last one left pending, as an interrupted run
            survived = k == 0
            m = item.mutations[0]
            db.set_result(
                item.job_id,
                WorkResult(
                    worker_outcome=WorkerOutcome.NORMAL,
                    output="timeout" if k == 1 else "",
                    test_outcome=TestOutcome.SURVIVED if survived else TestOutcome.KILLED,
                    diff=f"--- a\n+++ b\n@@ -2 +2 @@\n-    before {m.occurrence}\n+    after\n"
                    if survived
                    else None,
                ),
            )
    recorded = mutation.module_result("spap/x/a.py", first, "sha", 12.0)
    assert recorded.pending == 1 and len(recorded.outcomes) == len(items) - 1
    assert list(recorded.outcomes.values()).count("timeout") == 1
    second = _session(tmp_path, "second")
    assert mutation._restore(second, recorded) == len(items) - 1
    resumed = mutation.module_result("spap/x/a.py", second, "sha", 0.0)
    assert resumed.pending == 1 and resumed.outcomes == recorded.outcomes
    assert (resumed.killed, resumed.survived, resumed.timed_out) == (
        recorded.killed,
        recorded.survived,
        recorded.timed_out,
    )
    assert resumed.survivors == recorded.survivors
    # the tests changed, the module did not: the kills are kept, the survivor runs again
    third = _session(tmp_path, "third")
    assert mutation._restore(third, recorded, survivors_again=True) == len(items) - 2
    again = mutation.module_result("spap/x/a.py", third, "sha", 0.0)
    assert again.pending == 2 and again.survived == 0 and again.killed == recorded.killed


def test_the_report_scores_current_results_and_lists_only_their_survivors() -> None:
    module = "spap/sweep/outputs.py"
    survivor = {
        "module": module,
        "operator": "core/X",
        "line": 3,
        "before": "a < b",
        "after": "a <= b",
    }

    def result(digest: str) -> mutation.ModuleResult:
        return mutation.ModuleResult(module, digest, [], 10, 9, 1, 0, 60.0, [survivor])

    current = mutation.sources_hash(module, mutation.MODULES[module])
    fresh_text = mutation.render({module: result(current)}, set())
    assert f"| `{module}` | 10 | 9 | 1 | 0 | 90.0% | yes |" in fresh_text
    assert "`a < b` -> `a <= b`" in fresh_text
    listed = {(module, "core/X", "a < b", "a <= b")}
    assert "| 1 | 100.0% | yes |" in mutation.render({module: result(current)}, listed)
    stale_text = mutation.render({module: result("an older version")}, set())
    assert "| stale |" in stale_text and "`a < b`" not in stale_text


def test_a_modules_mutants_run_on_http_workers_each_in_a_tree_of_its_own(
    tmp_path: Path, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """--workers N: N cosmic-ray http workers, each in its own copy of the tree, run one session's mutants
    side by side; every mutant gets its outcome and each worker's tree is left unmutated."""
    from cosmic_ray.work_db import WorkDB, use_db

    monkeypatch.setattr(mutation, "WORK", tmp_path)
    source = "def f(x):\n    return x < 1 and x > -1\n"

    def tiny_tree(tree: Path) -> None:
        (tree / "spap" / "x").mkdir(parents=True, exist_ok=True)
        (tree / "spap" / "x" / "a.py").write_text(source)

    monkeypatch.setattr(mutation, "refresh_tree", tiny_tree)
    tree = tmp_path / "trees" / "x"
    tree.mkdir(parents=True)
    session = _session(tree, "x")
    with mutation.WorkerPool("x", 2) as pool:
        assert len(pool.urls) == 2 and len(set(pool.urls)) == 2
        config = tree / "cr.toml"
        config.write_text(
            '[cosmic-ray]\nmodule-path = "spap/x/a.py"\ntimeout = 10\nexcluded-modules = []\n'
            'test-command = "true"\n[cosmic-ray.distributor]\nname = "http"\n'
            f"[cosmic-ray.distributor.http]\nworker-urls = {json.dumps(pool.urls)}\n"
        )
        mutation._cosmic_ray(tree, "exec", str(config), str(session))
    counts = mutation._counts(session)
    assert (
        counts["pending"] == 0 and counts["survived"] == counts["mutants"] >= 4
    )  # "true" kills none
    for worker_tree in pool.trees:
        assert (worker_tree / "spap" / "x" / "a.py").read_text() == source
    with use_db(str(session), WorkDB.Mode.open) as db:
        assert len(list(db.completed_work_items)) >= 4


def test_a_sessions_config_keeps_its_timeout_and_names_where_mutants_run(tmp_path: Path) -> None:
    import tomllib

    config = tmp_path / "cr.toml"
    mutation.write_config(config, "spap/planners/safety.py", 123.0, [])
    assert tomllib.loads(config.read_text())["cosmic-ray"]["distributor"]["name"] == "local"
    urls = ["http://127.0.0.1:5001", "http://127.0.0.1:5002"]
    mutation.write_config(
        config, "spap/planners/safety.py", mutation.configured_timeout(config), urls
    )
    parsed = tomllib.loads(config.read_text())["cosmic-ray"]
    assert parsed["timeout"] == 123 and parsed["distributor"]["http"]["worker-urls"] == urls
    assert "--tests-of spap/planners/safety.py" in parsed["test-command"]


def _stale_session(tmp_path: Path, monkeypatch, kills: int) -> None:  # type: ignore[no-untyped-def]
    """A repository in ``tmp_path`` with one module (``spap/x/a.py``) and one test file, and the module's
    session in its ``.mutation/``: ``kills`` mutants killed, then interrupted, its tests changed since."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

    (tmp_path / "spap" / "x").mkdir(parents=True)
    (tmp_path / "spap" / "x" / "a.py").write_text("def f(x):\n    return x < 1 and x > -1\n")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_x.py").write_text("def test_x():\n    pass\n")
    work = tmp_path / ".mutation"
    work.mkdir()
    monkeypatch.setattr(mutation, "REPO", tmp_path)
    monkeypatch.setattr(mutation, "WORK", work)
    monkeypatch.setattr(mutation, "MODULES", {"spap/x/a.py": ("tests/test_x.py",)})
    session = _session(work, "spap.x.a")
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item in db.pending_work_items[:kills]:
            db.set_result(
                item.job_id,
                WorkResult(worker_outcome=WorkerOutcome.NORMAL, test_outcome=TestOutcome.KILLED),
            )
    (work / "spap.x.a.sha256").write_text("the sources before the tests changed")
    (work / "spap.x.a.module_sha256").write_text(mutation.module_hash("spap/x/a.py"))


def test_a_session_whose_tests_changed_since_is_kept_as_a_stale_result_of_the_same_module(
    tmp_path: Path, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """An interrupted run whose tests changed meanwhile loses nothing: its session is read as a stale result
    of its own sources (so the next run keeps its kills), unless the module itself changed."""
    _stale_session(tmp_path, monkeypatch, kills=1)
    kept = mutation.current_sessions({})["spap/x/a.py"]
    assert kept.sources_sha256 == "the sources before the tests changed"
    assert kept.killed == 1 and kept.pending >= 3
    (tmp_path / "spap" / "x" / "a.py").write_text("def f(x):\n    return x <= 1\n")
    assert mutation.current_sessions({}) == {}  # the module changed: its mutants are others


def test_a_run_after_the_tests_changed_keeps_an_interrupted_sessions_kills(
    tmp_path: Path, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """``make mutation`` after an interrupted run whose tests changed since starts from that session's
    outcomes (read as a stale result), not from the older recorded result, so the kills made before the
    interruption are kept and only its survivors and the rest run again."""
    _stale_session(tmp_path, monkeypatch, kills=2)
    monkeypatch.setattr(mutation, "REPORT", tmp_path / "mutation.md")
    monkeypatch.setattr(mutation, "RESULTS", tmp_path / "mutation.json")
    # what was recorded before the interrupted run began: nothing run yet
    older = mutation.module_result("spap/x/a.py", _session(tmp_path, "older"), "older", 0.0)
    monkeypatch.setattr(mutation, "load_results", lambda: {"spap/x/a.py": older})
    monkeypatch.setattr(mutation, "save_results", lambda results: None)
    started_from = []

    def run_module(module, fresh, say, previous, workers):  # type: ignore[no-untyped-def]
        started_from.append(previous)
        return previous

    monkeypatch.setattr(mutation, "run_module", run_module)
    mutation.main(["--module", "spap/x/a.py", "--jobs", "1"])
    assert older.killed == 0 and started_from[0].killed == 2
    assert started_from[0].sources_sha256 == "the sources before the tests changed"
