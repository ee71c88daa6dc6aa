"""The planners' compiled decisions in traffic against their plain numpy paths, bit for bit.

SPAP (``spap.planners.fused_traffic``): on random decisions of 1-4 vehicles, SafetyEval against every vehicle
(``traffic.safety_against_every_vehicle`` and ``combined_safety``) and the joint ExpectedReward
(``sampled_routes``, ``sample_starts``, ``joint_expected_reward``). In SUMO: the planner's every decision against
a SPAP whose traffic decision is the plain path drawing every vehicle's samples every step
(``tests.reference_traffic``), so the draws it skips (``traffic.draws_count``) are seen not to count. MPC: its
QPs' choices of branches (``qp_rows.traffic_choices``) on random decisions and every QP of its episodes in SUMO
against numpy's choices solved afresh (``tests.reference_traffic.reference_solve_in_traffic``).
"""

from __future__ import annotations

import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spap.planners.spap as spap_module
from spap.episode.simulate import make_context, simulate_episode
from spap.episode.worker import worker_simulator
from spap.planners.base import build_planner
from spap.planners.fused_traffic import FIRST, LAST, TERMINAL, traffic_rewards
from spap.planners.qp_rows import traffic_choices
from spap.planners.safety import SafetyEvaluator
from spap.planners.spap import skip_uniforms as skip
from spap.planners.traffic import (
    adapt_every_vehicle,
    combined_safety,
    compiled_traffic_safety,
    conflicts_of_every_vehicle,
    joint_expected_reward,
    route_edges,
    safety_against_every_vehicle,
    sample_starts,
    sampled_routes,
)
from spap.scenario.spec import sample_episode
from spap.scenario.state import State
from tests.conftest import typed
from tests.reference_traffic import (
    PlainTrafficSpap,
    reference_choices,
    reference_solve_in_traffic,
)
from tests.strategies import adapted_prediction
from tests.test_fused import DIVERGE_M, GRID, SCENARIO, STEPS, decisions

REWARD_STEPS = 10


@st.composite
def traffic_decisions(draw):  # type: ignore[no-untyped-def]
    """1-4 vehicles' views of one ego state, each with its adapted prediction, and each vehicle's draws:
    (R, N, 3) uniforms (R = A, or 1 shared) and (R, N) entry points."""
    n_k = draw(st.integers(1, 4))
    n_samples = draw(st.sampled_from([1, 7, 50]))
    rows = len(GRID) if draw(st.booleans()) else 1
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    views, adapted = [], []
    for _ in range(n_k):
        state, a, _ = draw(decisions())
        if views:
            state = state._replace(ego_v=views[0].ego_v)
        low = a.entry_low_m
        entries = low + rng.uniform(0, draw(st.floats(0, 60)), (rows, n_samples))
        views.append(state)
        adapted.append(adapted_prediction(draw, state, low, entries))
    uniforms = rng.random((n_k, rows, n_samples, 3))
    entries = np.stack(
        [a.entry_low_m + 40 * u[..., 0] for a, u in zip(adapted, uniforms)]
    )  # (K, R, N)
    return views, adapted, uniforms, entries


def _evaluator() -> SafetyEvaluator:
    return SafetyEvaluator(SCENARIO, GRID, STEPS, SCENARIO.min_gap_m, REWARD_STEPS)


@settings(max_examples=300, deadline=None)
@given(traffic_decisions())
def test_compiled_traffic_safety_is_the_numpy_path_bit_for_bit(decision) -> None:  # type: ignore[no-untyped-def]
    """Safe, MinGap, each plan's Q, each vehicle's last unsafe steps, path and window: as one SafetyEval per
    vehicle on shared rollouts combined with numpy."""
    views, adapted, _, _ = decision
    safety = _evaluator()
    got = compiled_traffic_safety(safety, views[0], views, adapted, DIVERGE_M)
    conflicts = got.conflicts
    ego, results = safety_against_every_vehicle(safety, views, adapted, DIVERGE_M)
    safe, min_gap = combined_safety(results)
    assert np.array_equal(got.safe, safe)
    assert np.array_equal(got.min_gap_m, min_gap)
    assert np.array_equal(got.plan_reward, ego.speeds_mps[:REWARD_STEPS].sum(axis=0))
    for k, r in enumerate(results):
        assert np.array_equal(got.last_bad[k, 0], r.last_bad_stay)
        assert np.array_equal(got.last_bad[k, 1], r.last_bad_exit)
        assert list(got.unsafe_routes[k]) == [r.last_bad_stay.any(), r.last_bad_exit.any()]
        assert np.array_equal(conflicts.paths_m[k], r.envelope.d_low_m)
        assert conflicts.windows[k] == r.window
    alone = conflicts_of_every_vehicle(safety, views, adapted, DIVERGE_M)
    assert alone.windows == conflicts.windows
    for field in ("paths_m", "steps", "s_speeds_mps"):
        assert np.array_equal(getattr(alone, field), getattr(conflicts, field))


