"""Mutation testing of the safety-critical modules with cosmic-ray: ``make mutation`` (docs/mutation.md).

Each module is mutated in a copy of the repository of its own (``.mutation/trees/NAME``): cosmic-ray
writes every mutant into the file it tests, so modules mutated side by side, or a run interrupted
mid-mutant, never touch the checkout. Each mutant runs the fast tests that cover its module
(``MODULES``), stopping at the first failure. A session is kept per module and its sources' hash,
so an interrupted run goes on where it stopped and a changed module or test starts afresh.

A survivor either is a gap in the tests or a change that cannot alter any result; the second kind
is listed, with its reason, in ``tests/mutation_equivalent.yaml`` and left out of the score.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[2]
WORK = REPO / ".mutation"  # sessions, trees and per-module results (git-ignored)
EQUIVALENT = REPO / "tests" / "mutation_equivalent.yaml"
REPORT = REPO / "docs" / "mutation.md"
RESULTS = (
    REPO / "docs" / "mutation.json"
)  # each module's last result (with its sources' hash): the report's data
MIN_SCORE = 0.90  # [-] killed share of the non-equivalent mutants each module must reach

# module -> the fast tests that cover it (no SUMO processes, servers or installs), the likeliest
# to fail first; a FILE::TEST entry runs that test alone (a plain module's tests are seconds, not the
# compiled kernels' of the whole file)
CONTRACTS = "tests/test_contracts.py"
FUSED_TRAFFIC = "tests/test_fused_traffic.py"
INTERVALS = tuple(
    f"{CONTRACTS}::{name}"
    for name in (
        "test_the_wilson_interval_is_scipys",
        "test_the_t_interval_is_scipys",
        "test_an_interval_over_no_trials_or_one_value_is_undefined",
        "test_paired_columns_give_each_metrics_difference_and_interval",
        "test_a_wilson_interval_holds_its_rate",
        "test_a_t_interval_holds_its_mean",
    )
)
SUMMARIES = tuple(
    f"{CONTRACTS}::{name}"
    for name in (
        "test_a_summary_keeps_the_planners_in_the_order_they_ran_one_row_each",
        "test_a_summary_counts_the_episodes_that_bent_an_assumption",
        "test_a_summary_holds_each_estimate_inside_its_interval",
    )
)
MODULES: dict[str, tuple[str, ...]] = {
    "spap/planners/safety.py": (
        "tests/test_safety_boundaries.py",
        CONTRACTS,
        "tests/test_theorem_kinematic.py",
        "tests/test_spap.py",
        "tests/test_mpc.py",
        "tests/test_greedy.py",
        "tests/test_uncertain_speed.py",
        "tests/test_fused.py",
    ),
    "spap/planners/fused.py": (
        "tests/test_fused_boundaries.py",
        "tests/test_fused.py",
        CONTRACTS,
        "tests/test_spap.py",
        "tests/test_theorem_kinematic.py",
    ),
    "spap/planners/kernels.py": (
        "tests/test_kernels_boundaries.py",
        "tests/test_fused.py",
        "tests/test_spap.py",
        "tests/test_theorem_kinematic.py",
    ),
    "spap/planners/qp_rows.py": (
        "tests/test_qp_rows.py",
        "tests/test_fused.py",
        f"{FUSED_TRAFFIC}::test_compiled_traffic_choices_are_numpys_choices_of_branches",
        "tests/test_mpc.py",
        "tests/test_theorem_kinematic.py",
    ),
    "spap/planners/fused_traffic.py": (
        FUSED_TRAFFIC,
        "tests/test_theorem_kinematic.py",
    ),  # its SUMO tests aside
    "spap/planners/daqp_workspace.py": (
        "tests/test_daqp_workspace.py",
        "tests/test_mpc.py",
    ),
    "spap/prediction/adapt.py": (
        "tests/test_adapt_boundaries.py",
        "tests/test_prediction.py",
        CONTRACTS,
        "tests/test_fused.py",
        "tests/test_theorem_kinematic.py",
    ),
    "spap/scenario/state.py": (
        *(
            f"{CONTRACTS}::{name}"
            for name in (
                "test_a_gap_of_exactly_d_m_in_the_ego_lane_is_safe",
                "test_a_gap_below_d_m_in_the_ego_lane_is_unsafe",
                "test_any_gap_in_another_lane_is_safe",
                "test_the_gap_is_d_s_minus_d_e_positive_with_s_ahead",
            )
        ),
        "tests/test_traffic.py::test_eq6_is_against_every_vehicle",
        "tests/test_traffic.py::test_the_traces_eq6_over_arrays_is_each_states_eq6",
        "tests/test_idm.py",
        "tests/test_spap.py",
    ),
    "spap/scenario/spec.py": (
        *(
            f"{CONTRACTS}::{name}"
            for name in (
                "test_episode_k_of_seed_s_is_the_episode_every_published_run_used",
                "test_a_box_of_s_speed_parameters_draws_them_from_their_own_stream",
                "test_the_first_lane_change_point_is_s_start_plus_its_offset",
            )
        ),
        *(
            f"tests/test_stress.py::{name}"
            for name in (
                "test_no_stress_draws_the_same_episodes",
                "test_wider_lane_change_noise_stretches_the_same_draws",
                "test_q_a_beyond_its_range_comes_from_the_same_draw_and_agg_planners_are_told_it_clipped",
            )
        ),
        "tests/test_surrounding.py",
        "tests/test_prediction.py",
        *(
            f"tests/test_traffic.py::{name}"
            for name in (
                "test_vehicle_1_is_the_default_scenarios_s",
                "test_adding_a_vehicle_never_changes_the_others",
                "test_each_vehicle_draws_from_a_stream_of_its_own",
                "test_every_vehicle_draws_its_speed_law_from_the_scenarios_box",
                "test_placed_vehicles_keep_apart_and_route_3_reaches_the_ramp",
            )
        ),
    ),
    "spap/experiments/claims.py": ("tests/test_claims.py", *SUMMARIES),
    "spap/sweep/outputs.py": (*SUMMARIES, "tests/test_claims.py"),  # SCOPES: summaries
    "spap/sweep/stats.py": (*INTERVALS, *SUMMARIES, "tests/test_claims.py"),
}

# module -> the functions mutated (others: every function of the module); the rest of outputs.py
# writes files, which the SUMO tests of sweeps and resume cover
SCOPES: dict[str, tuple[str, ...]] = {"spap/sweep/outputs.py": ("summarise", "_counted")}

# The operators run (regular expressions over cosmic-ray's names): a wrong comparison or boundary,
# a swapped sign or operation, a flipped condition or constant, a loop not run. The rest of
# cosmic-ray's 170 (every operator into every other, bit operators, each number +-1) multiply the
# mutants about fivefold with changes mostly caught by the same tests.
OPERATORS = (
    r"core/ReplaceComparisonOperator_(Lt_LtE|LtE_Lt|Gt_GtE|GtE_Gt|Lt_GtE|GtE_Lt|Gt_LtE|LtE_Gt)$",
    r"core/ReplaceComparisonOperator_(Eq_NotEq|NotEq_Eq|Is_IsNot|IsNot_Is)$",
    r"core/ReplaceBinaryOperator_(Add_Sub|Sub_Add|Mul_Div|Div_Mul|Mul_Add|Add_Mul)$",
    r"core/ReplaceUnaryOperator_(USub_UAdd|Delete_Not)$",
    r"core/(ReplaceTrueWithFalse|ReplaceFalseWithTrue|ReplaceAndWithOr|ReplaceOrWithAnd)$",
    r"core/(ReplaceBreakWithContinue|ReplaceContinueWithBreak|ZeroIterationForLoop|AddNot)$",
)
NO_MUTATE = "pragma: no mutate"  # a line carrying this comment is not mutated (e.g. a log message)
HYPOTHESIS_SEED = 0  # the seed of the property tests' examples in every mutant's run
TIMEOUT_FACTOR = 4.0  # [-] a mutant's tests may take this many times the unmutated run
TIMEOUT_MIN_S = 60.0  # [s] and at least this long (a compile of the mutated kernels)
# compiled code runs with numba's bounds checks, so a mutant that reads or writes past an array's end fails
# with IndexError (as numpy would) instead of reading whatever memory lies there; such machine code is kept
# in a cache of its own (numba's cache key does not include the setting)
MUTANT_ENV = {"NUMBA_BOUNDSCHECK": "1"}
BOUNDSCHECKED_CACHE = ".numba-boundscheck"  # under the mutated tree


@dataclass(frozen=True)
class Survivor:
    """A mutant no test killed: where, which operator, and the source line before and after."""

    module: str
    operator: str
    line: int
    before: str
    after: str
    occurrence: int = -1  # cosmic-ray's index of it among its operator's mutants (-1: not recorded)

    def key(self) -> tuple[str, str, str, str]:
        """What identifies it across versions (line numbers move, the lines' text does not)."""
        return (self.module, self.operator, self.before.strip(), self.after.strip())


@dataclass
class ModuleResult:
    """One module's run: counts, survivors, the tests and how long it took."""

    module: str
    sources_sha256: str
    tests: list[str]
    mutants: int
    killed: int
    survived: int
    incompetent: int
    wall_time_s: float
    survivors: list[dict[str, Any]]
    finished_utc: str = ""
    timed_out: int = 0  # of the killed: their tests ran past the timeout (a loop made endless, or a busy machine)
    pending: int = 0  # mutants not run yet (an interrupted run)
    # each mutant run, "OPERATOR#OCCURRENCE" -> killed / timeout / survived / incompetent: what a run on
    # another machine resumes from (the sessions are local)
    outcomes: dict[str, str] = field(default_factory=dict)
    # the module's text alone (with the operators): the same mutants, whatever the tests
    module_sha256: str = ""
    # set when the killed mutants came from a run with fewer tests (the module unchanged), whose
    # survivors alone were run again: that run's date
    kills_from: str = ""

    def score(self, equivalent: set[tuple[str, str, str, str]]) -> tuple[float, int]:
        """Killed share of the mutants that are not listed as equivalent, and how many are."""
        listed = sum(Survivor(**s).key() in equivalent for s in self.survivors)
        competent = self.killed + self.survived - listed
        return (self.killed / competent if competent else 1.0), listed


def slug(module: str) -> str:
    return module.removesuffix(".py").replace("/", ".")


def sources_hash(module: str, tests: tuple[str, ...]) -> str:
    """The module's and its tests' text (with the shared test helpers): a change starts afresh."""
    files = dict.fromkeys(test.split("::")[0] for test in tests)  # a file once, however many tests
    paths = [
        module,
        *files,
        *sorted(str(p.relative_to(REPO)) for p in (REPO / "tests").glob("[!t]*.py")),
    ]
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.encode() + b"\0" + (REPO / path).read_bytes())
    digest.update(json.dumps([OPERATORS, SCOPES.get(module), list(tests)]).encode())
    if "@njit" in (REPO / module).read_text():  # the environment matters to compiled code only
        digest.update(json.dumps(MUTANT_ENV).encode())
    return digest.hexdigest()


