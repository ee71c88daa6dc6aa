"""The planners' compiled decisions in traffic against their plain numpy paths, bit for bit.

SPAP (``spap.planners.fused_traffic``): on random decisions of 1-4 vehicles, SafetyEval against every vehicle
(``traffic.safety_against_every_vehicle`` and ``combined_safety``) and the joint ExpectedReward
(``sampled_routes``, ``sample_starts``, ``joint_expected_reward``). In SUMO: the planner's every decision against
a SPAP whose traffic decision is the plain path drawing every vehicle's samples every step
(``PlainTrafficSpap`` below), so the draws it skips (``traffic.draws_count``) are seen not to count. MPC: its
QPs' choices of branches (``qp_rows.traffic_choices``) on random decisions and every QP of its episodes in SUMO
against numpy's choices solved afresh (``reference_solve_in_traffic`` below).
"""

from __future__ import annotations

import itertools
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import spap.planners.spap as spap_module
from spap.episode.simulate import make_context, simulate_episode
from spap.episode.worker import worker_simulator
from spap.planners.base import build_planner
from spap.planners.fused_traffic import FIRST, LAST, ROWS_EXIT, TERMINAL, traffic_rewards
from spap.planners.mpc import BRANCHES, EgoQp, Plan, WindowRows
from spap.planners.qp_rows import traffic_choices
from spap.planners.safety import NO_CONFLICT_GAP_M, Conflict, SafetyEvaluator
from spap.planners.spap import Evaluation, SpapPlanner
from spap.planners.spap import skip_uniforms as skip
from spap.planners.traffic import (
    TrafficSafety,
    adapt_every_vehicle,
    best_rewards,
    combined_safety,
    compiled_traffic_safety,
    conflicts_of_every_vehicle,
    draws_count,
    joint_expected_reward,
    route_edges,
    safety_against_every_vehicle,
    sample_starts,
    sampled_routes,
)
from spap.prediction.adapt import AdaptedPrediction
from spap.scenario.spec import sample_episode
from spap.scenario.state import State
from tests.conftest import typed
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


def _assert_numpys_safety(
    views: list[State], adapted: list[AdaptedPrediction], diverge_m: float = DIVERGE_M
) -> TrafficSafety:
    """The compiled SafetyEval of one decision against every vehicle is numpy's, bit for bit, and so is each
    vehicle's conflict (``SafetyEvaluator.conflict``'s numbers); the compiled result."""
    safety = _evaluator()
    got = compiled_traffic_safety(safety, views[0], views, adapted, diverge_m)
    conflicts = got.conflicts
    ego, results = safety_against_every_vehicle(safety, views, adapted, diverge_m)
    safe, min_gap = combined_safety(results)
    assert np.array_equal(got.safe, safe)
    assert np.array_equal(got.min_gap_m, min_gap)
    assert np.array_equal(got.plan_reward, ego.speeds_mps[:REWARD_STEPS].sum(axis=0))
    for k, (r, view, a) in enumerate(zip(results, views, adapted)):
        assert np.array_equal(got.last_bad[k, 0], r.last_bad_stay)
        assert np.array_equal(got.last_bad[k, 1], r.last_bad_exit)
        assert list(got.unsafe_routes[k]) == [r.last_bad_stay.any(), r.last_bad_exit.any()]
        assert np.array_equal(conflicts.paths_m[k], r.envelope.d_low_m)
        assert conflicts.windows[k] == r.window
        c = safety.conflict(view, a, diverge_m)
        steps = conflicts.steps[k]
        assert (steps[FIRST], steps[LAST], steps[ROWS_EXIT]) == (c.first, c.last, c.rows_exit)
        assert bool(steps[TERMINAL]) == c.window.beyond_horizon
        assert tuple(conflicts.s_speeds_mps[k]) == (c.s_v_low_mps, c.s_v_high_mps)
    alone = conflicts_of_every_vehicle(safety, views, adapted, diverge_m)
    assert alone.windows == conflicts.windows
    for field in ("paths_m", "steps", "s_speeds_mps"):
        assert np.array_equal(getattr(alone, field), getattr(conflicts, field))
    return got


