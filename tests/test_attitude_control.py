"""Reduced attitude linearisation (27), controllability and LQR (Mueller & D'Andrea Sec. 4-5, 7).

The hover states used here are the closed forms (so these tests do not depend on the solver):
two opposing propellers failed (eq. 59-61) and the bispinner's pure spin about z_B.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hoverkit.alloc import OptionError, SolverError, load_vehicle
from hoverkit.feasibility.relaxed.attitude import (
    STATE_NAMES,
    analyze_attitude,
    build_attitude_model,
    control_frame,
    controllability,
    lqr_weights,
    solve_lqr,
)

DATA = Path(__file__).parent / "data" / "relaxed"
KF, KTAU, IP, L = 6.41e-6, 1.1e-7, 1.5e-5, 0.17


def opposing_failed(**overrides):
    """Hummingbird with 2 and 4 failed, with the closed-form hover (59)-(61)."""
    v = load_vehicle("hummingbird")
    if overrides:
        v = replace(v, **overrides)
    v = v.without({2, 4})
    kd_zz = v.body_drag[2][2]
    r_bar = math.sqrt(KTAU * v.weight / (KF * kd_zz))
    return v, (0.0, 0.0, r_bar), {1: v.weight / 2, 3: v.weight / 2}


def test_control_frame_takes_n_to_e3():
    for n in ([0, 0, 1], [0.1, 0.2, 0.97], [0.5, -0.5, 0.1], [0, 0, -1]):
        c = control_frame(n)
        assert np.allclose(c @ c.T, np.eye(3)) and np.linalg.det(c) == pytest.approx(1.0)
        assert np.allclose(c @ (np.array(n) / np.linalg.norm(n)), [0, 0, 1])
    assert np.allclose(control_frame([0, 0, 1]), np.eye(3))


def test_closed_form_62_to_66():
    """Eq. (62)-(66) for two opposing propellers failed, u = (f1 - f3)/2 (here u = f1 - f_bar
    with rotor 3 balancing, eq. 25-26: the same input).  B is (0, 0, 0, -2l/I_xx, 0): with
    propeller 1 on +x a positive u pitches about -y (the paper's (57) writes the opposite
    sign for l k_f (Omega_1^2 - Omega_3^2); the sign does not change controllability)."""
    v, omega, f = opposing_failed()
    m = build_attitude_model(v, omega, f)
    ixx, izz = 2.7e-3, 5.2e-3
    kxx, kzz = 0.7e-4, 1.4e-4
    r = omega[2]
    mg = v.weight
    a12 = math.sqrt(2 * mg) * IP / (math.sqrt(KF) * ixx) + (ixx - izz) * r / ixx
    expected = np.array(
        [
            [0, r, 0, -1, 0],
            [-r, 0, 1, 0, 0],
            [0, 0, -kxx * r / ixx, a12, 0],
            [0, 0, -a12, -kxx * r / ixx, 0],
            [0, 0, 0, 0, -2 * kzz * r / izz],
        ]
    )
    assert np.allclose(m.a, expected, rtol=1e-9, atol=1e-9)
    assert np.allclose(m.b[:, 0], [0, 0, 0, -2 * L / ixx, 0], rtol=1e-9, atol=1e-9)
    assert m.input_ids == (1,) and m.balancing_id == 3
    assert m.omega_n == pytest.approx(r)


def test_two_opposing_failed_yaw_rate_uncontrollable_but_stable():
    """Sec. 5.3: stabilisable, controllable except the angular velocity about z_B."""
    v, omega, f = opposing_failed()
    res = analyze_attitude(v, omega, f)
    assert res.verdict == "stabilizable" and res.stabilizable and not res.controllable
    assert res.controllable_rank == 4
    (mode,) = res.uncontrollable_modes
    assert mode.states == ("alpha3",) and mode.stable
    assert mode.eigenvalue.real == pytest.approx(-2 * 1.4e-4 * omega[2] / 5.2e-3)
    assert res.closed_loop_stable


def test_condition_67_makes_the_roll_rate_uncontrollable():
    """(67): I_P sqrt(2 K_d,zz) = (I_zz - I_xx) sqrt(k_tau) -> a12 = 0, p uncontrollable."""
    ixx, kzz = 2.7e-3, 1.4e-4
    izz = ixx + IP * math.sqrt(2 * kzz) / math.sqrt(KTAU)
    v, omega, f = opposing_failed(inertia=[ixx, ixx, izz])
    res = analyze_attitude(v, omega, f)
    assert res.controllable_rank == 3
    assert {m.states for m in res.uncontrollable_modes} == {("alpha1",), ("alpha3",)}
    assert res.stabilizable  # K_d,xx > 0 damps p


def test_conditions_68_69_leave_two_undamped_uncontrollable_modes():
    """(68)-(69): K_d,xx = 0 and I_P sqrt(2 K_d,zz) = (I_zz - 2 I_xx) sqrt(k_tau): the modes
    p + a12 eta1 and eta2 are uncontrollable (and, undamped, not stabilisable)."""
    ixx, kzz = 2.7e-3, 1.4e-4
    izz = 2 * ixx + IP * math.sqrt(2 * kzz) / math.sqrt(KTAU)
    v, omega, f = opposing_failed(inertia=[ixx, ixx, izz], body_drag=[0.0, 0.0, kzz])
    res = analyze_attitude(v, omega, f)
    assert res.controllable_rank == 2 and not res.stabilizable
    assert res.verdict == "not_stabilizable" and res.lqr_gain is None
    assert "NOT stable" in res.reason
    pair = [m for m in res.uncontrollable_modes if "alpha3" not in m.states]
    assert len(pair) == 2
    a12 = res.model.a[2, 3]
    vec = np.array(pair[0].vector)
    # span{Re v, Im v} = span{p + a12 eta1, eta2} (state order eta1, eta2, alpha1, ...)
    target = np.array([[a12, 0, 1, 0, 0], [0, 1, 0, 0, 0]], dtype=float)
    span = np.vstack([vec.real, vec.imag])
    assert np.linalg.matrix_rank(np.vstack([span, target]), tol=1e-8) == 2


def test_bispinner_matrices_against_83_84():
    """Eq. (83)-(84).  B matches to three digits.  A matches in a11, a21, a22, a33 within 7 %;
    a12 is 49.3 against the paper's 54.1 (the paper does not give the model details behind
    it, and its rounded q = -0.1 rad/s shows a slightly different model); so the unstable
    eigenvalue is 33.8 against 35.2 (34.97 from the paper's own A)."""
    v = load_vehicle(DATA / "bispinner.toml")
    r = math.sqrt(KTAU * v.weight / (KF * 7.2e-5))
    m = build_attitude_model(v, (0, 0, r), {1: v.weight / 2, 2: v.weight / 2})
    paper_a = np.array(
        [
            [0, 29.7, 0, -1, 0],
            [-29.7, 0, 1, 0, 0],
            [0, 0, 1.6, 54.1, -0.2],
            [0, 0, 22.8, -2.0, 0],
            [0, 0, 0, 0, -1.3],
        ]
    )
    paper_b = np.array([0, 0, 24.9, -103.5, 0.3])
    assert np.allclose(m.b[:, 0], paper_b, atol=0.35, rtol=0.005)
    for i, j in ((0, 1), (1, 0), (2, 2), (3, 2), (3, 3), (4, 4)):
        assert m.a[i, j] == pytest.approx(paper_a[i, j], rel=0.07)
    assert m.a[2, 3] == pytest.approx(49.3, rel=0.01)
    eig = np.linalg.eigvals(m.a)
    assert sum(e.real > 1e-6 for e in eig) == 1
    assert max(eig.real) == pytest.approx(35.2, rel=0.05)
    assert max(np.linalg.eigvals(paper_a).real) == pytest.approx(34.97, abs=0.01)


def test_inputs_25_26_keep_total_thrust():
    """Each input moves one rotor and the balancing rotor oppositely (total thrust constant);
    with one rotor left its thrust itself is the input (Sec. 5.3)."""
    v = load_vehicle("hummingbird").without({4})
    f = {1: 2.0, 2: 0.9, 3: 2.0}
    m = build_attitude_model(v, (0.16, 4.3, 19.4), f)
    assert m.input_ids == (1, 2) and m.balancing_id == 3 and m.b.shape == (5, 2)
    m2 = build_attitude_model(v, (0.16, 4.3, 19.4), f, balancing_id=1)
    assert m2.input_ids == (2, 3) and m2.balancing_id == 1
    one = load_vehicle("hummingbird").without({2, 3, 4})
    m1 = build_attitude_model(one, (28.0, -1.6, 24.5), {1: 7.44})
    assert m1.b.shape == (5, 1) and m1.input_ids == (1,) and m1.balancing_id is None


@pytest.mark.parametrize(
    "a, b, rank, modes",
    [
        ([[0, 1], [0, 0]], [[0], [1]], 2, []),  # double integrator
        ([[-1, 0], [0, 2]], [[1], [0]], 1, [(2.0, False, ("x2",))]),
        ([[2, 0], [0, -3]], [[1], [0]], 1, [(-3.0, True, ("x2",))]),
        ([[0, 0], [0, 0]], [[0], [0]], 0, [(0.0, False, ("x1",)), (0.0, False, ("x2",))]),
    ],
)
def test_controllability_reference_systems(a, b, rank, modes):
    got_rank, got = controllability(np.array(a, float), np.array(b, float))
    assert got_rank == rank
    assert len(got) == len(modes)
    for mode, (lam, stable, states) in zip(got, modes, strict=True):
        assert mode.eigenvalue == pytest.approx(lam)
        assert mode.stable is stable
        if lam != 0.0:
            assert mode.states == states


def test_lqr_solves_the_riccati_equation():
    """The gain is the optimal one, checked without the Riccati solver the code uses: the cost
    matrix ``P_K`` of the closed loop under ``K`` (the Lyapunov equation
    ``(A - B K)^T P + P (A - B K) + Q + K^T R K = 0``, solved here as a Kronecker linear
    system) must satisfy the Riccati equation ``A^T P + P A - P B R^-1 B^T P + Q = 0`` and
    give ``K = R^-1 B^T P`` back -- which holds only for the stabilising optimum (a different
    stabilising gain leaves the residual ``(K - K*)^T R (K - K*)``)."""
    v = load_vehicle("hummingbird").without({4})
    res = analyze_attitude(v, (0.1595, 4.279, 19.4), {1: 2.041, 2: 0.9402, 3: 2.041})
    q, r = lqr_weights(2)
    assert np.allclose(res.q, np.diag([20, 20, 0, 0, 0])) and np.allclose(res.r, np.eye(2))
    a, b, k = res.model.a, res.model.b, res.lqr_gain
    closed = a - b @ k
    assert res.closed_loop_stable and max(np.linalg.eigvals(closed).real) < 0

    def cost_of(gain):
        c = a - b @ gain
        n = len(a)
        lhs = np.kron(np.eye(n), c.T) + np.kron(c.T, np.eye(n))
        p_vec = np.linalg.solve(lhs, -(q + gain.T @ r @ gain).reshape(-1, order="F"))
        return p_vec.reshape(n, n, order="F")

    p = cost_of(k)
    riccati = a.T @ p + p @ a - p @ b @ np.linalg.solve(r, b.T @ p) + q
    scale = np.abs(q).max() + np.abs(p).max() * np.abs(a).max()
    assert np.abs(riccati).max() <= 1e-8 * scale
    assert np.allclose(k, np.linalg.solve(r, b.T @ p), rtol=1e-8, atol=1e-10)
    assert np.allclose(p, p.T, atol=1e-9 * np.abs(p).max())
    assert min(np.linalg.eigvalsh(0.5 * (p + p.T))) >= -1e-9 * np.abs(p).max()
    # a stabilising gain that is not the optimum fails the same check
    other = 1.1 * k
    assert max(np.linalg.eigvals(a - b @ other).real) < 0
    p_other = cost_of(other)
    off = a.T @ p_other + p_other @ a - p_other @ b @ np.linalg.solve(r, b.T @ p_other) + q
    assert np.abs(off).max() > 1e-4 * scale
    assert np.allclose(
        sorted(np.linalg.eigvals(closed), key=lambda z: (z.real, z.imag)),
        sorted(res.closed_loop_eigenvalues, key=lambda z: (z.real, z.imag)),
    )


def test_static_hover_with_paper_weights_leaves_yaw_rate_marginal():
    """Static hover: A = (27) with omega = 0; Sec. 5.3's zero rate cost leaves the undamped
    yaw rate at eigenvalue 0, which the result reports; a rate cost fixes it."""
    v = load_vehicle("hummingbird")
    f = dict.fromkeys(v.ids, v.weight / 4)
    res = analyze_attitude(v, (0, 0, 0), f)
    assert res.controllable and res.verdict == "controllable"
    assert np.allclose(res.model.a[2:, :], 0)
    assert res.closed_loop_stable is False and "q_rate" in res.reason
    fixed = analyze_attitude(v, (0, 0, 0), f, q_rate=1.0)
    assert fixed.closed_loop_stable and fixed.reason == ""


def test_solve_lqr_raises_solver_error_when_unstabilisable():
    a = np.diag([1.0, 2.0])
    b = np.array([[1.0], [0.0]])
    with pytest.raises(SolverError, match="Riccati"):
        solve_lqr(a, b, np.eye(2), np.eye(1))


def test_state_names_are_the_paper_order():
    assert STATE_NAMES == ("eta1", "eta2", "alpha1", "alpha2", "alpha3")


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda v: build_attitude_model(v, (0, 0, 1), {1: 1.0}), r"no value for rotor ids \[3\]"),
        (lambda v: build_attitude_model(v, (0, 0, 1), [1.0, 2.0, 3.0]), "has 3 values"),
        (lambda v: lqr_weights(1, q_normal=-1.0), r"q_normal -1\.0 must be finite and >= 0"),
        (lambda v: lqr_weights(1, q_rate=float("nan")), "q_rate nan must be finite and >= 0"),
        (lambda v: lqr_weights(1, r_input=0.0), r"r_input 0\.0 must be finite and > 0"),
        (
            lambda v: build_attitude_model(
                replace(v, rotors=tuple(replace(r, k_f=None) for r in v.rotors)),
                (0, 0, 1),
                [1.0, 1.0],
            ),
            "rotor 1 has no k_f",
        ),
    ],
)
def test_errors(call, match):
    v = load_vehicle("hummingbird").without({2, 4})
    with pytest.raises(OptionError, match=match):
        call(v)


