"""Relaxed (spinning) hover against Mueller & D'Andrea, Sec. 2-3, 5.2 and 7.

Reference numbers are the paper's (eq. 31-50 and 70-82).  Where the paper's numbers disagree with
its own parameters the test says so and checks what the parameters give.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hoverkit.alloc import OptionError, Rotor, Vehicle, load_vehicle
from hoverkit.feasibility.relaxed.hover import relaxed_hover
from hoverkit.feasibility.relaxed.model import (
    RATE_LIMIT,
    TILT_LIMIT,
    build_relaxed_problem,
    hover_residual,
)
from hoverkit.feasibility.relaxed.results import SOLUTION_KEYS
from hoverkit.feasibility.relaxed.search import grid_starts, point_of, solution_at, solve_relaxed

DATA = Path(__file__).parent / "data" / "relaxed"
KF, KTAU, IP = 6.41e-6, 1.1e-7, 1.5e-5  # Sec. 5.1


@pytest.fixture(scope="module")
def hummingbird() -> Vehicle:
    return load_vehicle("hummingbird")


# --- the vehicle of Sec. 5.1 and the numbering ------------------------------------------------
def test_hummingbird_is_the_papers_quadrocopter(hummingbird):
    """Sec. 5.1 / eq. (28)-(30): every number of the bundled file."""
    v = hummingbird
    assert v.mass == 0.5
    assert np.allclose(v.inertia_matrix, np.diag([2.7e-3, 2.7e-3, 5.2e-3]))
    assert np.allclose(np.array(v.body_drag), np.diag([0.7e-4, 0.7e-4, 1.4e-4]))
    for r in v.rotors:
        assert r.k_f == KF and r.rotor_inertia == IP
        assert r.drag_to_thrust == pytest.approx(KTAU / KF)
        assert r.thrust == (0.2, 3.8)
        assert np.linalg.norm(r.position) == pytest.approx(0.17)
        assert r.axis == (0.0, 0.0, 1.0)


def test_paper_numbering_and_handedness_map_to_ids(hummingbird):
    """Paper: x_B points to propeller 1, propeller 4 is on the right seen from the top (-y),
    propeller 3 at the rear; kappa_f,i = (-1)^i kappa_f (eq. 53) so propeller 1 turns negatively
    about z_B, its drag torque (5) is along +z_B: hoverkit spin +1.  Roll moment is
    l (f2 - f4) (eq. 56), yaw is c (f1 - f2 + f3 - f4) (eq. 58 with the signs of eq. 53)."""
    v = hummingbird
    pos = {r.id: np.round(r.position, 12) for r in v.rotors}
    assert np.allclose(pos[1], [0.17, 0, 0]) and np.allclose(pos[2], [0, 0.17, 0])
    assert np.allclose(pos[3], [-0.17, 0, 0]) and np.allclose(pos[4], [0, -0.17, 0])
    assert [r.spin for r in v.rotors] == [1, -1, 1, -1]
    m = v.moment_matrix
    assert np.allclose(m[0], [0, 0.17, 0, -0.17])
    c = KTAU / KF
    assert np.allclose(m[2], [c, -c, c, -c])


# --- Sec. 5.2: the five failure cases, thrust bound lifted -------------------------------------
SEC52 = [
    # failed, Omega_bar (paper ids 1..4, failed ones 0), omega_bar^B, P [W], r_hvr [m]
    ((), (438, 438, 438, 438), (0, 0, 0), 36.9, 0.0),  # eq. 31-34
    ((4,), (585, 362, 585, 0), (0.2, 4.3, 19.5), 46.8, 0.006),  # eq. 35-38
    ((2, 4), (643, 0, 643, 0), (0, 0, 24.5), 54.1, 0.0),  # eq. 39-42
    ((3, 4), (1067, 218, 0, 0), (26.0, 0, 23.3), 129.0, 0.009),  # eq. 43-46
    ((2, 3, 4), (1103, 0, 0, 0), (28.0, -1.6, 24.5), 141.0, 0.008),  # eq. 47-50
]


@pytest.mark.parametrize("failed, speeds, omega, power, radius", SEC52)
def test_section_5_2_with_bound_lifted(hummingbird, failed, speeds, omega, power, radius):
    """Speeds within 1 %, body rate within 3 % of |omega| (0.15 rad/s when static), power
    within 2 %, radius within 1 mm.

    Where the paper disagrees with itself: (38) gives 6 mm but (19) with its own (36) gives
    5.4 mm (we find 5.5 mm); (33) 36.9 W, but (7) with (31) gives 4 k_tau 438^3 = 37.0 W and
    with the exact 437.4 rad/s 36.8 W; (45) 129 W and (44) 26.0 rad/s are 1.6 % and 2 % above
    what the parameters give (127.0 W, 25.4 rad/s), within the paper's rounding of its figure.
    """
    v = hummingbird.without(set(failed))
    res = relaxed_hover(v, thrust_bounds=False)
    assert res.feasible, res.reason
    for rid in v.ids:
        assert res.speeds_rad_s[rid] == pytest.approx(speeds[rid - 1], rel=0.01)
    tol = max(0.15, 0.03 * np.linalg.norm(omega))
    assert np.allclose(res.omega_body, omega, atol=tol)
    assert res.power_w == pytest.approx(power, rel=0.02)
    assert res.radius_m == pytest.approx(radius, abs=1e-3)
    # the evidence: the returned hover satisfies (15) and (17)
    pb = build_relaxed_problem(v, thrust_bounds=False)
    speeds_vec = [res.speeds_rad_s[i] for i in v.ids]
    r = hover_residual(pb, speeds_vec, res.omega_body)
    assert abs(r[0]) < 1e-6 * v.weight and np.max(np.abs(r[1:])) < 1e-6 * v.weight * 0.17


@pytest.mark.parametrize("failed, speeds, omega, power, radius", SEC52[1:])
def test_papers_own_numbers_nearly_satisfy_the_hover_conditions(
    hummingbird, failed, speeds, omega, power, radius
):
    """The paper's rounded solutions leave residuals of (15) below 2.5 % of m g and of (17)
    below 3 % of m g l: our equations are the paper's (taking the thrust from the body-relative
    speed instead would leave 6-8 % in (15), see the next test)."""
    v = hummingbird.without(set(failed))
    pb = build_relaxed_problem(v, thrust_bounds=False)
    r = hover_residual(pb, [speeds[i - 1] for i in v.ids], omega)
    assert abs(r[0]) < 0.025 * v.weight
    assert np.max(np.abs(r[1:])) < 0.03 * v.weight * 0.17


def test_thrust_sees_the_air_relative_speed(hummingbird):
    """Eq. (4) uses omega_PE . z_B: with two opposing propellers failed the paper's 643 rad/s is
    the closed form (61) sqrt(m g / 2 k_f) = 618.6 rad/s *plus* r_bar = 24.5 rad/s (the
    propellers turn against the body).  Taking the thrust from the body-relative 643 rad/s
    would give 2.65 N each, 8 % more than m g / 2."""
    v = hummingbird.without({2, 4})
    res = relaxed_hover(v, thrust_bounds=False)
    sol = res.solution
    r_bar = sol.omega_body[2]
    for rid in (1, 3):
        w = sol.air_speeds_rad_s[rid]
        assert w == pytest.approx(sol.speeds_rad_s[rid] - r_bar, rel=1e-12)  # spin +1
        assert sol.thrust_n[rid] == pytest.approx(KF * w * w, rel=1e-12)
    assert KF * 643**2 > 1.07 * v.weight / 2
    # power (7) uses the body-relative speed: sum c f Omega_bar
    c = KTAU / KF
    assert sol.power_w == pytest.approx(
        sum(c * sol.thrust_n[i] * sol.speeds_rad_s[i] for i in (1, 3)), rel=1e-12
    )


def test_closed_form_60_61(hummingbird):
    """Eq. (59)-(61): p = q = 0, r = sqrt(k_tau m g / (k_f K_d,zz)) and the air-relative speed
    sqrt(m g / (2 k_f)) (the paper's (61) neglects omega << Omega, eq. 55)."""
    v = hummingbird.without({2, 4})
    sol = relaxed_hover(v, thrust_bounds=False).solution
    mg = v.weight
    r_bar = math.sqrt(KTAU * mg / (KF * 1.4e-4))
    assert np.allclose(sol.omega_body, (0, 0, r_bar), atol=1e-7 * r_bar)
    for rid in (1, 3):
        assert sol.air_speeds_rad_s[rid] == pytest.approx(math.sqrt(mg / (2 * KF)), rel=1e-8)
        assert sol.speeds_rad_s[rid] == pytest.approx(math.sqrt(mg / (2 * KF)) + r_bar, rel=1e-8)
    assert sol.radius_m == pytest.approx(0.0, abs=1e-9)


def test_static_hover_agrees_with_the_conventional_solution(hummingbird):
    """omega_bar = 0 is the static hover: all four thrusts m g / 4, within the real bounds."""
    res = relaxed_hover(hummingbird)
    sol = res.solution
    assert res.feasible and sol.static
    assert sol.omega_body == (0.0, 0.0, 0.0) and sol.axis_n == (0.0, 0.0, 1.0)
    for f in sol.thrust_n.values():
        assert f == pytest.approx(hummingbird.weight / 4, rel=1e-7)
    assert sol.radius_m == 0.0
    assert sol.speeds_rad_s == sol.air_speeds_rad_s


# --- the real bounds (0.2-3.8 N) ---------------------------------------------------------------
@pytest.mark.parametrize(
    "failed, feasible",
    [
        ((1,), True),
        ((4,), True),
        ((1, 3), True),
        ((2, 4), True),
        ((1, 2), False),
        ((2, 3), False),
        ((3, 4), False),
        ((1, 4), False),
        ((1, 2, 3), False),
        ((2, 3, 4), False),
    ],
)
def test_real_bounds_verdicts(hummingbird, failed, feasible):
    """Sec. 5.4: with 0.2-3.8 N the vehicle cannot fly with two adjacent or three propellers
    failed; one failure and two opposing ones it can (the paper flew them)."""
    res = relaxed_hover(hummingbird.without(set(failed)))
    assert res.feasible is feasible
    if feasible:
        assert all(0.2 - 1e-9 <= f <= 3.8 + 1e-9 for f in res.thrust_n.values())
        assert res.stabilizable
    else:
        assert res.solution is None and res.attitude is None
        assert "3.8 N" in res.reason and "needs" in res.reason
        assert max(res.needed_thrust_n.values()) > 6.5  # ~6.9 N two adjacent, 7.4 N three
        assert res.unbounded is not None and not res.unbounded.within_bounds


def test_infeasible_reports_the_thrust_that_would_be_needed(hummingbird):
    """Three failed: no freedom left, the single rotor needs k_f (1103 - 24.5)^2 = 7.46 N
    (eq. 47-48), twice its 3.8 N."""
    res = relaxed_hover(hummingbird.without({2, 3, 4}))
    assert res.status == "infeasible"
    assert res.needed_thrust_n[1] == pytest.approx(7.44, rel=0.01)
    assert "rotor 1 needs 7.44 N > upper bound 3.8 N" in res.reason
    assert res.unbounded.power_w == pytest.approx(141, rel=0.01)


def test_thrust_bounds_override_makes_two_adjacent_feasible(hummingbird):
    res = relaxed_hover(hummingbird.without({3, 4}), thrust_bounds=(0.2, 8.0))
    assert res.feasible
    assert res.speeds_rad_s[1] == pytest.approx(1067, rel=0.01)
    assert res.bounds == {1: (0.2, 8.0), 2: (0.2, 8.0)}
    per_rotor = relaxed_hover(hummingbird.without({3, 4}), thrust_bounds={1: (0.2, 8.0)})
    assert per_rotor.feasible and per_rotor.bounds[2] == (0.2, 3.8)


def test_a_binding_bound_moves_the_solution_inside(hummingbird):
    """Single failure, upper bound 2.0 N: the unbounded optimum (2.04 N on rotors 1, 3) does
    not fit; the bounded one sits on the bound and costs more power."""
    v = hummingbird.without({4})
    free = relaxed_hover(v, thrust_bounds=False)
    tight = relaxed_hover(v, thrust_bounds=(0.2, 2.0))
    assert max(free.thrust_n.values()) > 2.0
    assert tight.feasible
    assert max(tight.thrust_n.values()) == pytest.approx(2.0, abs=1e-6)
    assert tight.power_w > free.power_w


def test_speed_bounds_limit_the_body_relative_speed(hummingbird):
    """bounds_on="speed": Omega_bar within sqrt(U / k_f) = 176.6..770 rad/s."""
    res = relaxed_hover(hummingbird.without({2, 4}), bounds_on="speed")
    assert res.feasible and res.bounds[1] == pytest.approx(
        (math.sqrt(0.2 / KF), math.sqrt(3.8 / KF))
    )
    bad = relaxed_hover(hummingbird.without({3, 4}), bounds_on="speed")
    assert not bad.feasible and "rad/s" in bad.reason


# --- Sec. 7: spinners --------------------------------------------------------------------------
SPINNERS = [
    # file, Omega_bar, omega_bar^B, P
    ("quadspinner", 462, (0, 0, 24.2), 38.9),  # eq. 70-72
    ("trispinner", 498, (0, 0, 26.1), 36.6),  # eq. 75-77
    ("bispinner", 567, (0, -0.1, 29.7), 36.1),  # eq. 80-82
]


@pytest.mark.parametrize("name, speed, omega, power", SPINNERS)
def test_spinners_hover_condition(name, speed, omega, power):
    """Speeds within 1 %, body rate within 2 %, power within 2 %, all within 0.2-3.8 N.

    The quadspinner's yaw balance 4 c f = K_d,zz r^2 with sum f = m g is that of eq. (40),
    r = 24.5 rad/s; the paper's (71) says 24.2 rad/s (1.3 % lower) with the same parameters.
    The bispinner's q = -0.1 rad/s (81): with eq. (78)-(79) a pure spin about z_B already
    balances (17) (J_xz = J_yz = 0), so we find q = 0, within the stated tolerance."""
    v = load_vehicle(DATA / f"{name}.toml")
    res = relaxed_hover(v)
    assert res.feasible
    for s in res.speeds_rad_s.values():
        assert s == pytest.approx(speed, rel=0.01)
    assert np.allclose(res.omega_body, omega, atol=0.02 * np.linalg.norm(omega))
    assert res.power_w == pytest.approx(power, rel=0.02)
    assert res.radius_m == pytest.approx(0.0, abs=1e-6)


def test_bispinner_single_unstable_open_loop_mode():
    """Sec. 7.3: the linearised attitude has a single exponentially unstable mode near 35 rad/s
    (the paper says 35.2; its own A (83) gives 34.97; our linearisation 33.8, see
    tests/test_attitude_control.py); the LQR stabilises it."""
    res = relaxed_hover(load_vehicle(DATA / "bispinner.toml"))
    eig = np.array(res.attitude.open_loop_eigenvalues)
    unstable = eig[eig.real > 1e-6]
    assert len(unstable) == 1 and abs(unstable[0].imag) < 1e-9
    assert unstable[0].real == pytest.approx(35.2, rel=0.05)
    assert res.stabilizable and res.attitude.closed_loop_stable


# --- conventions, options, not-applicable ----------------------------------------------------
def test_failed_rotor_is_removed_not_stopped(hummingbird):
    res = relaxed_hover(hummingbird.without({4}))
    assert res.ids == (1, 2, 3) and res.failed == frozenset({4})
    assert set(res.speeds_rad_s) == {1, 2, 3}


def test_local_minima_are_ordered_by_power(hummingbird):
    """Fig. 5: the single failure has other hover families; every one returned is a hover."""
    v = hummingbird.without({4})
    res = relaxed_hover(v, thrust_bounds=False)
    powers = [res.power_w] + [s.power_w for s in res.local_minima]
    assert len(powers) >= 2 and powers == sorted(powers)
    pb = build_relaxed_problem(v, thrust_bounds=False)
    for s in res.local_minima:
        r = hover_residual(pb, list(s.speeds_rad_s.values()), s.omega_body)
        assert np.max(np.abs(r)) < 1e-6


def test_mirror_solutions_tie_break_by_id(hummingbird):
    """Two adjacent failed: the mirror solutions cost the same; like the paper (43), the one
    where the lower id turns faster comes first."""
    res = relaxed_hover(hummingbird.without({3, 4}), thrust_bounds=False)
    assert res.speeds_rad_s[1] > res.speeds_rad_s[2]


def test_deterministic_for_a_seed(hummingbird):
    v = hummingbird.without({4})
    a = relaxed_hover(v, starts=10, seed=3)
    b = relaxed_hover(v, starts=10, seed=3)
    assert a.solution == b.solution and a.local_minima == b.local_minima
    assert np.array_equal(a.attitude.lqr_gain, b.attitude.lqr_gain)
    c = relaxed_hover(v, starts=10, seed=4)
    assert c.power_w == pytest.approx(a.power_w, rel=1e-9)


def test_grid_starts_are_deterministic_and_spread(hummingbird):
    pb = build_relaxed_problem(hummingbird.without({3, 4}))
    s1, s2 = grid_starts(pb, 5), grid_starts(pb, 5)
    assert len(s1) == 5 and all(np.array_equal(a, b) for a, b in zip(s1, s2, strict=True))
    assert len({tuple(np.round(s[-3:], 6)) for s in s1}) == 5


def test_solve_relaxed_without_bounds_keeps_thrust_nonnegative(hummingbird):
    pb = build_relaxed_problem(hummingbird.without({3, 4}), thrust_bounds=False)
    sols = solve_relaxed(pb, bounded=False)
    assert sols and all(f >= 0 for s in sols for f in s.thrust_n.values())


def test_to_dict_for_the_audit(hummingbird):
    s = relaxed_hover(hummingbird.without({4})).to_dict()
    assert set(s) == {
        "status",
        "feasible",
        "power_w",
        "rotation_rate_rad_s",
        "radius_m",
        "stabilizable",
        "reason",
    }
    assert s["feasible"] and s["stabilizable"]
    assert s["rotation_rate_rad_s"] == pytest.approx(19.9, rel=0.01)
    bad = relaxed_hover(hummingbird.without({1, 2})).to_dict()
    assert not bad["feasible"] and bad["power_w"] is None and bad["stabilizable"] is None


def test_non_parallel_axes_do_not_apply():
    res = relaxed_hover(load_vehicle("tilted-hexarotor"))
    assert res.status == "not_applicable" and not res.feasible
    assert "parallel" in res.reason and res.to_dict()["power_w"] is None


def test_missing_k_f_does_not_apply(hummingbird):
    rotors = tuple(replace(r, k_f=None) for r in hummingbird.rotors)
    res = relaxed_hover(replace(hummingbird, rotors=rotors))
    assert res.status == "not_applicable" and "k_f" in res.reason


@pytest.mark.parametrize("drag", [None, [1e-4, 1e-4, 0.0]])
def test_no_yaw_drag_does_not_apply(hummingbird, drag):
    """Without K_d,zz the yaw balance of (17) forces sum s c f = 0, so the power (7)
    sum c f (w + s omega.z) = sum c f w no longer depends on the spin rate: undetermined."""
    res = relaxed_hover(replace(hummingbird, body_drag=drag).without({4}))
    assert res.status == "not_applicable" and "body_drag" in res.reason


def test_missing_rotor_inertia_counts_as_zero(hummingbird):
    """No gyroscopic term: two opposing failed still spins at (60) and keeps its speeds."""
    rotors = tuple(replace(r, rotor_inertia=None) for r in hummingbird.rotors)
    res = relaxed_hover(replace(hummingbird, rotors=rotors).without({2, 4}), thrust_bounds=False)
    assert res.omega_body[2] == pytest.approx(math.sqrt(KTAU * 4.905 / (KF * 1.4e-4)), rel=1e-6)


def test_common_axis_need_not_be_z():
    """A vehicle whose parallel axes point along +x gives the same hover, rotated."""
    base = load_vehicle("hummingbird").without({2, 4})
    rot = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # Ry(90 deg): z -> x
    rotors = tuple(
        replace(r, position=tuple(rot @ r.position), axis=tuple(rot @ r.axis)) for r in base.rotors
    )
    turned = replace(
        base,
        rotors=rotors,
        inertia=rot @ base.inertia_matrix @ rot.T,
        body_drag=rot @ np.array(base.body_drag) @ rot.T,
    )
    a = relaxed_hover(base, thrust_bounds=False)
    b = relaxed_hover(turned, thrust_bounds=False)
    assert b.power_w == pytest.approx(a.power_w, rel=1e-8)
    assert np.allclose(b.omega_body, rot @ np.array(a.omega_body), atol=1e-6)


def test_reversible_rotor_may_push_down():
    rotor = Rotor(
        id=1,
        position=(0.1, 0, 0),
        axis=(0, 0, 1),
        spin=1,
        drag_to_thrust=0.01,
        thrust=(-2.0, 2.0),
        hover=(-2.0, 2.0),
        k_f=1e-5,
        reversible=True,
    )
    v = Vehicle(
        name="rev",
        mass=0.1,
        inertia=[1e-3, 1e-3, 2e-3],
        rotors=(rotor,),
        body_drag=[1e-4, 1e-4, 1e-4],
    )
    pb = build_relaxed_problem(v, thrust_bounds=False)
    assert pb.lower[0] == -np.inf


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"starts": 0}, "starts 0 must be an integer >= 1"),
        ({"starts": 2.5}, r"starts 2\.5 must be an integer >= 1"),
        ({"starts": True}, "starts True must be an integer"),
        ({"seed": "a"}, "seed 'a' must be an integer >= 0"),
        ({"seed": -1}, "seed -1 must be an integer >= 0"),
        ({"bounds_on": "power"}, "bounds_on='power'"),
        ({"thrust_bounds": (3.0, 1.0)}, r"lower <= upper"),
        ({"thrust_bounds": (-1.0, 1.0)}, r"lower >= 0 for a uni-directional"),
        ({"thrust_bounds": "big"}, r"not \(lower, upper\)"),
        ({"thrust_bounds": {9: (0.0, 1.0)}}, r"rotor ids \[9\]"),
        ({"q_rate": -1.0}, r"q_rate -1\.0 must be finite and >= 0"),
        ({"q_normal": "big"}, "q_normal 'big' is not a number"),
        ({"q_normal": np.nan}, "q_normal nan must be finite"),
        ({"r_input": 0.0}, r"r_input 0\.0 must be finite and > 0 \(N\^-2\)"),
        ({"r_input": np.inf}, "r_input inf must be finite"),
    ],
)
def test_option_errors(hummingbird, kwargs, match):
    with pytest.raises(OptionError, match=match):
        relaxed_hover(hummingbird.without({4}), **kwargs)


