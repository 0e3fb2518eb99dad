"""Witness checks and Farkas certificates, on problems with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from hoverkit.feasibility.static.certificates import (
    build_farkas_lp,
    check_witness,
    farkas_certificate,
    farkas_value,
)

# two rotors whose moments about x oppose: u1 - u2 = 0 is the only zero-moment direction
MOMENT = np.array([[1.0, -1.0], [0.0, 0.0], [0.0, 0.0]])
FORCE = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])


def test_farkas_lp_is_built_without_a_solver():
    lp = build_farkas_lp(MOMENT, np.array([0.0, 0.0]), np.array([1.0, 1.0]))
    assert lp.c.tolist() == [0, 0, 0, -1, -1]
    assert lp.A_ub.shape == (4, 5) and np.allclose(lp.b_ub, 0)


@pytest.mark.parametrize("solver", ["highs", "clarabel"])
def test_certificate_for_disjoint_boxes(solver):
    """u1 in [2, 3], u2 in [0, 1]: u1 = u2 is impossible."""
    lo, hi = np.array([2.0, 0.0]), np.array([3.0, 1.0])
    y = farkas_certificate(MOMENT, lo, hi, solver=solver)
    assert y is not None and farkas_value(y, MOMENT, lo, hi) > 0
    for u in np.random.default_rng(0).uniform(lo, hi, size=(100, 2)):
        assert y @ (MOMENT @ u) > 0  # what the certificate claims, checked directly


@pytest.mark.parametrize("solver", ["highs", "clarabel"])
def test_no_certificate_when_feasible(solver):
    assert farkas_certificate(MOMENT, np.zeros(2), np.ones(2), solver=solver) is None


@pytest.mark.parametrize(
    ("u", "passed", "field"),
    [
        ([1.0, 1.0], True, None),
        ([1.2, 1.0], False, "moment_residual_nm"),
        ([1.5, 1.5], False, "force_error_n"),
        ([-0.5, 2.5], False, "bound_violation_n"),
    ],
)
def test_witness_check(u, passed, field):
    check = check_witness(
        np.array(u), FORCE, MOMENT, np.array([0.0, 0.0]), np.array([2.0, 2.0]), 2.0
    )
    assert check.passed is passed
    if field:
        assert getattr(check, field) > 1e-3
    assert check.to_dict()["tolerance"]["force_n"] == 1e-7