@settings(max_examples=300)
@given(traffic_decisions())
def test_compiled_traffic_safety_is_the_numpy_path_bit_for_bit(decision) -> None:  # type: ignore[no-untyped-def]
    """Safe, MinGap, each plan's Q, each vehicle's last unsafe steps, path, window and conflict numbers: as one
    SafetyEval per vehicle on shared rollouts combined with numpy."""
    views, adapted, _, _ = decision
    _assert_numpys_safety(views, adapted)


def _vehicle(
    ego_v_mps: float,
    ahead_m: float,
    v_mps: float,
    lane: int,
    routes: tuple[bool, bool, bool],
    entry_m: float,
) -> tuple[State, AdaptedPrediction]:
    """A decision's view of one vehicle ``ahead_m`` of an ego at 100 m and its adapted prediction (routes
    feasible as given, equally likely; the lowest entry point ``entry_m`` ahead of it)."""
    view = State(5, 100.0, ego_v_mps, 2, 100.0 + ahead_m, v_mps, lane, True)
    feasible = np.array(routes)
    adapted = AdaptedPrediction(
        probs=feasible / feasible.sum(),
        feasible=feasible,
        in_ego_lane=lane == 2,
        entry_low_m=np.nan if lane == 2 else view.s_d + entry_m,
        entry_high_m=np.nan if lane == 2 else view.s_d + entry_m + 10.0,
        consistent=True,
        first_change_m=None,
        previous_s_d_m=view.s_d - 2.5,
    )
    return view, adapted


def test_a_gap_of_exactly_the_threshold_is_unsafe() -> None:
    """A standing ego (at 0 m) braking in place, S ahead in its lane exactly delta_d_s (and the rounding
    margin) away at the window's closest step: MinGap equal to the threshold is unsafe (Alg. 2: unsafe iff
    MinGap <= it)."""
    safety = _evaluator()
    s_d = safety.limit_m - 0.01  # S's first step (from rest at its top acceleration) is 0.01 m
    for _ in range(
        64
    ):  # the start whose first step's gap is the threshold exactly, to the last bit
        view, adapted = _vehicle(0.0, 0.0, 0.0, 2, (False, True, False), 0.0)
        view = view._replace(ego_d=0.0, s_d=s_d)
        gap = safety.conflict(view, adapted, DIVERGE_M).envelope.d_low_m[1]
        if gap == safety.limit_m:
            break
        s_d = float(np.nextafter(s_d, np.inf if gap < safety.limit_m else -np.inf))
    assert gap == safety.limit_m
    got = _assert_numpys_safety([view], [adapted])
    assert not got.safe[0]  # a_min: the ego stays where it is, exactly at the threshold
    assert got.min_gap_m[0] == safety.limit_m


def test_a_window_past_the_horizon_is_judged_at_its_last_step() -> None:
    """A vehicle so slow it cannot reach its entry point within the horizon: its window (start past the
    horizon) is judged at the horizon's last step, whose clearance (under 100 m) is each plan's MinGap."""
    view, adapted = _vehicle(5.0, 10.0, 0.0, 0, (False, True, False), 200.0)
    got = _assert_numpys_safety([view], [adapted])
    window = got.conflicts.windows[0]
    assert window.start > window.steps and window.beyond_horizon
    assert (got.min_gap_m < NO_CONFLICT_GAP_M).any()


def test_a_ramp_reached_at_the_horizons_last_step_ends_the_window_inside_it() -> None:
    """Route 3 only, S's path reaching the diverge point exactly at the last step: its window stops at the
    horizon's end (the conflict does not go on past it)."""
    view, adapted = _vehicle(25.0, 30.0, 25.0, 0, (False, False, True), 5.0)
    safety = _evaluator()
    path = safety.conflict(view, adapted, DIVERGE_M).envelope.d_low_m
    got = _assert_numpys_safety([view], [adapted], diverge_m=float(path[-1]))
    assert got.conflicts.windows[0].stop == STEPS and not got.conflicts.windows[0].beyond_horizon


def test_ahead_of_a_vehicle_at_its_top_speed_and_behind_another_at_theirs_is_safe() -> None:
    """Between S 20 m behind and a vehicle 30 m ahead, all three at v_d: only holding v_d keeps clear of both
    after the horizon (ahead of S no slower than its fastest speed, behind the other no faster than its
    slowest: equal speeds count as safe)."""
    v_d = SCENARIO.desired_speed
    behind = _vehicle(v_d, -20.0, v_d, 2, (False, True, False), 0.0)
    ahead = _vehicle(v_d, 30.0, v_d, 2, (False, True, False), 0.0)
    got = _assert_numpys_safety([behind[0], ahead[0]], [behind[1], ahead[1]])
    assert got.safe[list(GRID).index(0.0)]