def test_solve_relaxed_refuses_a_problem_that_does_not_apply():
    pb = build_relaxed_problem(load_vehicle("omnicopter"))
    assert not pb.applicable
    with pytest.raises(OptionError, match="does not apply"):
        solve_relaxed(pb)


def _finite_difference(fun, x, step=1e-7):
    cols = []
    for k in range(x.size):
        dx = np.zeros(x.size)
        dx[k] = step
        cols.append((np.asarray(fun(x + dx)) - np.asarray(fun(x - dx))) / (2 * step))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("bounds_on", ["thrust", "speed"])
def test_problem_jacobians_match_finite_differences(hummingbird, bounds_on):
    """The search's derivatives of (15), (17), (7) and the bounded values are those of the
    functions (a wrong one would leave SLSQP at a point that is no optimum)."""
    pb = build_relaxed_problem(hummingbird.without({4}), bounds_on=bounds_on)
    x = np.array([1.1, 0.8, 1.2, 0.3, -0.2, 1.7])
    for fun, jac in (
        (pb.equalities, pb.equalities_jac),
        (pb.power, pb.power_grad),
        (pb.bounded_values, pb.bounded_jac),
    ):
        assert np.allclose(jac(x), _finite_difference(fun, x), rtol=1e-5, atol=1e-6)


