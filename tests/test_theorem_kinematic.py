"""Theorem 3.1 on the kinematic simulator (SUMO's ballistic update without SUMO): the fast tier's
check of the union set and SafetyEval, which mutation testing runs on every mutant of them. The
same cases run in SUMO in ``tests/test_theorem.py``."""

from __future__ import annotations

from hypothesis import given, settings

from tests.test_theorem import _check_mpc, _check_theorem, theorem_cases, traffic_theorem_cases


@settings(max_examples=30)
@given(theorem_cases())
def test_spap_and_greedy_never_unsafe_with_a_conservative_prediction(case) -> None:  # type: ignore[no-untyped-def]
    _check_theorem(case, simulator="kinematic")


@settings(max_examples=15)
@given(theorem_cases(with_speed_box=True))
def test_spap_and_greedy_never_unsafe_when_s_speed_is_uncertain(case) -> None:  # type: ignore[no-untyped-def]
    _check_theorem(case, simulator="kinematic")


@settings(max_examples=30)
@given(traffic_theorem_cases())
def test_spap_never_unsafe_in_traffic(case) -> None:  # type: ignore[no-untyped-def]
    _check_theorem(case, simulator="kinematic")


@settings(max_examples=20)
@given(traffic_theorem_cases())
def test_mpc_never_unsafe_in_traffic(case) -> None:  # type: ignore[no-untyped-def]
    _check_mpc(case, simulator="kinematic")
