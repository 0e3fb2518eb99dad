"""Witness checks and Farkas certificates, on problems with known answers."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from hoverkit import load_vehicle, static_hover
from hoverkit.feasibility.static import certificates, verdict
from hoverkit.feasibility.static.certificates import (
    check_witness,
    farkas_certificate,
    farkas_from_certificate,
    farkas_value,
    zero_moment_box_lp,
)
from hoverkit.numerics.solvers.solve import solve_lp
from hoverkit.numerics.tolerances import SOLVED_RTOL

# two rotors whose moments about x oppose: u1 - u2 = 0 is the only zero-moment direction
MOMENT = np.array([[1.0, -1.0], [0.0, 0.0], [0.0, 0.0]])
FORCE = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])


def brute_force_box_min(moment, y, lo, hi):
    """``min y^T F2 u`` over the box, by every one of its corners (a linear function's minimum
    over a box is at a corner)."""
    corners = itertools.product(*zip(lo, hi, strict=True))
    return min(float(y @ (moment @ np.array(u))) for u in corners)


def test_the_emptiness_lp_is_built_without_a_solver():
    lp = zero_moment_box_lp(MOMENT, np.array([0.0, 0.0]), np.array([1.0, 1.0]))
    assert lp.c.tolist() == [0, 0] and lp.E.shape == (3, 2) and not lp.e.any()
    assert lp.A_ub is None and lp.lower.tolist() == [0, 0] and lp.upper.tolist() == [1, 1]


@pytest.mark.parametrize("solver", ["highs", "clarabel"])
def test_the_certificate_is_the_emptiness_lps_own(solver):
    """y is the equality rows' part of the solver layer's checked certificate, |y|_inf = 1."""
    lo, hi = np.array([2.0, 0.0]), np.array([3.0, 1.0])
    sol = solve_lp(zero_moment_box_lp(MOMENT, lo, hi), solver=solver)
    assert sol.status == "infeasible" and sol.certificate is not None
    y = farkas_certificate(MOMENT, lo, hi, solver=solver)
    np.testing.assert_allclose(y, farkas_from_certificate(sol.certificate, MOMENT), atol=1e-12)
    assert np.max(np.abs(y)) == pytest.approx(1.0)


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


def test_static_verdict_takes_its_certificate_from_its_one_emptiness_lp(monkeypatch):
    """The collinear hexarotor without rotor 2 (Michieletto et al. Prop. 2): the certificate
    is the checked certificate of the one emptiness LP the verdict solves, a valid Farkas
    certificate (checked at every corner of H), and every other LP is a forced-rotor range LP
    of a rotor that certificate does not already rule out."""
    v = load_vehicle("collinear-hexarotor").without({2})
    lo, hi = np.array(v.hover_lower), np.array(v.hover_upper)
    solved = []

    def counted(problem, **kwargs):
        sol = solve_lp(problem, **kwargs)
        solved.append((problem, sol))
        return sol

    monkeypatch.setattr(certificates, "solve_lp", counted)
    monkeypatch.setattr(verdict, "solve_lp", counted)
    s = static_hover(v)
    assert s.reason == "thrust_bounds"
    cert = s.evidence["farkas_certificate"]
    y = np.array(cert["y"])
    emptiness = [sol for p, sol in solved if p.A_ub is None and not np.any(p.c)]
    assert len(emptiness) == 1 and emptiness[0].status == "infeasible"
    np.testing.assert_allclose(
        y, farkas_from_certificate(emptiness[0].certificate, v.moment_matrix)
    )
    assert (
        cert["value"] == pytest.approx(farkas_value(y, v.moment_matrix, lo, hi))
        and cert["value"] > 0
    )
    assert brute_force_box_min(v.moment_matrix, y, lo, hi) == pytest.approx(cert["value"])
    assert brute_force_box_min(v.moment_matrix, y, lo, hi) > 0
    # the range LPs: two per rotor that y does not prove empty with the rotor anywhere in U
    not_ruled_out = []
    for k in range(v.n):
        lo_k, hi_k = lo.copy(), hi.copy()
        lo_k[k], hi_k[k] = v.lower[k], v.upper[k]
        scale = max(1.0, float(np.abs(lo_k).max()), float(np.abs(hi_k).max()))
        if brute_force_box_min(v.moment_matrix, y, lo_k, hi_k) <= SOLVED_RTOL * scale:
            not_ruled_out.append(v.ids[k])
    assert len(solved) == 1 + 2 * len(not_ruled_out)
    assert set(s.evidence["forced_rotors"]) <= set(not_ruled_out)
    assert s.evidence["forced_rotors"] == {5: [0.0, 0.0]}


def test_no_emptiness_lp_when_the_walk_finds_zero_moment_inputs(monkeypatch):
    """A thrust_bounds verdict whose zero-moment inputs within H exist (a light hexarotor made
    too heavy) solves no LP for a certificate and reports the zero-moment forces instead."""
    v = load_vehicle("tilted-hexarotor")
    heavy = dataclasses.replace(v, mass=v.mass * 10)
    calls = []
    monkeypatch.setattr(certificates, "solve_lp", lambda *a, **k: calls.append(a))
    s = static_hover(heavy)
    assert s.reason == "thrust_bounds" and "farkas_certificate" not in s.evidence
    assert s.evidence["max_zero_moment_force_n"] < heavy.weight
    assert calls == []
