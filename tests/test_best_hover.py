"""The hover that best meets the flight requirements (feasibility/authority/best_hover.py):
never below the largest-bound-margin hover, its upper bound above every hover of a dense
direction grid, its kernel against brute force, its answer independent of round-off."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from test_direction_search import random_vehicle

from hoverkit.alloc import Vehicle, load_vehicle
from hoverkit.feasibility.audit import check_case
from hoverkit.feasibility.authority.band_kernel import envelope_max
from hoverkit.feasibility.authority.best_hover import (
    _central_hover_input,
    best_hover,
    gap_scale,
    grade_at,
)
from hoverkit.feasibility.static.verdict import ranks
from hoverkit.model.requirements import DEFAULT_REQUIREMENTS, FlightRequirements
from hoverkit.numerics.linalg import fibonacci_sphere, null_space, numeric_rank
from hoverkit.numerics.tolerances import BEST_HOVER_GAP, STRICT_RTOL

BUNDLED_FIXED = [
    "beta-hexarotor",
    "collinear-hexarotor",
    "hummingbird",
    "octorotor-x",
    "omnicopter",
    "quadrotor-x",
    "tilted-hexarotor",
]


def best_of_case(vehicle: Vehicle, requirements: FlightRequirements):
    """``(case, best hover)`` of one failure case (``vehicle`` already without its rotors)."""
    case = check_case(vehicle, requirements=requirements, relaxed=False, force_sets=False)
    if not case.hovers:
        return case, None
    a = case.authority
    found = best_hover(
        vehicle,
        requirements,
        witness_direction=a.direction,
        witness_constant_set=a.constant_set,
        witness_u=case.static.u,
        witness_grade=case.witness_requirements,
    )
    return case, found


# --- the kernel ----------------------------------------------------------------------------------


def brute_band_max(a, t, target, half):
    """Brute force: the best interpolation of every pair at the band's ends, and every point
    inside the band."""
    best = -np.inf
    for x in (target - half, target + half):
        for i, j in itertools.product(range(len(a)), repeat=2):
            if a[i] >= x >= a[j]:
                lam = 1.0 if a[i] == a[j] else (x - a[j]) / (a[i] - a[j])
                best = max(best, t[j] + lam * (t[i] - t[j]))
    inside = np.abs(a - target) <= half
    if inside.any():
        best = max(best, t[inside].max())
    return best


def band_max(a, t, valid, target, half):
    """:func:`envelope_max` row by row, over each row's valid points."""
    out = np.empty(len(a))
    for r in range(len(a)):
        xs = np.ascontiguousarray(a[r, valid[r]], dtype=float)
        ys = np.ascontiguousarray(t[r, valid[r]], dtype=float)
        scratch = [np.empty(max(len(xs), 1)) for _ in range(3)]
        out[r] = envelope_max(xs, ys, len(xs), float(target[r]), float(half[r]), *scratch)
    return out


def test_band_max_matches_brute_force():
    rng = np.random.default_rng(3)
    rows, k = 300, 9
    a = rng.normal(size=(rows, k)) * 3
    a[::7, 3] = a[::7, 4]  # equal abscissae
    t = rng.normal(size=(rows, k))
    valid = rng.uniform(size=(rows, k)) < 0.8
    target = rng.normal(size=rows) * 2
    half = np.where(rng.uniform(size=rows) < 0.3, 0.0, rng.uniform(0, 2, size=rows))
    got = band_max(a, t, valid, target, half)
    for r in range(rows):
        want = brute_band_max(a[r, valid[r]], t[r, valid[r]], target[r], half[r])
        if np.isfinite(want):
            assert got[r] == pytest.approx(want, abs=1e-12), r
        else:
            assert got[r] == -np.inf, r


# --- never below the largest-bound-margin hover ----------------------------------------------