def _assert_numpys_reward(
    views: list[State],
    adapted: list[AdaptedPrediction],
    uniforms: np.ndarray,
    entries: np.ndarray,
    undrawn: tuple[int, ...] = (),
) -> np.ndarray:
    """The compiled Omega and each sample's Q of one decision, every vehicle drawn that has a route with
    weight but those ``undrawn`` (their samples route 1's), are numpy's routes, starts and joint best rewards,
    bit for bit; the samples' Q (A, N)."""
    safety = _evaluator()
    got = compiled_traffic_safety(safety, views[0], views, adapted, DIVERGE_M)
    ego, results = safety_against_every_vehicle(safety, views, adapted, DIVERGE_M)
    n_samples = uniforms.shape[2]
    shares = [route_edges(a) for a in adapted]
    drawn = np.array([e is not None and k not in undrawn for k, e in enumerate(shares)])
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
        got.conflicts.paths_m,
        REWARD_STEPS,
    )
    routes, starts = [], []
    for a, r, u, e in zip(adapted, results, uniforms, entries):
        starts.append(
            sample_starts(r, e if a.entry_is_uncertain else None, n_samples, REWARD_STEPS)
        )
        routes.append(np.broadcast_to(sampled_routes(a, u[..., 2]), starts[-1].shape))
    for k in undrawn:
        routes[k] = np.zeros_like(routes[k])
    expected_reward, expected_values = joint_expected_reward(
        ego, results, routes, starts, REWARD_STEPS
    )
    assert np.array_equal(values, expected_values)
    assert np.array_equal(reward, expected_reward)
    return values


@settings(max_examples=300)
@given(traffic_decisions())
def test_compiled_traffic_reward_is_the_numpy_path_bit_for_bit(decision) -> None:  # type: ignore[no-untyped-def]
    """Omega and each sample's Q of every action, every vehicle drawn that has a route with weight: as
    numpy's routes, starts and joint best rewards."""
    _assert_numpys_reward(*decision)


def test_a_vehicle_entering_within_the_reward_horizon_costs_the_samples_it_enters_early() -> None:
    """A vehicle beside the ego about to enter its lane, its entry point uncertain: the samples that enter
    early cut some plans' Q, the late ones do not, each sample's Q as numpy's (its start step counted from 1)."""
    view, adapted = _vehicle(25.0, 3.0, 25.0, 1, (False, True, False), 5.0)
    rng = np.random.default_rng(7)
    uniforms = rng.random((1, len(GRID), 50, 3))
    entries = adapted.entry_low_m + 40.0 * uniforms[..., 0]
    values = _assert_numpys_reward([view], [adapted], uniforms, entries)
    assert adapted.entry_is_uncertain
    assert (values.min(axis=1) < values.max(axis=1)).any()  # the samples' entries decide


def test_a_vehicle_without_draws_leaves_the_others_samples_as_they_are() -> None:
    """A vehicle without draws ahead of one entering: its samples are route 1's, and the entering vehicle's
    samples count for every action, as numpy's with the first vehicle's routes all route 1."""
    far = _vehicle(25.0, 80.0, 25.0, 1, (False, True, False), 5.0)
    entering = _vehicle(25.0, 3.0, 25.0, 1, (False, True, False), 5.0)
    rng = np.random.default_rng(11)
    uniforms = rng.random((2, len(GRID), 50, 3))
    entries = np.stack(
        [a.entry_low_m + 40.0 * u[..., 0] for (_, a), u in zip((far, entering), uniforms)]
    )
    values = _assert_numpys_reward(
        [far[0], entering[0]], [far[1], entering[1]], uniforms, entries, undrawn=(0,)
    )
    assert (values.min(axis=1) < values.max(axis=1)).any()