def test_search_point_round_trips_through_a_solution(hummingbird):
    pb = build_relaxed_problem(hummingbird.without({4}))
    sol = relaxed_hover(hummingbird.without({4}), attitude=False).solution
    x = point_of(pb, sol)
    back = solution_at(pb, x)
    assert back.power_w == pytest.approx(sol.power_w, rel=1e-12)
    assert np.allclose(back.omega_body, sol.omega_body, rtol=1e-12)
    assert back.within_bounds and back.residual < 1e-7


def test_the_search_box_edge_is_derived_from_the_box(hummingbird):
    pb = build_relaxed_problem(hummingbird.without({4}))
    (a_lo, a_hi), (b_lo, b_hi), (r_lo, r_hi) = pb.search_box()
    assert (a_hi, b_hi, r_hi) == (TILT_LIMIT, TILT_LIMIT, RATE_LIMIT) and a_lo == -a_hi
    inside = np.array([1.0, 1.0, 1.0, 0.9 * TILT_LIMIT, 0.0, -0.9 * RATE_LIMIT])
    assert not pb.on_box_edge(inside)
    for k, limit in ((3, TILT_LIMIT), (4, -TILT_LIMIT), (5, RATE_LIMIT)):
        edge = inside.copy()
        edge[k] = limit
        assert pb.on_box_edge(edge)