@pytest.mark.parametrize("name", BUNDLED_FIXED)
def test_best_hover_never_below_the_witness(name):
    """Every bundled fixed-rotor vehicle, every failure set of at most two rotors: the best
    hover's binding margin is at least the largest-bound-margin hover's, is its own grade's,
    within the proved upper bound, and certified (gap <= 1 % in the stated unit)."""
    vehicle = load_vehicle(name)
    seen = 0
    for k in (0, 1, 2):
        for failed in itertools.combinations(vehicle.ids, k):
            case, found = best_of_case(vehicle.without(failed), DEFAULT_REQUIREMENTS)
            if found is None:
                continue
            seen += 1
            assert found.status == "ok", (failed, found.reason)
            assert found.margin >= found.witness_margin, failed
            assert found.witness_margin == case.witness_requirements.binding_relative_margin
            assert found.margin == found.grade.binding_relative_margin
            # the verdict is graded at the best hover, the witness's grade beside it
            assert case.grade.binding_relative_margin == found.margin
            assert case.meets_requirements == found.meets_requirements
            assert case.grade.hover == ("witness" if found.coincides else "best_hover")
            assert found.margin <= found.upper_bound + 1e-12 * gap_scale(found.margin)
            assert found.certified, (failed, found.gap)
            if found.coincides:
                assert found.margin == found.witness_margin
                assert np.allclose(found.direction, case.authority.direction)
            else:  # its thrusts are a static hover along its direction
                v = vehicle.without(failed)
                u = np.array([found.u[i] for i in v.ids])
                assert np.allclose(v.moment_matrix @ u, 0.0, atol=1e-9)
                f = v.force_matrix @ u
                assert np.allclose(f, v.weight * found.direction, atol=1e-9)
                assert np.all(u >= v.lower - 1e-9) and np.all(u <= v.upper + 1e-9)
    assert seen > 0


def test_tilted_hexarotor_rotor_3_beats_its_witness():
    """The witness of rotor 3 failed holds rotor 6 at 0 N; a hover a little further round
    leaves more roll: the two do not coincide, and the JSON says so with both margins."""
    v = load_vehicle("tilted-hexarotor").without([3])
    case, found = best_of_case(v, DEFAULT_REQUIREMENTS)
    assert not found.coincides
    assert found.margin > found.witness_margin
    record = found.to_dict()
    assert record["coincides"] is False
    assert record["improvement"] == pytest.approx(found.margin - found.witness_margin)
    assert set(record["u"]) == {str(i) for i in v.ids}
    assert record["binding"] == found.grade.binding


def test_the_answer_is_independent_of_the_order_of_rotors_and_round_off():
    """The rotors listed in another order, or the mass moved by 1e-13 relative: the same
    margin, direction, constant set and coincidence."""
    v = load_vehicle("tilted-hexarotor").without([3])
    _, base = best_of_case(v, DEFAULT_REQUIREMENTS)
    shuffled = replace(v, rotors=tuple(reversed(v.rotors)))
    heavier = replace(v, mass=v.mass * (1 + 1e-13))
    for other in (shuffled, heavier):
        _, again = best_of_case(other, DEFAULT_REQUIREMENTS)
        assert again.coincides == base.coincides
        assert again.margin == pytest.approx(base.margin, rel=1e-9)
        assert np.allclose(again.direction, base.direction, atol=1e-7)
        assert again.constant_set.keys() == base.constant_set.keys()


def test_no_requirements_or_tiltable_units_are_not_applicable():
    v = load_vehicle("dual-tilt-trirotor")
    case = check_case(v, requirements=DEFAULT_REQUIREMENTS, relaxed=False, force_sets=False)
    found = best_hover(
        v,
        DEFAULT_REQUIREMENTS,
        witness_direction=np.array([0.0, 0.0, 1.0]),
        witness_constant_set={},
        witness_u=None,
        witness_grade=case.grade,
    )
    assert found.status == "not_applicable"
    assert "tiltable" in found.reason


# --- the certificate against a dense direction grid -------------------------------------------