def test_a_route_draw_on_an_edge_takes_the_next_route() -> None:
    """A route draw equal to an edge of p''s cumulative shares takes the route above it (numpy's searchsorted,
    side="right"): a draw of exactly 0.5 between two equally likely routes is route 2's."""
    view, adapted = _vehicle(25.0, 3.0, 25.0, 1, (True, True, False), 5.0)
    edges = route_edges(adapted)
    assert edges is not None and edges[0] == 0.5
    uniforms = np.random.default_rng(3).random((1, len(GRID), 50, 3))
    uniforms[..., 2] = edges[0]
    entries = adapted.entry_low_m + 40.0 * uniforms[..., 0]
    values = _assert_numpys_reward([view], [adapted], uniforms, entries)
    assert (
        values.min(axis=1) < values.max(axis=1)
    ).any()  # route 2's entries decide: none is route 1's


SHARES = st.lists(
    st.floats(0.0, 1.0) | st.sampled_from([0.0, 1e-300, 1.0 / 3.0]), min_size=3, max_size=3
)
ROUTES = st.lists(st.booleans(), min_size=3, max_size=3)


def _with_shares(probs: list[float], feasible: list[bool]) -> AdaptedPrediction:
    return AdaptedPrediction(
        np.array(probs), np.array(feasible), False, 300.0, 400.0, True, None, 250.0
    )


@settings(max_examples=400)
@given(probs=SHARES, feasible=ROUTES)
def test_route_edges_are_numpys_cumulative_shares_bit_for_bit(
    probs: list[float], feasible: list[bool]
) -> None:
    """The edges in Python floats equal numpy's where, sum and cumsum; None exactly when nothing has weight."""
    weights = np.where(np.array(feasible), np.array(probs), 0.0)
    edges = route_edges(_with_shares(probs, feasible))
    if weights.sum() <= 0:
        assert edges is None
    else:
        assert edges is not None and edges.tolist() == (np.cumsum(weights) / weights.sum()).tolist()


@settings(max_examples=400)
@given(probs=SHARES, feasible=ROUTES, unsafe=st.lists(st.booleans(), min_size=2, max_size=2))
def test_a_vehicles_draws_count_only_with_an_unsafe_route_that_has_weight(
    probs: list[float], feasible: list[bool], unsafe: list[bool]
) -> None:
    """With the entry known (S in the ego's lane), draws count iff route 2 or 3 is feasible, has weight and
    some plan is unsafe against it (numpy's reading of the same arrays)."""
    adapted = _with_shares(probs, feasible)._replace(in_ego_lane=True)
    weighs = [bool(unsafe[r] and feasible[r + 1] and probs[r + 1] != 0) for r in range(2)]
    assert draws_count(None, adapted, np.array(unsafe), 0.0) is any(weighs)  # type: ignore[arg-type]


def test_each_samples_q_is_the_best_plan_reward_clear_of_it_in_any_order_of_rewards() -> None:
    """The joint reward's follow-ups ranked by plan reward, not by their order in the grid: rewards that do not
    rise with the follow-up give numpy's ranking (stable argsort of -Q) and its best clear Q."""
    plan_reward = np.array([[14.0, 11.0, 12.5, 10.0], [10.0, 12.0, 12.0, 11.0]])
    last_bad = np.zeros((1, 2, 2, 4), np.int64)
    last_bad[0, 0] = [[3, 0, 5, 0], [0, 2, 0, 4]]  # route 2's last unsafe steps
    starts = np.array([1, 3, 4, 6] * 2)  # each sample's entry step
    s_path = np.linspace(0.0, 100.0, 11)
    entries = (s_path[starts - 1] - 1e-9)[None, None, :]  # entering at those steps
    uniforms = np.full((1, 1, 8, 3), 0.5)
    reward, values = traffic_rewards(
        plan_reward,
        last_bad,
        np.ones(1, dtype=bool),
        uniforms,
        np.array([[0.0, 1.0, 1.0]]),  # route 2 only
        np.ones(1, dtype=bool),
        entries,
        s_path[None, :],
        10,
    )
    order = np.argsort(-plan_reward, axis=1, kind="stable")
    routes = np.ones((1, 2, 8), np.int64)
    expected = best_rewards(
        plan_reward, order, last_bad, routes, np.broadcast_to(starts, (1, 2, 8)).copy()
    )
    assert np.array_equal(values, expected)
    assert np.array_equal(reward, expected.mean(axis=1))
    assert values[0].tolist() == [11.0, 11.0, 14.0, 14.0] * 2


MPC = build_planner(typed(overrides=["planner=mpc"]).planner, SCENARIO)


@settings(max_examples=300)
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


# The plain references: the traffic decisions with numpy