def test_solution_to_dict_is_the_cli_hover_record(hummingbird):
    sol = relaxed_hover(hummingbird.without({4}), attitude=False).solution
    d = sol.to_dict()
    assert tuple(d) == SOLUTION_KEYS
    assert d["speeds_rad_s"] == {str(k): v for k, v in sol.speeds_rad_s.items()}
    assert d["rotation_rate_rad_s"] == sol.rotation_rate_rad_s and d["omega_body"] == list(
        sol.omega_body
    )


def test_a_hover_within_the_bounds_stands_when_no_refinement_converges(monkeypatch):
    """With 0.2-2.0 N the least-power hover (2.04 N) breaks a bound and the least-violation
    search finds one inside; when no bounded refinement converges, that hover is the answer
    (there was once no solution left and an IndexError)."""
    import hoverkit.feasibility.relaxed.search as search

    v = load_vehicle("hummingbird").without({4})
    run = search._run
    monkeypatch.setattr(
        search,
        "_run",
        lambda pb, x, bounded, **kw: None if bounded else run(pb, x, bounded=bounded, **kw),
    )
    res = relaxed_hover(v, thrust_bounds=(0.2, 2.0), attitude=False)
    assert res.status == "feasible"
    assert res.solution.within_bounds
    assert all(0.2 - 1e-9 <= f <= 2.0 + 1e-9 for f in res.thrust_n.values())
    assert max(res.thrust_n.values()) < 2.0 - 1e-3  # the least-violation hover, not refined