def exact_margin(vehicle: Vehicle, requirements: FlightRequirements, d: np.ndarray):
    """``φ(d)``: the binding relative margin of the best static hover along ``d`` computed
    directly (``None``: no static hover along ``d``).  One hover input per direction
    (``F1`` one-to-one on ``ker F2``): solve it, hold the rotors not strictly inside ``H``;
    else the constant set is empty and a strict hover is an LP."""
    F1, F2 = vehicle.force_matrix, vehicle.moment_matrix
    N = null_space(F2)
    G = F1 @ N
    if numeric_rank(G, reference=float(np.linalg.norm(F1, 2))) == N.shape[1]:
        x, *_ = np.linalg.lstsq(G, vehicle.weight * d, rcond=None)
        if np.linalg.norm(G @ x - vehicle.weight * d) > 1e-9 * vehicle.weight:
            return None
        u = N @ x
        width = float(np.max(vehicle.hover_upper - vehicle.hover_lower))
        strict = STRICT_RTOL * width
        tol = 1e-10 * float(np.max(vehicle.upper - vehicle.lower))
        if np.any(u < vehicle.lower - tol) or np.any(u > vehicle.upper + tol):
            return None
        inside = (u > vehicle.hover_lower + strict) & (u < vehicle.hover_upper - strict)
        u = np.clip(u, vehicle.lower, vehicle.upper)
        held = {rid: float(u[k]) for k, rid in enumerate(vehicle.ids) if not inside[k]}
        if len(held) > vehicle.n - 4:
            return None
        r2, rw = ranks(F1[:, inside], F2[:, inside])
        if r2 != 3 or rw < 4:
            return None
    else:
        if _central_hover_input(vehicle, d) is None:
            return None
        held = {}
    return grade_at(vehicle, requirements, d, held).binding_relative_margin


def grid_of(vehicle: Vehicle, count: int) -> np.ndarray:
    """Directions of the domain: the sphere, the great circle of ``range F1 ker F2``, or its
    two points."""
    G = vehicle.force_matrix @ null_space(vehicle.moment_matrix)
    U, _, _ = np.linalg.svd(G, full_matrices=False)
    r = numeric_rank(G, reference=float(np.linalg.norm(vehicle.force_matrix, 2)))
    if r == 3:
        return fibonacci_sphere(count)
    if r == 2:
        angle = np.linspace(0, 2 * math.pi, count, endpoint=False)
        return np.outer(np.cos(angle), U[:, 0]) + np.outer(np.sin(angle), U[:, 1])
    return np.array([U[:, 0], -U[:, 0]])


REQUIREMENT_SETS = [
    DEFAULT_REQUIREMENTS,
    FlightRequirements(roll_accel_rad_s2=3.0, yaw_accel_rad_s2=0.5, max_tilt_deg=40.0),
    FlightRequirements(thrust_headroom=0.3, disturbance_moment_nm=0.05),
]


def certificate_failures(count: int, seed: int, directions: int) -> tuple[list[str], int]:
    """``count`` random vehicles that hover (4-8 rotors, half with a full inertia matrix;
    drawn until that many hover intact), each intact and with its first rotor failed, graded
    against one of :data:`REQUIREMENT_SETS`: every hover of a dense direction grid must lie
    at or below the proved upper bound, and a certified best hover within its gap of the
    grid's best.  Returns the failures and how many cases were checked."""
    rng = np.random.default_rng(seed)
    failures, checked, vehicles = [], 0, 0
    for k in range(20 * count):
        if vehicles == count:
            break
        vehicle = random_vehicle(rng, k)
        if k % 2:
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            inertia = q @ np.diag(rng.uniform(0.01, 0.05, size=3)) @ q.T
            vehicle = replace(vehicle, inertia=inertia)
        requirements = REQUIREMENT_SETS[k % len(REQUIREMENT_SETS)]
        for failed in ((), (vehicle.ids[0],)):
            v = vehicle.without(failed) if failed else vehicle
            case, found = best_of_case(v, requirements)
            if not failed:
                if found is None:
                    break
                vehicles += 1
            if found is None or found.status != "ok":
                continue
            checked += 1
            scale = gap_scale(found.margin)
            values = [exact_margin(v, requirements, d) for d in grid_of(v, directions)]
            values = [x for x in values if x is not None]
            top = max(values, default=-np.inf)
            if top > found.upper_bound + 1e-7 * scale:
                failures.append(f"{v.name} {failed}: grid {top} > bound {found.upper_bound}")
            if found.margin < found.witness_margin:
                failures.append(f"{v.name} {failed}: below the witness")
            if found.certified and top > found.margin + BEST_HOVER_GAP * scale + 1e-7 * scale:
                failures.append(f"{v.name} {failed}: grid {top} beats {found.margin} by > gap")
    assert vehicles == count, "too few random vehicles hover"
    return failures, checked


