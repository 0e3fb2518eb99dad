"""The zero-moment input polytope: built data (no solver), vertices, and the exact margin."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hover_reference import enumerate_vertices, largest_margin_with_thrust, norm_range_at

from hoverkit.alloc import load_vehicle
from hoverkit.feasibility.static.hover_polytope import (
    HoverProblem,
    build_hover_problem,
    largest_margin_with_low_thrust,
    last_margin,
    low_thrust_socp,
    max_margin_hover,
    point_on_segment_with_norm,
)
from hoverkit.numerics.tolerances import BOUNDS_INCLUDED_RTOL


def test_built_problem_bounds_and_slopes():
    v = load_vehicle("tilted-hexarotor").without({3})
    p = build_hover_problem(v, (6,))
    assert p.ids == (1, 2, 4, 5, 6) and p.constant == (6,)
    assert np.allclose(p.lower, [0.6, 0.6, 0.6, 0.6, 0.0])
    assert np.allclose(p.upper, [11.4, 11.4, 11.4, 11.4, 12.0])
    assert np.allclose(p.slope, [1, 1, 1, 1, 0])
    assert p.t_min == pytest.approx(-0.6) and p.t_max == pytest.approx(5.4)
    lo, hi = p.bounds_at(1.0)
    assert np.allclose(lo, [1.6] * 4 + [0.0]) and np.allclose(hi, [10.4] * 4 + [12.0])
    assert p.weight == pytest.approx(2.0 * 9.81)


def test_built_problem_with_thrust_bounds_and_pinned_rotor():
    v = load_vehicle("tilted-hexarotor")
    p = build_hover_problem(v, bounds="thrust")
    assert np.allclose(p.lower, 0.0) and np.allclose(p.upper, 12.0)
    # "within U, bounds included", to the round-off of a margin of 0 (BOUNDS_INCLUDED_RTOL)
    assert p.t_min == pytest.approx(-BOUNDS_INCLUDED_RTOL * 12.0, rel=1e-12) and p.t_min < 0
    pinned = build_hover_problem(v, (2,), constant_values={2: 3.0})
    assert pinned.lower[1] == pinned.upper[1] == 3.0


def test_socp_data_is_built_without_a_solver():
    p = build_hover_problem(load_vehicle("quadrotor-x"))
    q, A, cones, b = low_thrust_socp(p)
    n = p.n
    assert q.tolist() == [0.0] * n + [-1.0]
    assert A.shape == (3 + 2 * n + 2 + 4, n + 1) and len(b) == A.shape[0]
    assert np.allclose(A[:3, :n], p.moment)
    assert b[3 + 2 * n + 2] == pytest.approx(p.weight)  # the SOC's scalar part is W


def brute_force_vertices(p, t):
    """Vertices of P(t) straight from the definition (independent of the vectorised code)."""
    lo, hi = p.bounds_at(t)
    n = p.n
    out = []
    for basic in itertools.combinations(range(n), 3):
        rest = [i for i in range(n) if i not in basic]
        b_mat = p.moment[:, basic]
        if abs(np.linalg.det(b_mat)) < 1e-9:
            continue
        for pattern in itertools.product((0, 1), repeat=len(rest)):
            u = np.zeros(n)
            u[rest] = [hi[i] if s else lo[i] for i, s in zip(rest, pattern, strict=True)]
            u[list(basic)] = np.linalg.solve(b_mat, -p.moment[:, rest] @ u[rest])
            if np.all(u >= lo - 1e-9) and np.all(u <= hi + 1e-9):
                out.append(u)
    return np.array(out)


@pytest.mark.parametrize(
    ("name", "failed", "t"),
    [
        ("tilted-hexarotor", (), 0.0),
        ("tilted-hexarotor", (), 2.0),
        ("tilted-hexarotor", (3,), -0.3),
        ("omnicopter", (), 1.0),
        ("octorotor-x", (2,), 0.5),
    ],
)
def test_vertex_family_matches_brute_force_at_fixed_margin(name, failed, t):
    p = build_hover_problem(load_vehicle(name).without(failed))
    family = enumerate_vertices(p)
    ours = family.u0[family.valid_at(t)] + t * family.u1[family.valid_at(t)]
    ref = brute_force_vertices(p, t)
    key = lambda a: {tuple(np.round(r, 7)) for r in a}  # noqa: E731
    assert key(ours) == key(ref)
    assert np.allclose(ours @ p.moment.T, 0.0, atol=1e-9)


def test_quadrotor_margin_from_both_sides():
    """Equal thrusts W/4: the high-thrust side allows every t up to half the H width (at which
    the box is a point of 2 N per rotor, still more than W/4 = 1.23 N), the low side limits at
    W/4 - H_min; the margin is the smaller."""
    v = load_vehicle("hummingbird")
    p = build_hover_problem(v)
    each = v.weight / 4
    t_high, _ = largest_margin_with_thrust(enumerate_vertices(p), p.weight)
    t_low, u_low = largest_margin_with_low_thrust(p)
    assert t_high == pytest.approx((3.8 - 0.2) / 2, abs=1e-9)
    assert t_low == pytest.approx(each - 0.2, abs=1e-7)
    assert np.linalg.norm(p.force @ u_low) <= p.weight * (1 + 1e-8)
    assert max_margin_hover(p).margin == pytest.approx(min(t_high, t_low), abs=1e-7)


def test_norm_range_and_thrust_to_weight():
    v = load_vehicle("collinear-hexarotor")
    fam = enumerate_vertices(build_hover_problem(v))
    lo, hi, _, _ = norm_range_at(fam, 0.0)
    assert hi == pytest.approx(6 * 11.4) and lo == pytest.approx(6 * 0.6)


def test_point_on_segment_has_the_weight():
    force = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    u = point_on_segment_with_norm(force, np.array([1.0, 1.0]), np.array([5.0, 5.0]), 4.0)
    assert np.allclose(u, [2.0, 2.0])


def test_no_hover_within_thrust_bounds_gives_minus_infinity():
    p = build_hover_problem(load_vehicle("quadrotor-x", mass=10.0))
    sol = max_margin_hover(p)
    assert sol.margin == -np.inf and sol.u is None
    assert sol.max_force_at_zero == pytest.approx(4 * 7.6)


def _edge_near_the_origin(weight: float) -> HoverProblem:
    """Five inputs whose zero-moment slice is a polygon in a plane through the origin of force
    space (a 2-D kernel of F2): its vertices all carry at least 2.5 N, but an edge passes within
    0.25 N of the origin, so ``min |F1 u|`` is not at a vertex."""
    from hoverkit.numerics.linalg import null_space

    k1, k2 = np.array([1.0, 1.0, 0.2, 0.2, 0.2]), np.array([0.2, 0.2, 1.0, 1.0, 0.2])
    kernel = np.column_stack([k1, k2])
    across = null_space(kernel.T)
    force = np.column_stack([[10.0, 0.0, 0.0], [-10.0, 1.0, 0.0]]) @ np.linalg.pinv(kernel)
    force = force + 0.1 * np.outer([0.0, 0.0, 1.0], np.ones(5)) @ (across @ across.T)
    return HoverProblem(
        ids=(1, 2, 3, 4, 5),
        constant=(),
        force=force,
        moment=across.T,
        lower=np.full(5, 0.1),
        upper=np.full(5, 3.0),
        slope=np.zeros(5),
        weight=weight,
        t_min=0.0,
        t_max=0.0,
    )


@pytest.mark.parametrize("weight", [0.1, 0.2, 0.3, 1.0, 2.4, 2.6, 10.0, 36.0, 37.0])
def test_hover_exists_answers_as_the_margin_does(weight):
    """The yes/no question of a hover in ``P(t_min)`` agrees with the max-margin solution,
    where the low side needs the SOCP (every vertex above the weight, the minimum on an edge:
    weights 0.3 to 2.4 N) and where a vertex or the walk alone decides."""
    from hoverkit.feasibility.static.hover_polytope import (
        _walk,
        compiled_bases,
        hover_exists,
        min_force_at,
    )

    problem = _edge_near_the_origin(weight)
    bases = compiled_bases(problem)
    out, _ = _walk(problem, bases, 0.0)
    assert out[3] == pytest.approx(2.5) and min_force_at(problem, 0.0) == pytest.approx(
        0.25, abs=1e-3
    )
    exists, complete = hover_exists(problem, bases)
    assert complete is True
    assert exists == (max_margin_hover(problem, bases).u is not None)
    assert exists == (0.2497 <= weight <= out[2])


def _linprog_last_margin(p: HoverProblem) -> float:
    """scipy's ``linprog``: ``max t`` over ``F2 u = 0``, ``lo + s t <= u <= hi - s t``, ``t <=
    t_max`` (``-inf`` when infeasible), the reference of :func:`last_margin`."""
    from scipy.optimize import linprog

    n = p.n
    c = np.zeros(n + 1)
    c[-1] = -1.0
    eye = np.eye(n)
    A_ub = np.block([[eye, p.slope[:, None]], [-eye, p.slope[:, None]]])
    b_ub = np.concatenate([p.upper, -p.lower])
    A_eq = np.hstack([p.moment, np.zeros((3, 1))])
    res = linprog(
        c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=np.zeros(3),
        bounds=[(None, None)] * n + [(None, p.t_max)], method="highs",
    )  # fmt: skip
    if res.status == 2:
        return -np.inf
    assert res.status == 0, res.message
    return float(res.x[-1])


def _last_margin_cases():
    from hoverkit.formats.loading import bundled_vehicles

    for name in bundled_vehicles():
        vehicle = load_vehicle(name)
        if vehicle.tiltable:
            continue
        for failed in [(), *((i,) for i in vehicle.ids)]:
            v = vehicle.without(failed)
            for constant in [(), *((i,) for i in v.ids), tuple(v.ids[:2])]:
                yield name, failed, constant, build_hover_problem(v, constant)


def test_last_margin_by_the_walk_is_the_lp_optimum():
    """The largest margin with ``P(t)`` not empty, by the walk with no weight, against scipy's
    LP on every bundled fixed-rotor vehicle, intact and with each rotor failed, for no held
    rotor, each single held rotor and a pair (the witness-pinning test reads it)."""
    checked = below = 0
    for name, failed, constant, p in _last_margin_cases():
        t, complete = last_margin(p)
        assert complete, (name, failed, constant)
        ref = _linprog_last_margin(p)
        scale = max(1.0, float(np.abs(p.upper).max()))
        if ref < p.t_min - 1e-7 * scale:  # empty on [t_min, t_max]: the walk says so
            assert t == -np.inf, (name, failed, constant, t, ref)
            below += 1
        else:
            assert t == pytest.approx(ref, abs=1e-7 * scale), (name, failed, constant)
        checked += 1
    assert checked > 300
