"""DAQP set up once for one QP's Hessian and rows; each QP of that shape solved from a cold start in one
compiled call (MPC's QPs between decisions with the same conflict window, ``spap.planners.mpc``).

DAQP's Python ``Model`` wraps the same three C functions (``setup_daqp``, ``daqp_update_ldp``,
``daqp_solve``), but its wrapper costs about 5 us a solve, three times DAQP's own time on MPC's QPs. Here the
C structs live in numpy buffers and ``_cold_solve`` gathers the solved rows' bounds into them, calls DAQP's C
functions at their addresses (ctypes only finds those and sets the QP up) and reads the result, all in
compiled code: the same C code on the same numbers gives the same bits as ``daqp.Model``
(``tests/test_daqp_workspace.py``). The struct layouts are DAQP 0.11's (``pyproject.toml`` pins 0.11); its
Python extension module holds the C library and exports these functions.

Between solves only the linear cost and the bounds change, so DAQP keeps its factorisation of H and the rows
it scaled by it; every solve starts from an empty working set (``sense`` all zero), so no solve depends on the
one before. That holds for bounds that do not contradict each other (lower <= upper): DAQP refuses others in
its update, keeping part of them, so a QP with such bounds is reported infeasible without reaching DAQP (MPC's
viability check leaves none for DAQP).
"""

from __future__ import annotations

import ctypes
import weakref
from ctypes import POINTER, c_double, c_int, c_void_p
from typing import Any

import daqp
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

DAQP_SETUP_BOUND = 1e30  # bounds of the set-up problem only: every solve replaces them
# DAQP's update flags (its constants.h): the linear cost, the bounds, the constraint states
_UPDATE_COST, _UPDATE_BOUNDS, _UPDATE_SENSE = 4, 8, 16
EXIT_INFEASIBLE = -1  # DAQP's exit flag of an infeasible QP
# [bytes] zeroed room for DAQP's workspace struct, far above its size (a test checks the tail stays zero)
WORKSPACE_BYTES = 4096
# [bytes] zeros after each struct we lay out: room to spare, read by nothing DAQP 0.11 has
_STRUCT_PADDING_BYTES = 256


class _Problem(ctypes.Structure):
    """DAQP's ``DAQPProblem``: min 0.5 x'Hx + f'x s.t. blower <= [x_1..ms; A x] <= bupper."""

    _fields_ = [
        ("n", c_int),
        ("m", c_int),
        ("ms", c_int),
        ("H", POINTER(c_double)),
        ("f", POINTER(c_double)),
        ("A", POINTER(c_double)),
        ("bupper", POINTER(c_double)),
        ("blower", POINTER(c_double)),
        ("sense", POINTER(c_int)),
        ("break_points", POINTER(c_int)),
        ("nh", c_int),
        ("problem_type", c_int),
    ]


class _Result(ctypes.Structure):
    """DAQP's ``DAQPResult``."""

    _fields_ = [
        ("x", POINTER(c_double)),
        ("lam", POINTER(c_double)),
        ("fval", c_double),
        ("soft_slack", c_double),
        ("exitflag", c_int),
        ("iter", c_int),
        ("nodes", c_int),
        ("solve_time", c_double),
        ("setup_time", c_double),
    ]


def _c_library() -> ctypes.CDLL:
    """DAQP's C functions, with their signatures."""
    lib = ctypes.CDLL(daqp.__file__)
    lib.setup_daqp.argtypes = [c_void_p, c_void_p, POINTER(c_double)]
    lib.setup_daqp.restype = c_int
    lib.daqp_update_ldp.argtypes = [c_int, c_void_p, c_void_p]
    lib.daqp_update_ldp.restype = c_int
    lib.daqp_solve.argtypes = [c_void_p, c_void_p]
    lib.daqp_solve.restype = None
    for name in ("free_daqp_workspace", "free_daqp_ldp"):
        getattr(lib, name).argtypes = [c_void_p]
        getattr(lib, name).restype = None
    return lib