def module_hash(module: str) -> str:
    """The module's text and the operators and scope it is mutated with: the same mutants while it holds."""
    digest = hashlib.sha256((REPO / module).read_bytes())
    digest.update(json.dumps([OPERATORS, SCOPES.get(module)]).encode())
    return digest.hexdigest()


def tracked_files() -> list[str]:
    """The repository's files as git tracks them (what a fresh clone has), published outputs aside."""
    listed = subprocess.run(
        ["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True
    ).stdout.decode()
    return [p for p in listed.split("\0") if p and not p.startswith("outputs/")]


def refresh_tree(tree: Path) -> None:
    """Copy the checkout's tracked files into ``tree`` (kept: its compiled caches)."""
    for path in tracked_files():
        source, target = REPO / path, tree / path
        if source.is_symlink():
            if target.is_symlink() or target.exists():
                target.unlink()
            target.parent.mkdir(parents=True, exist_ok=True)
            target.symlink_to(source.readlink())
        elif source.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)


def pytest_command(tests: tuple[str, ...]) -> list[str]:
    """The fast tests ``tests``, stopping at the first failure, hypothesis's examples the same for every
    mutant (a fixed seed), so a mutant is killed or not whatever order the mutants run in."""
    return [
        sys.executable,
        "-m",
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        f"--hypothesis-seed={HYPOTHESIS_SEED}",
        "-m",
        "not sumo and not slow",
        *tests,
    ]


