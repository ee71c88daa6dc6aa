"""MPC's DAQP workspace (``spap.planners.daqp_workspace``): DAQP's C functions called from compiled code give
the bits of DAQP's own Python ``Model`` set up and updated the same way, in any order of solves."""

from __future__ import annotations

import daqp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spap.planners.daqp_workspace import (
    DAQP_SETUP_BOUND,
    EXIT_INFEASIBLE,
    WORKSPACE_BYTES,
    DaqpWorkspace,
)


def _model_cold_solve(
    hessian: np.ndarray, rows: np.ndarray, linear: np.ndarray, upper: np.ndarray, lower: np.ndarray
) -> tuple[np.ndarray, float, int]:
    """The same QP through ``daqp.Model``: set up as the workspace is, updated, solved from an empty working
    set; an update DAQP refuses (its negative flag) is the answer (a solve after it is not of this QP)."""
    n_bounds = upper.size
    model = daqp.Model()
    far = np.full(n_bounds, DAQP_SETUP_BOUND)
    model.setup(hessian, np.zeros(hessian.shape[0]), rows, far, -far, np.zeros(n_bounds, np.intc))
    refused = model.update(f=linear, bupper=upper, blower=lower, sense=np.zeros(n_bounds, np.intc))
    if refused < 0:
        return np.zeros(hessian.shape[0]), np.nan, int(refused)
    z, cost, flag, _ = model.solve()
    return np.asarray(z), float(cost), int(flag)


@st.composite
def qp_family(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, list[tuple[np.ndarray, ...]]]:
    """A positive definite H (n, n), rows (r, n) and several QPs on them: linear costs and bounds over the n
    simple bounds and the r rows, some infinite, some of them contradictory (lower > upper)."""
    n, r = draw(st.integers(1, 6)), draw(st.integers(0, 5))
    numbers = st.floats(-5.0, 5.0, allow_nan=False, allow_subnormal=False)
    factor = np.array(draw(st.lists(numbers, min_size=n * n, max_size=n * n))).reshape(n, n)
    hessian = factor @ factor.T + np.eye(n)
    rows = np.array(draw(st.lists(numbers, min_size=r * n, max_size=r * n))).reshape(r, n)
    problems = []
    for _ in range(draw(st.integers(1, 4))):
        linear = np.array(draw(st.lists(numbers, min_size=n, max_size=n)))
        centre = np.array(draw(st.lists(numbers, min_size=n + r, max_size=n + r)))
        width = np.array(draw(st.lists(st.floats(-0.5, 4.0), min_size=n + r, max_size=n + r)))
        lower, upper = centre - width, centre + width
        unbounded = np.array(draw(st.lists(st.booleans(), min_size=n + r, max_size=n + r)))
        lower[unbounded], upper[unbounded] = -np.inf, np.inf
        problems.append((linear, upper, lower))
    return hessian, rows, problems


@settings(max_examples=300)
@given(family=qp_family(), reverse=st.booleans())
def test_each_solve_gives_daqps_bits_of_a_fresh_set_up_in_any_order(
    family: tuple[np.ndarray, np.ndarray, list[tuple[np.ndarray, ...]]], reverse: bool
) -> None:
    """One workspace solving several QPs, in either order: each is what ``daqp.Model`` gives that QP just set
    up, bit for bit; a QP whose bounds contradict each other is infeasible and changes nothing after it."""
    hessian, rows, problems = family
    n = hessian.shape[0]
    workspace = DaqpWorkspace(hessian, rows, n)
    order = list(reversed(range(len(problems)))) if reverse else list(range(len(problems)))
    for k in order:
        linear, upper, lower = problems[k]
        z, cost, flag = workspace.solve(linear, upper, lower, np.arange(upper.size))
        if (lower > upper).any():
            assert flag == EXIT_INFEASIBLE and flag < 1  # MPC takes a flag >= 1 as solved
            continue
        want_z, want_cost, want_flag = _model_cold_solve(hessian, rows, linear, upper, lower)
        assert flag == want_flag
        if flag >= 1:
            assert np.array_equal(z, want_z) and cost == want_cost


def test_the_solved_rows_bounds_are_gathered_by_their_index() -> None:
    """``solve`` takes every bounded row's bounds and the solved rows' indices among them (MPC's
    ``WindowRows.solved_index``), not the solved rows' bounds."""
    hessian, rows = np.diag([2.0, 1.0]), np.array([[1.0, 1.0]])
    upper_all = np.array([9.0, 1.0, 9.0, 9.0, -0.5])  # rows 1 and 3 are not solved
    lower_all = np.array([-9.0, -1.0, -9.0, -9.0, -1.0])
    index = np.array([0, 2, 4])
    z, cost, flag = DaqpWorkspace(hessian, rows, 2).solve(
        np.array([1.0, -1.0]), upper_all, lower_all, index
    )
    want = _model_cold_solve(
        hessian, rows, np.array([1.0, -1.0]), upper_all[index], lower_all[index]
    )
    assert flag == want[2] == 1 and np.array_equal(z, want[0]) and cost == want[1]
    assert z.sum() <= -0.5 + 1e-9  # the solved row's upper bound binds


def test_a_qp_with_no_rows_is_its_simple_bounds() -> None:
    z, _, flag = DaqpWorkspace(np.eye(2), np.zeros((0, 2)), 2).solve(
        np.array([4.0, -4.0]), np.array([1.0, 1.0]), np.array([-1.0, -1.0]), np.arange(2)
    )
    assert flag >= 1 and np.array_equal(z, [-1.0, 1.0])


def test_a_qp_of_another_shape_is_refused() -> None:
    """The buffers DAQP reads hold this workspace's shape: a cost or a set of solved rows of another size
    would leave some stale or write past them."""
    workspace = DaqpWorkspace(np.eye(2), np.ones((1, 2)), 2)
    bounds = np.ones(3)
    with pytest.raises(ValueError, match="differ in number"):
        workspace.solve(np.ones(3), bounds, -bounds, np.arange(3))
    with pytest.raises(ValueError, match="differ in number"):
        workspace.solve(np.ones(2), bounds, -bounds, np.arange(2))
    assert workspace.solve(np.ones(2), bounds, -bounds, np.arange(3))[2] >= 1


def test_a_hessian_that_is_not_positive_definite_is_refused() -> None:
    with pytest.raises(RuntimeError, match="could not set up"):
        DaqpWorkspace(-np.eye(3), np.ones((1, 3)), 3)


def test_daqps_workspace_struct_fits_well_inside_its_buffer() -> None:
    """DAQP writes its workspace struct at the start of the buffer: after set-up and solves the last three
    quarters are still zero, so WORKSPACE_BYTES leaves room."""
    workspace = DaqpWorkspace(np.eye(4) * 3.0, np.ones((2, 4)), 4)
    for shift in (0.0, 1.0, -2.0):
        workspace.solve(np.full(4, shift), np.full(6, 2.0), np.full(6, -2.0), np.arange(6))
    assert not workspace._work[WORKSPACE_BYTES // 4 :].any()
    assert workspace._work[: WORKSPACE_BYTES // 4].any()