@settings(max_examples=300, deadline=None)
@given(traffic_decisions())
def test_compiled_traffic_reward_is_the_numpy_path_bit_for_bit(decision) -> None:  # type: ignore[no-untyped-def]
    """Omega and each sample's Q of every action, every vehicle drawn that has a route with weight: as
    numpy's routes, starts and joint best rewards."""
    views, adapted, uniforms, entries = decision
    safety = _evaluator()
    got = compiled_traffic_safety(safety, views[0], views, adapted, DIVERGE_M)
    conflicts = got.conflicts
    ego, results = safety_against_every_vehicle(safety, views, adapted, DIVERGE_M)
    n_samples = uniforms.shape[2]
    shares = [route_edges(a) for a in adapted]
    drawn = np.array([e is not None for e in shares])  # every vehicle with a route of weight
    edges = np.array([np.zeros(3) if e is None else e for e in shares])
    uncertain = np.array([a.entry_is_uncertain for a in adapted])
    reward, values = traffic_rewards(
        got.plan_reward,
        got.last_bad,
        drawn,
        uniforms,
        edges,
        uncertain,
        entries,
        conflicts.paths_m,
        REWARD_STEPS,
    )
    routes, starts = [], []
    for a, r, u, e in zip(adapted, results, uniforms, entries):
        starts.append(
            sample_starts(r, e if a.entry_is_uncertain else None, n_samples, REWARD_STEPS)
        )
        routes.append(np.broadcast_to(sampled_routes(a, u[..., 2]), starts[-1].shape))
    expected_reward, expected_values = joint_expected_reward(
        ego, results, routes, starts, REWARD_STEPS
    )
    assert np.array_equal(values, expected_values)
    assert np.array_equal(reward, expected_reward)


MPC = build_planner(typed(overrides=["planner=mpc"]).planner, SCENARIO)


@settings(max_examples=300, deadline=None)
@given(traffic_decisions(), st.floats(0, 30))
def test_compiled_traffic_choices_are_numpys_choices_of_branches(decision, v0_mps: float) -> None:  # type: ignore[no-untyped-def]
    """MPC's QPs in traffic on random decisions: the same choices of branches, in the same order, with the same
    bounds over every row, as numpy's enumeration (contradictory and unverifiable choices left out)."""
    views, adapted, _, _ = decision
    views = [v._replace(ego_v=v0_mps) for v in views]
    conflicts = [MPC.fallback.conflict(v, a, DIVERGE_M) for v, a in zip(views, adapted)]
    if all(c.window.empty for c in conflicts):
        return
    lowers, uppers, choices = _choices(MPC, views[0], views, adapted, DIVERGE_M)
    reference = reference_choices(MPC.qp, views[0], conflicts)
    assert [tuple(c) for c in choices.tolist()] == [c for c, _, _ in reference]
    for lower, upper, (_, low, up) in zip(lowers, uppers, reference):
        assert np.array_equal(lower, low)
        assert np.array_equal(upper, up)


def test_without_draws_every_sample_is_the_best_plan_reward() -> None:
    """No vehicle drawn: each action's samples are its best plan reward, Omega their numpy mean."""
    plan_reward = np.array([[1.0, 3.0, 2.0], [0.1, 0.2, 0.7]])
    reward, values = traffic_rewards(
        plan_reward,
        np.ones((2, 2, 2, 3), np.int64),
        np.zeros(2, dtype=bool),
        np.zeros((2, 1, 5, 3)),
        np.zeros((2, 3)),
        np.zeros(2, dtype=bool),
        np.zeros((2, 1, 5)),
        np.zeros((2, 4)),
        2,
    )
    assert np.array_equal(values, np.array([[3.0] * 5, [0.7] * 5]))
    assert np.array_equal(reward, np.full((2, 5), [[3.0], [0.7]]).mean(axis=1))