def test_command(module: str) -> str:
    """What cosmic-ray runs on each mutant of ``module``: ``--tests-of`` (stale caches cleared, then its tests)."""
    return shlex.join([sys.executable, "-m", "spap.tools.mutation", "--tests-of", module])


def compiled_dependents(module: str, root: Path) -> list[Path]:
    """The files of compiled code (``@njit``) under ``root`` that import from ``module``, directly or through
    another such file. numba's on-disk cache checks only the file a function is defined in, so their cached
    machine code would keep ``module``'s unmutated functions and constants compiled in."""
    sources = {p: p.read_text() for p in (root / "spap").rglob("*.py")}
    compiled = {p for p, text in sources.items() if "@njit" in text}
    found: set[Path] = set()
    reached = [root / module]
    while reached:
        dotted = slug(str(reached.pop().relative_to(root)))
        for path in compiled - found - {root / module}:
            if f"from {dotted} import" in sources[path]:
                found.add(path)
                reached.append(path)
    return sorted(found)


def clear_stale_caches(module: str, root: Path) -> None:
    """Remove the numba cache files (``NAME.*.nbi``, ``.nbc``) of ``module``'s compiled dependents from the
    bounds-checked cache under ``root`` (numba names a source's folder there ``PARENT_HASH``)."""
    cache = root / BOUNDSCHECKED_CACHE
    for source in compiled_dependents(module, root):
        for cached in cache.glob(f"{source.parent.name}_*/{source.stem}.*.nb[ic]"):
            cached.unlink(missing_ok=True)


