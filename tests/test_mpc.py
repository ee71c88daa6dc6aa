"""MPC: every solved plan respects every constraint; the fallback path; the planner in SUMO."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from spap.planners.base import EpisodeContext, build_planner
from spap.planners.mpc import BRANCHES, EgoQp, blocking_matrix
from spap.planners.rollout import action_grid, s_trajectory
from spap.planners.safety import SafetyEvaluator
from spap.prediction.adapt import AdaptedPrediction
from spap.prediction.gaps import GapDistribution
from spap.prediction.model import Prediction
from spap.scenario.state import State
from spap.sim.dynamics import ballistic_step, bounded_accel
from tests.conftest import typed

CFG = typed(overrides=["planner=mpc"])
SCENARIO, CONFIG = CFG.scenario, CFG.planner
STEPS = int(round(CONFIG.horizon_s / SCENARIO.step_s))
DIVERGE_M = 350.0


def _conflict(state: State, adapted: AdaptedPrediction):  # type: ignore[no-untyped-def]
    """The union set MPC plans against (its fallback's SafetyEvaluator builds it)."""
    grid = action_grid(SCENARIO.ego_accel_min_mps2, SCENARIO.ego_accel_max_mps2, 0.5)
    return SafetyEvaluator(SCENARIO, grid, STEPS, CONFIG.safety_threshold_m).conflict(
        state, adapted, DIVERGE_M
    )


def _adapted(feasible: list[bool], in_lane: bool, entry_low: float) -> AdaptedPrediction:
    feasible_arr = np.array(feasible)
    return AdaptedPrediction(
        probs=feasible_arr / feasible_arr.sum(),
        feasible=feasible_arr,
        in_ego_lane=in_lane,
        entry_low_m=entry_low,
        entry_high_m=entry_low + 40.0,
        consistent=True,
        first_change_m=None,
        previous_s_d_m=0.0,
    )


def _simulate(state: State, accels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d, v, ds, vs = state.ego_d, state.ego_v, [], []
    for a in accels:
        assert SCENARIO.ego_accel_min_mps2 - 1e-6 <= a <= SCENARIO.ego_accel_max_mps2 + 1e-6
        applied = bounded_accel(v, float(a), SCENARIO.step_s, SCENARIO.speed_limit_mps)
        assert applied == pytest.approx(a, abs=1e-4)  # the plan itself keeps 0 <= v <= v_max
        d, v = ballistic_step(d, v, applied, SCENARIO.step_s)
        ds.append(d)
        vs.append(v)
    return np.array(ds), np.array(vs)


CASES = {
    # S in lane 1, 15 m ahead, may enter the ego's lane at any moment and stay (routes 2, 3).
    "S merging just ahead": (
        State(0, 100.0, 26.0, 2, 115.0, 24.0, 1, True),
        [False, True, True],
        False,
        115.0,
    ),
    # S already in the ego's lane 20 m ahead, route 3 only: it leaves by the ramp at 350 m.
    "S exiting": (
        State(0, 300.0, 25.0, 2, 320.0, 24.0, 2, True),
        [False, False, True],
        True,
        np.nan,
    ),
    # S in lane 1 and only route 1 is left: no conflict at all.
    "S staying in lane 1": (
        State(0, 100.0, 25.0, 2, 105.0, 25.0, 1, True),
        [True, False, False],
        False,
        np.nan,
    ),
}


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
@pytest.mark.parametrize("name", list(CASES))
def test_every_solved_plan_respects_every_constraint(name: str, solver: str) -> None:
    state, feasible, in_lane, entry = CASES[name]
    qp = EgoQp(STEPS, SCENARIO, dataclasses.replace(CONFIG, qp_solver=solver))
    s_d, _ = s_trajectory(state.s_d, state.s_v, SCENARIO, STEPS)
    conflict = _conflict(state, _adapted(feasible, in_lane, entry))
    window = conflict.window
    plans = qp.solve(state, conflict, last_accel=0.0)
    assert plans, "a feasible plan exists in every hand-built case"
    for plan in plans:
        ego_d, ego_v = _simulate(state, plan.accels_mps2)
        assert np.all(ego_v >= -1e-6) and np.all(ego_v <= SCENARIO.speed_limit_mps + 1e-6)
        if window.empty:
            assert plan.min_gap_m == np.inf
            continue
        steps = np.arange(
            min(window.start, STEPS), (STEPS if window.beyond_horizon else window.stop - 1) + 1
        )
        gaps = s_d[steps] - ego_d[steps - 1]
        sign = 1.0 if plan.branch == "behind" else -1.0
        assert np.all(sign * gaps >= CONFIG.safety_threshold_m + 0.5 * CONFIG.margin_m), (
            plan.branch,
            gaps.min(),
        )
        # the clearance the recording shows is the plan's own, measured on the simulated path
        assert plan.min_gap_m == pytest.approx((sign * gaps).min(), abs=1e-6)
    if name == "S exiting":  # free after the exit: the plan speeds up once S is on the ramp
        assert window.stop <= STEPS and plans[0].accels_mps2[window.stop :].max() > 0
    if name == "S staying in lane 1":  # unconstrained: head for the speed limit at once
        assert plans[0].accels_mps2[0] > 0


@settings(max_examples=60)
@example(
    27.5, 27.5, 27.5, 1, [False, True, True], 0.0
)  # costs 0.00195 and 0.00211: OSQP's eps near zero
@given(
    st.floats(-30, 80),
    st.floats(15, 30),
    st.floats(12, 28),
    st.sampled_from([1, 2]),
    st.sampled_from(
        [[False, True, True], [False, True, False], [False, False, True], [True, True, True]]
    ),
    st.floats(0, 60),
)
def test_daqp_and_osqp_find_the_same_plans(
    gap_m: float, ego_v: float, s_v: float, s_lane: int, feasible: list[bool], entry_ahead_m: float
) -> None:
    """Two different QP methods (dual active set, ADMM) on the same QP: the same cost within OSQP's
    tolerance, and where both find both branches and their costs are apart, the same best branch."""
    in_lane = s_lane == 2
    if in_lane:
        feasible = [False, *feasible[1:]] if any(feasible[1:]) else [False, True, False]
    state = State(0, 100.0, ego_v, 2, 100.0 + gap_m, s_v, s_lane, True)
    conflict = _conflict(state, _adapted(feasible, in_lane, state.s_d + entry_ahead_m))
    plans = {
        solver: EgoQp(STEPS, SCENARIO, dataclasses.replace(CONFIG, qp_solver=solver)).solve(
            state, conflict, last_accel=0.0
        )
        for solver in ("daqp", "osqp")
    }
    costs = {solver: {plan.branch: plan.cost for plan in found} for solver, found in plans.items()}
    both = set(costs["daqp"]) & set(costs["osqp"])
    # a case where neither finds a plan has nothing to compare (the health check counts these)
    assume(both)
    for branch in both:
        # OSQP: within its eps (eps_abs = 1e-4 on the residuals: near a cost of zero, the absolute bound decides)
        assert costs["daqp"][branch] == pytest.approx(costs["osqp"][branch], rel=5e-3, abs=5e-4)
    if (
        set(costs["daqp"]) == set(costs["osqp"]) == set(BRANCHES)
        and abs(np.diff(list(costs["daqp"].values()))[0]) > 0.1
    ):
        # (a branch only one finds is on feasibility's edge)
        assert plans["daqp"][0].branch == plans["osqp"][0].branch


def test_blocking_matrix_holds_accelerations_over_blocks() -> None:
    blocks = blocking_matrix(11, 5)
    assert blocks.shape == (11, 3)
    np.testing.assert_array_equal(
        blocks @ np.array([1.0, 2.0, 3.0]), [1, 2, 2, 2, 2, 2, 3, 3, 3, 3, 3]
    )


def test_no_feasible_plan_falls_back_to_the_safest_action_and_records_it() -> None:
    """S already in the ego's lane 3 m ahead: every plan violates d_m, so the QP has no solution."""
    planner = build_planner(CONFIG, SCENARIO)
    prediction = Prediction(
        np.array([0.0, 1.0, 0.0]), GapDistribution(40.0, 0.0, 10.0), 0.0, DIVERGE_M
    )
    planner.reset(EpisodeContext(seed=0, episode=0, prediction=prediction))
    accel = planner.plan(State(0, 100.0, 25.0, 2, 103.0, 20.0, 2, True))
    assert planner.fallback_steps == 1 and planner.diagnostics.fallback
    assert accel == SCENARIO.ego_accel_min_mps2  # the largest worst-case gap: brake hardest


@pytest.mark.sumo
def test_mpc_rows_safe_and_between_idm3_and_spap_on_the_same_episodes(table1_run: Path) -> None:
    """On the shared Table I run's 40 episodes (the same for every planner)."""
    episodes = pd.read_parquet(table1_run / "episodes.parquet")
    by = {
        name: group.set_index("episode").sort_index() for name, group in episodes.groupby("planner")
    }
    mpc, mpc_agg, idm3, spap = by["MPC"], by["MPC+agg"], by["IDM3"], by["SPAP"]
    assert mpc["safe"].all() and mpc_agg["safe"].all()
    for other in (idm3, spap):
        assert (mpc.index == other.index).all() and (mpc["route"] == other["route"]).all()
    assert mpc["average_speed"].mean() > idm3["average_speed"].mean() + 1.0
    assert mpc_agg["average_speed"].mean() >= mpc["average_speed"].mean()
    # the paper's Table I relation
    assert spap["average_speed"].mean() > mpc_agg["average_speed"].mean()


def _window_qps(name: str, last_accels: list[float]):  # type: ignore[no-untyped-def]
    """(rows, [(linear, upper, lower)] of the behind branch, bounds over every bounded row) of hand-built case
    ``name`` for several last accelerations and ego speeds: QPs with the same rows, as consecutive decisions with
    one window meet them."""
    qp = EgoQp(STEPS, SCENARIO, CONFIG)
    state, feasible, in_lane, entry = CASES[name]
    problems = []
    for last_accel in last_accels:
        for ego_v in (state.ego_v - 1.0, state.ego_v):
            moved = state._replace(ego_v=ego_v)
            conflict = _conflict(moved, _adapted(feasible, in_lane, entry))
            steps, (lower, upper, _) = qp._conflict_bounds(moved, conflict)
            rows = qp._window_rows(steps)
            linear = qp._linear(ego_v, last_accel)
            problems.append((linear, upper[0], lower[0]))
    return qp, rows, problems


@pytest.mark.parametrize("name", list(CASES))
def test_a_cold_started_daqp_workspace_solves_each_qp_as_if_it_were_the_first(name: str) -> None:
    """MPC keeps one DAQP workspace per conflict window: a QP's solution must not depend on which QPs that
    workspace solved before (bit for bit, in any order), and must be DAQP's optimum of that QP (a fresh
    ``daqp.solve``, which refactorises, agrees to solver precision)."""
    import daqp

    from spap.planners.daqp_workspace import DaqpWorkspace

    qp, rows, problems = _window_qps(name, [-3.0, 0.0, 1.5])
    index, nb = rows.solved_index, qp.blocks.shape[1]
    first = [DaqpWorkspace(qp._dense_hessian, rows.solved, nb).solve(*p, index) for p in problems]
    for order in (range(len(problems)), reversed(range(len(problems))), [2, 0, 5, 1, 4, 3]):
        shared = DaqpWorkspace(qp._dense_hessian, rows.solved, nb)
        for k in order:
            z, cost, flag = shared.solve(*problems[k], index)
            assert np.array_equal(z, first[k][0]) and cost == first[k][1] and flag == first[k][2]
    for (linear, upper, lower), (z, cost, flag) in zip(problems, first):
        fresh_z, fresh_cost, fresh_flag, _ = daqp.solve(
            qp._dense_hessian, linear, rows.solved, upper[index], lower[index]
        )
        assert flag == fresh_flag
        if flag >= 1:
            np.testing.assert_allclose(z, fresh_z, rtol=0, atol=1e-8)
            assert cost == pytest.approx(fresh_cost, rel=1e-9, abs=1e-9)