class PlainTrafficSpap(SpapPlanner):
    """SPAP whose traffic decision is the numpy path over every vehicle's (H, A, F) rollouts."""

    def _plan_in_traffic(self, state: State) -> float:
        views, adapted = adapt_every_vehicle(self.trackers, state)
        uniforms = [rng.random(out=u) for rng, u in zip(self.rngs, self._traffic_uniforms)]
        ego, results = safety_against_every_vehicle(
            self.evaluator.safety, views, adapted, self.tracker.prediction.diverge_m
        )
        safe, min_gap = combined_safety(results)
        steps = self.evaluator.reward_steps
        shape = (len(self.actions),) if self.config.samples_per_action else ()
        routes, starts = [], []
        for tracker, a, r, u in zip(self.trackers, adapted, results, uniforms):
            u = u.reshape(*shape, self.config.n_samples, 3)
            entries = tracker.sample_entry_points(a, u[..., :2]) if a.entry_is_uncertain else None
            starts.append(sample_starts(r, entries, self.config.n_samples, steps))
            routes.append(np.broadcast_to(sampled_routes(a, u[..., 2]), starts[-1].shape))
        reward, per_sample = joint_expected_reward(ego, results, routes, starts, steps)
        result = Evaluation(
            self.actions, safe, min_gap, reward / steps, results[0].window, per_sample / steps
        )
        return self._choose(
            result, adapted[0], tuple((a, r.window) for a, r in zip(adapted[1:], results[1:]))
        )


def reference_choices(
    qp: EgoQp, state: State, conflicts: list[Conflict]
) -> list[tuple[tuple[int, ...], np.ndarray, np.ndarray]]:
    """MPC's QPs in traffic with numpy: for each choice of branches of the vehicles whose window meets the
    horizon (``itertools.product`` order), every row's lower and upper bounds, each meeting vehicle's branch
    bounds intersected; the choices with a branch that cannot pass verification or contradictory bounds left
    out."""
    per_vehicle = []
    for conflict in (c for c in conflicts if not c.window.empty):
        steps, (lower, upper, viable) = qp._conflict_bounds(state, conflict)
        full = [
            (qp._full(lower[b], steps, -np.inf), qp._full(upper[b], steps, np.inf))
            for b in range(len(BRANCHES))
        ]
        per_vehicle.append((full, viable))
    out = []
    for choice in itertools.product(range(len(BRANCHES)), repeat=len(per_vehicle)):
        if not all(viable[b] for (_, viable), b in zip(per_vehicle, choice)):
            continue
        lower = np.max([full[b][0] for (full, _), b in zip(per_vehicle, choice)], axis=0)
        upper = np.min([full[b][1] for (full, _), b in zip(per_vehicle, choice)], axis=0)
        if not np.any(lower > upper):
            out.append((choice, lower, upper))
    return out


def reference_solve_in_traffic(
    qp: EgoQp, state: State, conflicts: list[Conflict], last_accel: float
) -> list[Plan]:
    """``EgoQp.solve_in_traffic`` with numpy: every choice of ``reference_choices`` solved afresh."""
    if all(c.window.empty for c in conflicts):
        return qp.solve(state, conflicts[0], last_accel)
    h, nb = qp.steps, qp.blocks.shape[1]
    linear = qp._linear(state.ego_v, last_accel)
    plans = []
    for choice, lower, upper in reference_choices(qp, state, conflicts):
        on = nb + h + np.flatnonzero(np.isfinite(lower[nb + h :]) | np.isfinite(upper[nb + h :]))
        bounded = np.concatenate([np.arange(nb + h), on])
        positions = qp.position_rows[on - nb - h]
        rows = WindowRows(
            np.ascontiguousarray(np.vstack([qp.speed_rows, positions])),
            np.ascontiguousarray(np.vstack([qp.speed_rows[qp._speed_kinks], positions])),
            np.concatenate([np.arange(nb), nb + qp._speed_kinks, on]),
        )
        branch = ", ".join(BRANCHES[b] for b in choice)
        solved = qp._solve_branch(branch, linear, lower, upper, rows, (1, 0))
        plan = (
            None
            if solved is None
            else qp._verified(solved, rows, lower[bounded], upper[bounded], branch)
        )
        if plan is not None:
            plans.append(plan)
    return sorted(plans, key=lambda p: p.cost)