def run_tests_of(module: str, root: Path) -> int:
    """Clear the stale caches of ``module``'s compiled dependents in ``root``, then run its tests with
    ``MUTANT_ENV`` (compiled code bounds-checked, cached apart)."""
    clear_stale_caches(module, root)
    env = {**os.environ, **MUTANT_ENV, "NUMBA_CACHE_DIR": str(root / BOUNDSCHECKED_CACHE)}
    return subprocess.run(pytest_command(MODULES[module]), cwd=root, env=env).returncode


def _environment(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)  # the tree's spap, not the checkout's (an editable install)
    return env


def _cosmic_ray(tree: Path, *args: str) -> None:
    subprocess.run(
        [str(Path(sys.executable).parent / "cosmic-ray"), *args],
        cwd=tree,
        env=_environment(tree),
        check=True,
    )


def _skip_unrun(module: str, session: Path, tree: Path) -> None:
    """Mark mutants of operators not run, or on lines marked ``NO_MUTATE``, as skipped."""
    import re

    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    kept = re.compile("|".join(OPERATORS))
    scope = SCOPES.get(module)
    lines: dict[Path, list[str]] = {}
    with use_db(str(session), WorkDB.Mode.open) as db:
        skipped = []
        for item in db.pending_work_items:
            mutation = item.mutations[0]
            path = tree / mutation.module_path
            source = lines.setdefault(path, path.read_text().splitlines())
            marked = NO_MUTATE in source[mutation.start_pos[0] - 1]
            outside = scope is not None and mutation.definition_name not in scope
            if marked or outside or not kept.match(mutation.operator_name):
                skipped.append(item.job_id)
        db.set_multiple_results(
            skipped, WorkResult(output="not run", worker_outcome=WorkerOutcome.SKIPPED)
        )


def _counts(session: Path) -> dict[str, Any]:
    """Mutants run, by outcome, and the survivors (module, operator, line, before, after)."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    counts: dict[str, Any] = dict.fromkeys(
        ("mutants", "killed", "survived", "incompetent", "pending", "timed_out"), 0
    )
    survivors: list[Survivor] = []
    outcomes: dict[str, str] = {}
    with use_db(str(session), WorkDB.Mode.open) as db:
        counts["pending"] = len(db.pending_work_items)
        for item, result in db.completed_work_items:
            if result.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            counts["mutants"] += 1
            if result.test_outcome == TestOutcome.SURVIVED:
                counts["survived"] += 1
                survivors.append(_survivor(item.mutations[0], result.diff or ""))
                outcome = "survived"
            elif result.test_outcome == TestOutcome.KILLED:
                counts["killed"] += 1
                counts["timed_out"] += result.output == "timeout"
                outcome = "timeout" if result.output == "timeout" else "killed"
            else:
                counts["incompetent"] += 1
                outcome = "incompetent"
            outcomes[_mutant_key(item.mutations[0])] = outcome
        counts["mutants"] += counts["pending"]
    counts["survivors"] = sorted(survivors, key=lambda s: s.line)
    counts["outcomes"] = dict(sorted(outcomes.items()))
    return counts


def _mutant_key(mutation: Any) -> str:
    """A mutant's name that holds across sessions of the same sources: its operator and occurrence."""
    return f"{mutation.operator_name}#{mutation.occurrence}"