def test_certificate_against_a_direction_grid_quick():
    failures, checked = certificate_failures(3, seed=11, directions=120)
    assert checked >= 3
    assert not failures, failures


@pytest.mark.slow
def test_certificate_against_a_dense_direction_grid_on_50_random_vehicles():
    failures, checked = certificate_failures(50, seed=2026, directions=600)
    assert checked >= 50
    assert not failures, failures


# --- the commands ------------------------------------------------------------------------------


def test_check_reports_the_best_hover_beside_the_witness(cli):
    code, out, _ = cli("check", "tilted-hexarotor", "--failed", "3", "--json")
    record = json.loads(out)
    best = record["best_hover"]
    assert best["coincides"] is False
    assert best["margin"] > best["witness_margin"]
    assert best["witness_margin"] == record["witness_requirements"]["binding_relative_margin"]
    # the case is graded at the best hover; the largest-bound-margin hover's grade beside it
    assert record["requirements"]["binding_relative_margin"] == best["margin"]
    assert record["requirements"]["hover"] == "best_hover"
    assert record["witness_requirements"]["hover"] == "witness"
    roll = record["requirements"]["checks"]["roll-_accel"]
    assert roll["value"] == pytest.approx(best["checks"]["roll-_accel"]["value"], rel=1e-12)
    assert roll["value"] > record["witness_requirements"]["checks"]["roll-_accel"]["value"]
    code, out, _ = cli("check", "tilted-hexarotor", "--failed", "3")
    assert "best hover for the requirements (not the largest-bound-margin hover)" in out
    code, out, _ = cli("check", "tilted-hexarotor", "--failed", "3", "--no-requirements")
    assert "best hover" not in out


def test_allocate_hover_flies_the_best_hover_when_requirements_are_given(cli):
    v = load_vehicle("tilted-hexarotor").without([3])
    _, found = best_of_case(v, DEFAULT_REQUIREMENTS)
    base = ["allocate", "tilted-hexarotor", "--failed", "3", "--wrench", "hover", "--json"]
    code, out, _ = cli(
        *base, "--require-accel", "roll=4,pitch=4,yaw=1", "--require-headroom", "0.2"
    )
    record = json.loads(out)
    assert code == 0
    assert "best meets the flight requirements" in record["wanted_source"]
    wanted = np.array(record["wanted"][:3])
    assert np.allclose(wanted, v.weight * found.direction, atol=1e-9)
    code, out, _ = cli(*base)  # no requirements given: the largest-bound-margin hover
    record = json.loads(out)
    assert "the static hover of 'hoverkit check'" in record["wanted_source"]
    assert not np.allclose(np.array(record["wanted"][:3]), wanted, atol=1e-6)


def test_hover_point_flies_the_best_hover_with_requirements():
    from hoverkit.sim.controller import hover_point

    v = load_vehicle("tilted-hexarotor")
    plain = hover_point(v, [3])
    best = hover_point(v, [3], DEFAULT_REQUIREMENTS)
    assert plain.source == "static_hover"
    assert best.source == "best_hover"
    assert best.static_hover["best_hover"]["coincides"] is False
    u = np.array([best.u[i] for i in v.without([3]).ids])
    assert np.allclose(v.without([3]).moment_matrix @ u, 0.0, atol=1e-9)
    same = hover_point(v, [1], DEFAULT_REQUIREMENTS)  # they coincide: the witness is flown
    assert same.source == "static_hover"
    assert same.u == hover_point(v, [1]).u


def test_bench_best_hover_runs(cli):
    code, out, _ = cli("bench", "best-hover", "--repeat", "2", "--warmup", "0", "--json")
    record = json.loads(out)
    assert code == 0
    assert record["failed"] == [3] and record["certified"] and not record["coincides"]
    assert record["wall_ms"]["median"] > 0