def _address(function: Any) -> int:
    """A C function's address in this process."""
    address = ctypes.cast(function, c_void_p).value
    if address is None:
        raise RuntimeError(f"DAQP's {function.__name__} has no address")
    return address


_LIB = _c_library()
# this process's addresses of the two functions every solve calls (compiled code gets them as arguments, so
# that it can be cached: the library may load elsewhere in another process)
_UPDATE_LDP_AT, _SOLVE_AT = _address(_LIB.daqp_update_ldp), _address(_LIB.daqp_solve)
# where the result's cost and exit flag sit in its buffer, as float64 and int32 indices
_FVAL_AT = _Result.fval.offset // 8
_EXITFLAG_AT = _Result.exitflag.offset // 4


def _struct_buffer(struct: type[ctypes.Structure]) -> np.ndarray:
    """A zeroed numpy buffer for one ``struct`` and its padding, a whole number of float64s long."""
    size = ctypes.sizeof(struct) + _STRUCT_PADDING_BYTES
    return np.zeros(-(-size // 8) * 8, dtype=np.uint8)


def _pointer(array: np.ndarray, kind: type) -> object:
    return array.ctypes.data_as(POINTER(kind))


class DaqpWorkspace:
    """DAQP set up for one QP's Hessian (n, n) and rows (m - n_simple, n); ``solve`` gives each QP of that shape
    from a cold start. The first ``n_simple`` bounds are simple bounds on z (DAQP's convention)."""

    def __init__(self, hessian: np.ndarray, rows: np.ndarray, n_simple: int) -> None:
        n, m = hessian.shape[0], n_simple + rows.shape[0]
        # DAQP reads these through the problem struct's pointers: they live as long as this workspace
        self._hessian = np.array(hessian, dtype=float, order="C")
        self._rows = np.array(rows, dtype=float, order="C")
        self._linear = np.zeros(n)
        self._upper = np.full(m, DAQP_SETUP_BOUND)
        self._lower = np.full(m, -DAQP_SETUP_BOUND)
        # no constraint active: each update copies it into DAQP's own working set, which DAQP alone writes
        self._sense = np.zeros(m, dtype=np.intc)
        self._x, self._lam = np.zeros(n), np.zeros(m)
        problem = _Problem(
            n,
            m,
            n_simple,
            _pointer(self._hessian, c_double),
            _pointer(self._linear, c_double),
            _pointer(self._rows, c_double) if rows.shape[0] else None,
            _pointer(self._upper, c_double),
            _pointer(self._lower, c_double),
            _pointer(self._sense, c_int),
            None,
            0,
            0,
        )
        self._problem = _struct_buffer(_Problem)
        ctypes.memmove(self._problem.ctypes.data, ctypes.addressof(problem), ctypes.sizeof(problem))
        result = _Result(_pointer(self._x, c_double), _pointer(self._lam, c_double))
        self._result = _struct_buffer(_Result)
        ctypes.memmove(self._result.ctypes.data, ctypes.addressof(result), ctypes.sizeof(result))
        self._result_f64, self._result_i32 = (
            self._result.view(np.float64),
            self._result.view(np.int32),
        )
        self._work = np.zeros(WORKSPACE_BYTES, dtype=np.uint8)
        setup_s = c_double(0.0)
        set_up = _LIB.setup_daqp(self._problem.ctypes.data, self._work.ctypes.data, setup_s)
        if set_up < 0:
            raise RuntimeError(f"DAQP could not set up the QP (exit flag {set_up})")
        weakref.finalize(self, _free, self._work)

    def solve(
        self, linear: np.ndarray, upper: np.ndarray, lower: np.ndarray, index: np.ndarray
    ) -> tuple[np.ndarray, float, int]:
        """(z, 0.5 z'Hz + q'z, DAQP's exit flag) of the QP with linear cost ``linear`` and bounds
        ``upper[index]``, ``lower[index]`` (the solved rows' out of every bounded row's)."""
        return _cold_solve(
            _UPDATE_LDP_AT,
            _SOLVE_AT,
            self._work,
            self._problem,
            self._result_f64,
            self._result_i32,
            self._linear,
            self._upper,
            self._lower,
            self._x,
            linear,
            upper,
            lower,
            index,
        )


def _free(work: np.ndarray) -> None:
    """Free what DAQP allocated in ``work`` (as ``daqp.Model`` does when it goes)."""
    _LIB.free_daqp_workspace(work.ctypes.data)
    _LIB.free_daqp_ldp(work.ctypes.data)


@intrinsic
def _update_ldp(typingctx, function_at, mask, work_at, problem_at):
    """``int daqp_update_ldp(int mask, DAQPWorkspace* work, DAQPProblem* qp)`` at address ``function_at``."""
    signature = types.int32(types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        function_at, mask, work_at, problem_at = args
        pointer = ir.IntType(8).as_pointer()
        function_type = ir.FunctionType(ir.IntType(32), [ir.IntType(32), pointer, pointer])
        function = builder.inttoptr(function_at, function_type.as_pointer())
        return builder.call(
            function,
            [
                builder.trunc(mask, ir.IntType(32)),
                builder.inttoptr(work_at, pointer),
                builder.inttoptr(problem_at, pointer),
            ],
        )

    return signature, codegen


@intrinsic
def _solve(typingctx, function_at, result_at, work_at):
    """``void daqp_solve(DAQPResult* res, DAQPWorkspace* work)`` at address ``function_at``."""
    signature = types.none(types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        function_at, result_at, work_at = args
        pointer = ir.IntType(8).as_pointer()
        function_type = ir.FunctionType(ir.VoidType(), [pointer, pointer])
        function = builder.inttoptr(function_at, function_type.as_pointer())
        builder.call(
            function, [builder.inttoptr(result_at, pointer), builder.inttoptr(work_at, pointer)]
        )
        return context.get_dummy_value()

    return signature, codegen


@njit(cache=True)
def _cold_solve(
    update_ldp_at: int,
    solve_at: int,
    work: np.ndarray,
    problem: np.ndarray,
    result_f64: np.ndarray,
    result_i32: np.ndarray,
    linear_buffer: np.ndarray,
    upper_buffer: np.ndarray,
    lower_buffer: np.ndarray,
    x: np.ndarray,
    linear: np.ndarray,
    upper: np.ndarray,
    lower: np.ndarray,
    index: np.ndarray,
) -> tuple[np.ndarray, float, int]:
    """Copy the QP's numbers into the problem's buffers, refresh DAQP's scaled data, solve from an empty
    working set and read (z, cost, exit flag)."""
    if linear.shape[0] != linear_buffer.shape[0] or index.shape[0] != upper_buffer.shape[0]:
        raise ValueError("the QP's cost or solved rows differ in number from the workspace's")
    for i in range(linear.shape[0]):
        linear_buffer[i] = linear[i]
    contradictory = False
    for i in range(index.shape[0]):
        upper_buffer[i] = upper[index[i]]
        lower_buffer[i] = lower[index[i]]
        contradictory = contradictory or lower_buffer[i] > upper_buffer[i]
    # DAQP refuses such bounds in its update and keeps part of the refused data for the next solve (and a
    # solve after a refused update reports the QP solved): it never sees them, and the QP is infeasible
    if contradictory:
        return np.zeros_like(x), np.nan, EXIT_INFEASIBLE
    flag: int = _update_ldp(  # type: ignore[call-arg]
        update_ldp_at,
        _UPDATE_COST | _UPDATE_BOUNDS | _UPDATE_SENSE,
        work.ctypes.data,
        problem.ctypes.data,
    )
    if flag < 0:
        return np.zeros_like(x), np.nan, flag
    _solve(solve_at, result_f64.ctypes.data, work.ctypes.data)
    return x.copy(), result_f64[_FVAL_AT], result_i32[_EXITFLAG_AT]