def _restore(session: Path, previous: ModuleResult, survivors_again: bool = False) -> int:
    """Mark the mutants ``previous`` ran (a run of the same sources, perhaps on another machine) with their
    recorded outcomes, so that only the others run; with ``survivors_again`` (the tests changed, the module
    did not), its survivors are left to run again. Returns how many were restored."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

    survivors = {(s["operator"], s.get("occurrence", -1)): s for s in previous.survivors}
    restored = 0
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item in db.pending_work_items:
            mutation = item.mutations[0]
            outcome = previous.outcomes.get(_mutant_key(mutation))
            if outcome is None or (survivors_again and outcome == "survived"):
                continue
            diff = None
            if outcome == "survived":
                survivor = survivors.get((mutation.operator_name, mutation.occurrence))
                if survivor is None:  # no line to show for it: run it again
                    continue
                diff = f"-{survivor['before']}\n+{survivor['after']}\n"
            test = {
                "survived": TestOutcome.SURVIVED,
                "incompetent": TestOutcome.INCOMPETENT,
            }.get(outcome, TestOutcome.KILLED)
            db.set_result(
                item.job_id,
                WorkResult(
                    worker_outcome=WorkerOutcome.NORMAL,
                    output="timeout" if outcome == "timeout" else "restored",
                    test_outcome=test,
                    diff=diff,
                ),
            )
            restored += 1
    return restored


def _survivor(mutation: Any, diff: str) -> Survivor:
    body = [line for line in diff.splitlines() if not line.startswith(("---", "+++", "@@"))]
    before = " / ".join(line[1:].strip() for line in body if line.startswith("-"))
    after = " / ".join(line[1:].strip() for line in body if line.startswith("+"))
    return Survivor(
        str(mutation.module_path),
        mutation.operator_name,
        mutation.start_pos[0],
        before,
        after,
        mutation.occurrence,
    )


def write_config(config: Path, module: str, timeout_s: float, worker_urls: list[str]) -> None:
    """cosmic-ray's config of ``module``'s session: its tests, their timeout, and where mutants run (this
    process, or the http workers at ``worker_urls``)."""
    distributor = (
        '[cosmic-ray.distributor]\nname = "http"\n'
        f"[cosmic-ray.distributor.http]\nworker-urls = {json.dumps(worker_urls)}\n"
        if worker_urls
        else '[cosmic-ray.distributor]\nname = "local"\n'
    )
    config.write_text(
        "[cosmic-ray]\n"
        f'module-path = "{module}"\n'
        f"timeout = {timeout_s:.0f}\n"
        "excluded-modules = []\n"
        f"test-command = {json.dumps(test_command(module))}\n" + distributor
    )


def configured_timeout(config: Path) -> float:
    """[s] The per-mutant timeout a session was made with (from its unmutated tests' time)."""
    import tomllib

    return float(tomllib.loads(config.read_text())["cosmic-ray"]["timeout"])


class WorkerPool:
    """``count`` cosmic-ray http workers for one module, each in a tree of its own (``trees/NAME``, then
    ``trees/NAME.w1`` ...: a worker mutates its tree's files in place), on free local ports; stopped on
    exit."""

    def __init__(self, name: str, count: int) -> None:
        self.trees = [WORK / "trees" / (name if i == 0 else f"{name}.w{i}") for i in range(count)]
        self.urls: list[str] = []
        self._processes: list[subprocess.Popen[bytes]] = []

    def __enter__(self) -> WorkerPool:
        import socket

        for tree in self.trees:
            tree.mkdir(parents=True, exist_ok=True)
            refresh_tree(tree)
            with socket.socket() as probe:
                probe.bind(("127.0.0.1", 0))
                port = probe.getsockname()[1]
            log = (tree / "http-worker.log").open("wb")
            self._processes.append(
                subprocess.Popen(
                    [
                        str(Path(sys.executable).parent / "cosmic-ray"),
                        "http-worker",
                        "--port",
                        str(port),
                    ],
                    cwd=tree,
                    env=_environment(tree),
                    stdout=log,
                    stderr=subprocess.STDOUT,
                )
            )
            self.urls.append(f"http://127.0.0.1:{port}")
            _wait_for_port(port, self._processes[-1])
        return self

    def __exit__(self, *exc: object) -> None:
        for process in self._processes:
            process.terminate()
        for process in self._processes:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()


def _wait_for_port(port: int, process: subprocess.Popen[bytes], timeout_s: float = 60.0) -> None:
    """Until a worker listens on ``port`` (SystemExit if it ends or does not within ``timeout_s``)."""
    import socket

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise SystemExit(f"mutation: an http worker ended at start (exit {process.returncode})")
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise SystemExit(f"mutation: no http worker listening on port {port} after {timeout_s:g} s")


def run_module(
    module: str,
    fresh: bool,
    say: Any,
    previous: ModuleResult | None = None,
    workers: int = 1,
) -> ModuleResult:
    """Mutate ``module`` in its own tree, run its tests on every mutant (on ``workers`` processes, each in a
    tree of its own), and return the counts. A new session starts from ``previous``'s outcomes when they
    are of the same sources (unless ``fresh``)."""
    tests = MODULES[module]
    digest = sources_hash(module, tests)
    name = slug(module)
    tree, session, config = WORK / "trees" / name, WORK / f"{name}.sqlite", WORK / f"{name}.toml"
    tree.mkdir(parents=True, exist_ok=True)
    refresh_tree(tree)
    stamp = WORK / f"{name}.sha256"  # the sources the session was made from
    elapsed = (
        WORK / f"{name}.elapsed_s"
    )  # [s] the session's time so far, interrupted parts included
    if fresh or not session.is_file() or not stamp.is_file() or stamp.read_text() != digest:
        session.unlink(missing_ok=True)
        started = time.monotonic()
        baseline = subprocess.run(
            shlex.split(test_command(module)),
            cwd=tree,
            env=_environment(tree),
            capture_output=True,
            text=True,
        )
        if baseline.returncode != 0:
            raise SystemExit(
                f"mutation: the tests of {module} fail without any mutant; fix them first:\n"
                + baseline.stdout[-2000:]
            )
        timeout = max(TIMEOUT_MIN_S, TIMEOUT_FACTOR * (time.monotonic() - started))
        write_config(config, module, timeout, [])
        _cosmic_ray(tree, "init", str(config), str(session))
        _skip_unrun(module, session, tree)
        stamp.write_text(digest)
        (WORK / f"{name}.module_sha256").write_text(module_hash(module))
        elapsed.unlink(missing_ok=True)
        same_module = previous is not None and previous.module_sha256 == module_hash(module)
        kills_from = WORK / f"{name}.kills_from"
        kills_from.unlink(missing_ok=True)
        if previous is not None and previous.sources_sha256 == digest and not fresh:
            restored = _restore(session, previous)
            elapsed.write_text(f"{previous.wall_time_s:.1f}")
            kills_from.write_text(previous.kills_from)
            say(
                f"{module}: {restored} mutants' outcomes taken from the recorded run of these sources"
            )
        elif previous is not None and same_module and not fresh:
            restored = _restore(session, previous, survivors_again=True)
            elapsed.write_text(
                f"{previous.wall_time_s:.1f}"
            )  # the wall time includes the kills' run
            kills_from.write_text(previous.kills_from or previous.finished_utc)
            say(
                f"{module}: its tests changed, the module did not: {restored} killed mutants kept from "
                f"{previous.finished_utc}, its survivors (and any not run yet) run (FRESH=true runs every mutant)"
            )
    started = time.monotonic()
    before_s = float(elapsed.read_text()) if elapsed.is_file() else 0.0  # an interrupted run's part
    done = threading.Event()

    def spent_s() -> float:
        return before_s + time.monotonic() - started

    def progress() -> None:
        while not done.wait(60.0):
            elapsed.write_text(f"{spent_s():.1f}")
            c = _counts(session)
            run = c["mutants"] - c["pending"]
            say(f"{module}: {run} of {c['mutants']} mutants run, {c['survived']} survived")

    watcher = threading.Thread(target=progress, daemon=True)
    watcher.start()
    pool = WorkerPool(name, workers) if workers > 1 else None
    try:
        with pool or contextlib.nullcontext():
            write_config(config, module, configured_timeout(config), pool.urls if pool else [])
            _cosmic_ray(tree, "exec", str(config), str(session))
    finally:
        done.set()
        elapsed.write_text(f"{spent_s():.1f}")
    spent = spent_s()
    result = module_result(module, session, digest, spent)
    return result


def load_equivalent(
    path: Path = EQUIVALENT,
) -> tuple[set[tuple[str, str, str, str]], list[dict[str, Any]]]:
    """The survivors listed as equivalent (each with its reason), as keys and as entries."""
    try:
        entries = yaml.safe_load(path.read_text()) or [] if path.is_file() else []
    except yaml.YAMLError as error:
        raise SystemExit(f"mutation: {path.name} is not valid YAML: {error}") from None
    for entry in entries:
        missing = {"module", "operator", "before", "after", "reason"} - set(entry)
        if missing:
            raise SystemExit(
                f"mutation: {path.name}: entry {entry} lacks {', '.join(sorted(missing))}"
            )
    keys = {(e["module"], e["operator"], e["before"].strip(), e["after"].strip()) for e in entries}
    return keys, entries


def module_result(module: str, session: Path, digest: str, wall_time_s: float) -> ModuleResult:
    """``module``'s result as its session holds it (counts, survivors, what is still pending)."""
    counts = _counts(session)
    return ModuleResult(
        module=module,
        sources_sha256=digest,
        tests=list(MODULES.get(module, ())),
        mutants=counts["mutants"],
        killed=counts["killed"],
        survived=counts["survived"],
        incompetent=counts["incompetent"],
        wall_time_s=round(wall_time_s, 1),
        survivors=[asdict(s) for s in counts["survivors"]],
        finished_utc=datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M"),
        timed_out=counts["timed_out"],
        pending=counts["pending"],
        outcomes=counts["outcomes"],
        module_sha256=module_hash(module) if (REPO / module).is_file() else "",
        kills_from=_read(WORK / f"{slug(module)}.kills_from"),
    )


def _read(path: Path) -> str:
    return path.read_text() if path.is_file() else ""


def current_sessions(recorded: dict[str, ModuleResult]) -> dict[str, ModuleResult]:
    """``recorded``, with each module's session read in (an interrupted run's progress included): a session of
    the current sources as the module's result; one whose tests changed since it began, of the same module,
    as a stale result of its own sources, when it has run at least what is recorded, so that the next run
    keeps its kills and runs its survivors and the rest again (nothing run is lost)."""
    out = dict(recorded)
    for module, tests in MODULES.items():
        name, digest = slug(module), sources_hash(module, tests)
        session, stamp = WORK / f"{name}.sqlite", WORK / f"{name}.sha256"
        if not (session.is_file() and stamp.is_file()):
            continue
        elapsed = WORK / f"{name}.elapsed_s"
        spent = float(elapsed.read_text()) if elapsed.is_file() else 0.0
        previous = recorded.get(module)
        if stamp.read_text() == digest:
            result = module_result(module, session, digest, spent)
            # a complete result, or one with nothing run since, keeps its date
            ran_since = result.pending and previous and previous.outcomes != result.outcomes
            if previous is not None and previous.sources_sha256 == digest and not ran_since:
                result.finished_utc = previous.finished_utc
            out[module] = result
            continue
        mutated = WORK / f"{name}.module_sha256"  # what the session mutates (its module's hash)
        if not mutated.is_file() or mutated.read_text() != module_hash(module):
            continue  # the module changed since, or the session does not say: its mutants may be others
        result = module_result(module, session, stamp.read_text(), spent)
        if previous is None or len(result.outcomes) >= len(previous.outcomes):
            out[module] = result
    return out


def load_results(path: Path = RESULTS) -> dict[str, ModuleResult]:
    """Each module's last recorded result."""
    data = json.loads(path.read_text()) if path.is_file() else {}
    return {module: ModuleResult(**entry) for module, entry in data.items()}


def save_results(results: dict[str, ModuleResult], path: Path = RESULTS) -> None:
    ordered = {m: asdict(results[m]) for m in MODULES if m in results}
    path.write_text(json.dumps(ordered, indent=1) + "\n")


def render(results: dict[str, ModuleResult], equivalent: set[tuple[str, str, str, str]]) -> str:
    """docs/mutation.md: the score per module (or why there is none), and every survivor not listed as
    equivalent."""
    lines = [
        "# Mutation testing: scores",
        "",
        "Generated by `make mutation` from `docs/mutation.json` (do not edit by hand); how it works and how "
        f"to run it: [testing](testing.md#mutation-testing). A module holds when at least {MIN_SCORE:.0%} of "
        "its mutants that are not listed as equivalent (`tests/mutation_equivalent.yaml`, each with its "
        "reason) are killed; the score of a run *in progress* is over the mutants run so far. A result is "
        "*stale* when the module or its tests changed since it was made.",
        "",
        "| module | mutants | killed | survived | equivalent | score | holds | wall time | run on |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    open_survivors: list[Survivor] = []
    for module, tests in MODULES.items():
        r = results.get(module)
        if r is None:
            lines.append(f"| `{module}` | not run yet | | | | | | | |")
            continue
        score, listed = r.score(equivalent)
        stale = r.sources_sha256 != sources_hash(module, tests)
        holds = (
            "stale"
            if stale
            else "in progress"
            if r.pending
            else ("yes" if score >= MIN_SCORE else "no")
        )
        mutants = f"{r.mutants - r.pending} of {r.mutants} run" if r.pending else str(r.mutants)
        killed = f"{r.killed} ({r.timed_out} timed out)" if r.timed_out else str(r.killed)
        lines.append(
            f"| `{module}` | {mutants} | {killed} | {r.survived} | {listed} | {score:.1%} | {holds} | "
            f"{r.wall_time_s / 60:.1f} min | {r.finished_utc}"
            + (f" (kills from {r.kills_from}, survivors again)" if r.kills_from else "")
            + " |"
        )
        if not stale:  # a stale result's survivors are of sources that changed since
            open_survivors += [
                Survivor(**s) for s in r.survivors if Survivor(**s).key() not in equivalent
            ]
    done = list(results.values())
    lines += [
        "",
        f"Modules with results: {len(done)} of {len(MODULES)}, "
        f"{sum(not r.pending for r in done)} of them complete; mutants killed: "
        f"{sum(r.killed for r in done)} of {sum(r.mutants - r.pending for r in done)} run.",
        "",
        "## Survivors not listed as equivalent",
        "",
        "Of the results that are not stale.",
        "",
    ]
    lines += [
        f"- `{s.module}:{s.line}` {s.operator}: `{s.before}` -> `{s.after}`" for s in open_survivors
    ] or ["- None."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="make mutation", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--module", action="append", choices=list(MODULES), help="only this module (repeatable)"
    )
    parser.add_argument(
        "--jobs", type=int, default=2, help="modules mutated side by side (processes)"
    )
    parser.add_argument(
        "--workers", type=int, default=1, help="processes running one module's mutants side by side"
    )
    parser.add_argument("--fresh", action="store_true", help="start every session afresh")
    parser.add_argument(
        "--report", action="store_true", help="only write docs/mutation.md from docs/mutation.json"
    )
    parser.add_argument(
        "--tests-of", choices=list(MODULES), help=argparse.SUPPRESS
    )  # one mutant's tests
    args = parser.parse_args(argv)
    if args.tests_of:
        return run_tests_of(args.tests_of, REPO)
    if args.report:
        current = current_sessions(load_results())
        save_results(current)
        REPORT.write_text(render(current, load_equivalent()[0]))
        print(f"mutation: wrote {REPORT.relative_to(REPO)}", file=sys.stderr)
        return 0
    if args.jobs < 1:
        parser.error(f"--jobs={args.jobs}: allowed: an integer >= 1")
    if args.workers < 1:
        parser.error(f"--workers={args.workers}: allowed: an integer >= 1")
    modules = args.module or list(MODULES)
    WORK.mkdir(exist_ok=True)
    lock = threading.Lock()

    def say(text: str) -> None:
        with lock:
            print(text, file=sys.stderr, flush=True)

    # plain Python first, smallest first: their results come in minutes; the compiled kernels' (each
    # mutant compiled again) in hours
    order = sorted(
        modules, key=lambda m: ("@njit" in (REPO / m).read_text(), (REPO / m).stat().st_size)
    )
    say(
        f"mutation: {len(order)} modules, {args.jobs} at a time; sessions in {WORK.relative_to(REPO)}/"
    )
    # an interrupted session counts as its module's result, a stale one too: its kills are kept
    recorded = current_sessions(load_results())
    lock_results = threading.Lock()

    def one(module: str) -> ModuleResult:
        previous = recorded.get(module)
        digest = sources_hash(module, MODULES[module])
        if (
            previous
            and previous.sources_sha256 == digest
            and not previous.pending
            and not args.fresh
        ):
            say(f"{module}: up to date ({previous.finished_utc}); FRESH=true runs it again")
            return previous
        result = run_module(module, args.fresh, say, previous, args.workers)
        with lock_results:  # recorded as each module finishes: an interrupted run keeps the others
            recorded[module] = result
            save_results(recorded)
        score, _ = result.score(load_equivalent()[0])
        say(f"{module}: {result.killed} of {result.mutants} killed, score {score:.1%}")
        return result

    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(one, order))
    equivalent, _ = load_equivalent()
    text = render(recorded, equivalent)
    REPORT.write_text(text)
    print(text)
    say(f"mutation: wrote {REPORT.relative_to(REPO)} and {RESULTS.relative_to(REPO)}")
    failing = [r.module for r in results if r.score(equivalent)[0] < MIN_SCORE]
    if failing:
        say(f"mutation: below {MIN_SCORE:.0%}: {', '.join(failing)}")
    return 1 if failing else 0


if __name__ == "__main__":
    raise SystemExit(main())