@pytest.mark.sumo
@pytest.mark.parametrize(
    ("vehicles", "overrides"),
    [(3, []), (4, ["planner.samples_per_action=false"]), (2, ["planner=spap_agg"])],
)
def test_spaps_traffic_decisions_in_sumo_are_the_plain_paths_drawing_every_sample(
    vehicles: int, overrides: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every decision of SPAP's episodes in SUMO (safe, MinGap, Omega, the windows, the action) equals that of
    the plain path, which draws every vehicle's samples every step: the draws skipped never count."""
    cfg = typed(
        overrides=["planner=spap", "scenario=traffic", f"scenario.vehicles={vehicles}", *overrides]
    )
    compiled = build_planner(cfg.planner, cfg.scenario)
    plain = build_planner(cfg.planner, cfg.scenario)
    plain._plan_in_traffic = types.MethodType(PlainTrafficSpap._plan_in_traffic, plain)  # type: ignore[method-assign]
    skipped = []
    monkeypatch.setattr(
        spap_module, "skip_uniforms", lambda rng, count: (skipped.append(count), skip(rng, count))
    )
    simulator = worker_simulator("sumo", cfg.scenario, cfg.seed)  # the process's one libsumo
    checked = 0
    for episode in range(4):
        states: list[State] = []
        simulate_episode(
            cfg,
            episode,
            plain,
            simulator,
            on_step=lambda s, a, p, states=states: states.append(s),
        )
        spec = sample_episode(cfg.seed, episode, cfg.scenario, cfg.aggressiveness, cfg.stress)
        for planner in (compiled, plain):
            planner.reset(make_context(spec, planner, cfg.scenario, cfg.prediction))
        for state in states[:-1]:
            assert compiled._plan(state) == plain._plan(state)
            got, expected = compiled.last_decision, plain.last_decision
            for field in ("safe", "min_gap_m", "expected_reward", "window"):
                assert np.array_equal(
                    getattr(got.evaluation, field), getattr(expected.evaluation, field)
                )
            assert [w for _, w in got.traffic] == [w for _, w in expected.traffic]
            checked += 1
    assert checked > 4 * 100  # every step of four episodes
    assert len(skipped) > checked  # most vehicles' draws skipped: the comparison is not vacuous


@pytest.mark.sumo
@pytest.mark.parametrize(("vehicles", "planner"), [(4, "mpc"), (3, "mpc_agg")])
def test_mpcs_traffic_plans_in_sumo_are_the_numpy_choices_solved_afresh(
    vehicles: int, planner: str
) -> None:
    """At every step of MPC's episodes in SUMO, the plans of the compiled choices (``qp_rows.traffic_choices``,
    rows cached by their set) equal those of every choice built and solved with numpy, bit for bit."""
    cfg = typed(
        overrides=[f"planner={planner}", "scenario=traffic", f"scenario.vehicles={vehicles}"]
    )
    mpc = build_planner(cfg.planner, cfg.scenario)
    simulator = worker_simulator("sumo", cfg.scenario, cfg.seed)
    compared, several = 0, 0
    for episode in range(3):
        states: list[State] = []
        simulate_episode(
            cfg,
            episode,
            mpc,
            simulator,
            on_step=lambda s, a, p, states=states: states.append(s),
        )
        spec = sample_episode(cfg.seed, episode, cfg.scenario, cfg.aggressiveness, cfg.stress)
        mpc.reset(make_context(spec, mpc, cfg.scenario, cfg.prediction))
        last_accel = 0.0
        for state in states[:-1]:
            views, adapted = adapt_every_vehicle(mpc.trackers, state)
            diverge_m = mpc.tracker.prediction.diverge_m
            conflicts = [mpc.fallback.conflict(v, a, diverge_m) for v, a in zip(views, adapted)]
            got = mpc.qp.solve_in_traffic(
                state,
                conflicts_of_every_vehicle(mpc.fallback, views, adapted, diverge_m),
                lambda conflicts=conflicts: conflicts[0],
                last_accel,
            )
            expected = reference_solve_in_traffic(mpc.qp, state, conflicts, last_accel)
            if not all(c.window.empty for c in conflicts):
                lowers, uppers, choices = _choices(mpc, state, views, adapted, diverge_m)
                reference = reference_choices(mpc.qp, state, conflicts)
                assert [tuple(c) for c in choices.tolist()] == [c for c, _, _ in reference]
                assert np.array_equal(
                    lowers, np.array([low for _, low, _ in reference]).reshape(lowers.shape)
                )
                assert np.array_equal(
                    uppers, np.array([up for _, _, up in reference]).reshape(uppers.shape)
                )
            assert [(p.branch, p.cost, p.min_gap_m) for p in got] == [
                (p.branch, p.cost, p.min_gap_m) for p in expected
            ]
            assert all(np.array_equal(p.accels_mps2, q.accels_mps2) for p, q in zip(got, expected))
            compared += 1
            several += sum(not c.window.empty for c in conflicts) > 1
            last_accel = float(got[0].accels_mps2[0]) if got else last_accel
    assert compared > 3 * 100
    assert several > 0  # decisions whose QPs are choices over several vehicles' branches


def _choices(mpc, state, views, adapted, diverge_m):  # type: ignore[no-untyped-def]
    """``qp_rows.traffic_choices`` of one decision of ``mpc`` (as ``EgoQp.solve_in_traffic`` calls it)."""
    qp = mpc.qp
    conflicts = conflicts_of_every_vehicle(mpc.fallback, views, adapted, diverge_m)
    return traffic_choices(
        float(state.ego_v),
        float(state.ego_d),
        conflicts.paths_m,
        conflicts.steps[:, FIRST].copy(),
        conflicts.steps[:, LAST].copy(),
        conflicts.steps[:, TERMINAL] != 0,
        conflicts.s_speeds_mps,
        qp._tau_dt,
        *qp._bound_constants,
    )