def test_the_omnicopter_hovers_level_at_its_best_hover():
    """Its largest-bound-margin hover is tilted 87° and misses a 30° tilt limit; a level hover
    exists (body z, margin +100 %), and the best hover finds it."""
    requirements = FlightRequirements(max_tilt_deg=30.0)
    case, found = best_of_case(load_vehicle("omnicopter"), requirements)
    assert not case.witness_requirements.meets_requirements
    assert case.meets_requirements and case.grade.hover == "best_hover"  # graded there
    assert found.meets_requirements and not found.coincides
    assert found.tilt_deg == pytest.approx(0.0, abs=1e-9)
    assert found.margin == pytest.approx(1.0)
    assert found.certified


def test_audit_closed_loop_flies_the_best_hover_when_requirements_are_given():
    """audit --closed-loop with requirements flies each case on the hover that best meets
    them: the run's hover is the best hover's direction and thrusts (rotor 3 of the tilted
    hexarotor, where the two differ); without requirements the largest-bound-margin one."""
    from hoverkit.sim.closed_loop_audit import ClosedLoopOptions, _fly

    v = load_vehicle("tilted-hexarotor")
    _, found = best_of_case(v.without([3]), DEFAULT_REQUIREMENTS)
    assert not found.coincides
    options = ClosedLoopOptions(
        requirements=DEFAULT_REQUIREMENTS, ideal=True, hover_time_s=0.5, duration_s=1.5
    )
    assert options.to_dict()["requirements"] == DEFAULT_REQUIREMENTS.to_dict()
    flown = _fly(v, 3, 1, options, probe=True).hover
    assert flown.source == "best_hover"
    assert flown.u.keys() == found.u.keys()
    assert all(flown.u[i] == pytest.approx(found.u[i], abs=1e-9) for i in found.u)
    u = np.array([flown.u[i] for i in v.without([3]).ids])
    assert np.allclose(v.without([3]).force_matrix @ u, v.weight * found.direction, atol=1e-9)
    quick = ClosedLoopOptions(ideal=True, hover_time_s=0.5, duration_s=1.5)
    plain = _fly(v, 3, 1, quick, probe=True).hover
    assert plain.source == "static_hover"
    assert not np.allclose([plain.u[i] for i in found.u], [found.u[i] for i in found.u])


@pytest.mark.parametrize("name", ["tilted-hexarotor", "omnicopter"])
def test_which_hover_grades_a_case_does_not_follow_round_off(name):
    """The verdict is graded at the best hover only when it beats the witness by more than
    BEST_HOVER_COINCIDE_RTOL: the mass moved by 1e-13 relative, or the rotors listed in
    reverse, grade every single failure at the same hover with the same binding requirement,
    verdict and margin."""
    from hoverkit.feasibility.audit import audit

    vehicle = load_vehicle(name)
    requirements = (
        DEFAULT_REQUIREMENTS
        if name == "tilted-hexarotor"
        else FlightRequirements(roll_accel_rad_s2=4.0)
    )
    kw = {"max_failures": 1, "jobs": 1, "relaxed": False, "force_sets": False}
    runs = [
        audit(v, requirements=requirements, **kw)
        for v in (
            vehicle,
            replace(vehicle, mass=vehicle.mass * (1 + 1e-13)),
            replace(vehicle, mass=vehicle.mass * (1 - 1e-13)),
            replace(vehicle, rotors=tuple(reversed(vehicle.rotors))),
        )
    ]
    base = {c.failed: c for c in runs[0].cases}
    assert any(c.grade.hover == "best_hover" for c in base.values())  # the rule is exercised
    for other in runs[1:]:
        for c in other.cases:
            b = base[c.failed]
            assert c.grade.hover == b.grade.hover, c.failed
            assert c.grade.binding == b.grade.binding, c.failed
            assert c.meets_requirements == b.meets_requirements, c.failed
            assert c.grade.binding_relative_margin == pytest.approx(
                b.grade.binding_relative_margin, rel=1e-9, abs=1e-12
            )
        assert other.robustness == runs[0].robustness