def test_a_failed_riccati_solve_is_the_lqr_failed_verdict(monkeypatch):
    """Stabilisable, but no gain: the verdict says the LQR failed and the reason why."""
    import hoverkit.feasibility.relaxed.attitude as attitude

    def no_solution(*args):
        raise SolverError("Riccati equation has no stabilising solution: test")

    monkeypatch.setattr(attitude, "solve_lqr", no_solution)
    v, omega, f = opposing_failed()
    res = analyze_attitude(v, omega, f)
    assert res.stabilizable and res.lqr_gain is None and res.closed_loop_eigenvalues is None
    assert res.verdict == "lqr_failed" and "Riccati" in res.reason


def test_analysis_to_dict_is_strict_json():
    v, omega, f = opposing_failed()
    data = analyze_attitude(v, omega, f).to_dict()
    text = json.dumps(data, allow_nan=False)
    assert data["verdict"] == "stabilizable" and data["controllable_rank"] == 4
    (mode,) = data["uncontrollable_modes"]
    assert mode["states"] == ["alpha3"] and mode["stable"] is True
    re, im = mode["eigenvalue_re_im"]
    assert re < 0 and im == 0.0
    assert len(data["lqr_gain"]) == 1 and len(data["lqr_gain"][0]) == 5 and "nan" not in text
