"""Rotor symmetries (``model/symmetry.py``) and the audit that analyses one failure set per orbit.

References: a brute force over every permutation of the rotors (each with its least-squares
orthogonal map, both signs of its determinant), the full audit (every failure set analysed on
its own), and the orbits of the tilted hexarotor's failure sets worked out by hand.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from hoverkit.errors import VehicleFileError
from hoverkit.feasibility.audit import AuditInterrupted, audit, failure_sets
from hoverkit.feasibility.static.verdict import witness_is_pinned
from hoverkit.formats.loading import bundled_vehicles, load_vehicle
from hoverkit.model.symmetry import failure_orbits, rotor_symmetries
from hoverkit.model.vehicle import Rotor, Vehicle
from hoverkit.study.design import base_document, build_design, design_document
from hoverkit.study.min_thrust import ThrustCheck
from hoverkit.study.row import design_row
from hoverkit.study.spec import parse_spec

FIXED = [n for n in bundled_vehicles() if not load_vehicle(n).tiltable]


def _brute_force(vehicle: Vehicle) -> set[tuple[int, ...]]:
    """Every permutation ``pi`` with an orthogonal ``Q``: ``F1 P = Q F1``, ``F2 P = det Q Q F2``
    and the same bounds, by trying all ``n!``."""
    f, m = np.asarray(vehicle.force_matrix), np.asarray(vehicle.moment_matrix)
    bounds = np.vstack([vehicle.lower, vehicle.upper, vehicle.hover_lower, vehicle.hover_upper])
    found = set()
    for perm in itertools.permutations(range(vehicle.n)):
        p = list(perm)
        if not np.allclose(bounds[:, p], bounds, rtol=0, atol=1e-12):
            continue
        for sign in (1.0, -1.0):
            x, y = np.hstack([f, sign * m]), np.hstack([f[:, p], m[:, p]])
            u, _, vt = np.linalg.svd(y @ x.T)
            q = u @ vt
            if np.linalg.det(q) * sign > 0 and np.max(np.abs(q @ x - y)) < 1e-10:
                found.add(perm)
    return found


def _as_positions(vehicle: Vehicle, symmetries) -> set[tuple[int, ...]]:
    ids = vehicle.ids
    return {tuple(ids.index(s.image[i]) for i in ids) for s in symmetries}


def _rotated(vehicle: Vehicle, q: np.ndarray) -> Vehicle:
    """The same vehicle in other body axes (positions and thrust axes through ``q``)."""
    rotors = tuple(
        Rotor(
            id=r.id,
            position=tuple(q @ np.array(r.position)),
            axis=tuple(q @ np.array(r.axis)),
            spin=r.spin,
            drag_to_thrust=r.drag_to_thrust,
            thrust=r.thrust,
            hover=r.hover,
        )
        for r in vehicle.rotors
    )
    return Vehicle(name="rotated", mass=vehicle.mass, inertia=vehicle.inertia, rotors=rotors)


def _moved(vehicle: Vehicle, rotor_id: int, **change) -> Vehicle:
    rotors = tuple(
        Rotor(**{**r.__dict__, **change}) if r.id == rotor_id else r for r in vehicle.rotors
    )
    return Vehicle(name="moved", mass=vehicle.mass, inertia=vehicle.inertia, rotors=rotors)


# --- the symmetries ----------------------------------------------------------------------------
def test_the_tilted_hexarotor_has_the_six_symmetries_of_its_pattern():
    v = load_vehicle("tilted-hexarotor")
    symmetries = rotor_symmetries(v)
    assert symmetries[0].image == {i: i for i in v.ids}
    assert sorted(s.proper for s in symmetries) == [False] * 3 + [True] * 3
    # the rotations by 120 and 240 deg, the three mirrors between neighbouring arms
    assert {tuple(s.image[i] for i in v.ids) for s in symmetries} == {
        (1, 2, 3, 4, 5, 6),
        (3, 4, 5, 6, 1, 2),
        (5, 6, 1, 2, 3, 4),
        (2, 1, 6, 5, 4, 3),
        (4, 3, 2, 1, 6, 5),
        (6, 5, 4, 3, 2, 1),
    }
    for s in symmetries:  # Q is orthogonal and carries every column onto its image's
        q, p = s.axes, [v.index(s.image[i]) for i in v.ids]
        sign = np.linalg.det(q)
        np.testing.assert_allclose(q.T @ q, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(q @ v.force_matrix, v.force_matrix[:, p], atol=1e-12)
        np.testing.assert_allclose(sign * q @ v.moment_matrix, v.moment_matrix[:, p], atol=1e-12)


@pytest.mark.parametrize("name", [n for n in FIXED if load_vehicle(n).n <= 6])
def test_the_symmetries_are_those_of_a_brute_force(name):
    v = load_vehicle(name)
    assert _as_positions(v, rotor_symmetries(v)) == _brute_force(v)


def test_other_body_axes_keep_the_symmetries_and_a_moved_rotor_breaks_them():
    v = load_vehicle("tilted-hexarotor")
    c, s = math.cos(0.7), math.sin(0.7)
    q = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert _as_positions(_rotated(v, q), rotor_symmetries(_rotated(v, q))) == _brute_force(v)
    r3 = v.rotor(3)
    nudged = _moved(v, 3, position=(r3.position[0] + 1e-9, *r3.position[1:]))
    assert len(rotor_symmetries(nudged)) == 1  # no symmetry fixes rotor 3: the identity alone
    stronger = _moved(v, 3, thrust=(0.0, r3.thrust[1] + 1e-6), hover=r3.hover)
    assert len(rotor_symmetries(stronger)) == 1
    flipped = _moved(v, 3, spin=-r3.spin)
    assert _as_positions(flipped, rotor_symmetries(flipped)) == _brute_force(flipped)


@pytest.mark.parametrize(
    ("name", "count"),
    [("quadrotor-x", 4), ("octorotor-x", 8), ("tilted-hexarotor", 6), ("radial-tilt-trirotor", 1)],
)
def test_symmetry_counts_of_bundled_vehicles(name, count):
    assert len(rotor_symmetries(load_vehicle(name))) == count


def test_the_hexarotor_failure_sets_fall_into_the_orbits_worked_out_by_hand():
    v = load_vehicle("tilted-hexarotor")
    orbits = failure_orbits(list(failure_sets(v, 2)), rotor_symmetries(v))
    assert orbits == [
        ((), ()),
        ((1,), ((2,), (3,), (4,), (5,), (6,))),
        ((1, 2), ((3, 4), (5, 6))),  # neighbours tilted (+, -) counter-clockwise
        ((1, 3), ((1, 5), (2, 4), (2, 6), (3, 5), (4, 6))),  # two apart
        ((1, 4), ((2, 5), (3, 6))),  # opposite
        ((1, 6), ((2, 3), (4, 5))),  # neighbours tilted (-, +)
    ]


def test_orbits_need_every_image_listed():
    v = load_vehicle("tilted-hexarotor")
    with pytest.raises(ValueError, match=r"images of \(1,\) not listed"):
        failure_orbits([(), (1,), (2,)], rotor_symmetries(v))


# --- the audit by symmetry ----------------------------------------------------------------------
def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def _same_row(a: dict, b: dict) -> None:
    """Two sweep rows agree: floats to 1e-9, everything else exactly."""
    assert a.keys() == b.keys()
    for key, value in b.items():
        if isinstance(value, float):
            assert _same(a[key], value), key
        else:
            assert a[key] == value, key


@pytest.mark.parametrize("name", FIXED)
def test_an_audit_by_symmetry_answers_every_set_as_the_full_audit(name):
    v = load_vehicle(name)
    full = audit(v, max_failures=2, jobs=1, relaxed=False, force_sets=False)
    short = audit(v, max_failures=2, jobs=1, relaxed=False, force_sets=False, by_symmetry=True)
    answer = {f: c for c in short.cases for f in c.answers_for}
    assert sorted(answer) == sorted(c.failed for c in full.cases)  # every set, once
    assert len(short.cases) == len(failure_orbits(list(answer), rotor_symmetries(v)))
    for case in full.cases:
        other = answer[case.failed]
        assert (other.status, other.verdict) == (case.status, case.verdict), case.failed
        assert _same(other.static.bound_margin_n, case.static.bound_margin_n), case.failed
        assert _same(other.moment_authority_nm, case.moment_authority_nm), case.failed
        if case.authority is not None:
            assert _same(other.authority.moment_authority_pct, case.authority.moment_authority_pct)
            assert other.marginal == case.marginal
    for summary in ("robustness", "tolerates_failures", "tolerates_failures_exact", "status"):
        assert getattr(short, summary) == getattr(full, summary), summary
    assert short.counts() == full.counts()
    assert short.worst_case.failed == full.worst_case.failed
    assert sorted(f for c in short.marginal_cases for f in c.answers_for) == sorted(
        c.failed for c in full.marginal_cases
    )
    record = short.to_dict()
    assert record["counts"] == full.to_dict()["counts"]
    assert sorted(map(tuple, record["marginal_cases"])) == sorted(
        map(tuple, full.to_dict()["marginal_cases"])
    )


@pytest.mark.parametrize(
    ("overrides", "max_failures"),
    [
        ({"rotor_defaults.hover_margin": 0.2, "mass": 4.2}, 1),
        ({"rotor_defaults.hover_margin": 0.2, "mass": 1.8}, 2),
        ({"rotor_defaults.hover_margin": 0.1, "mass": 2.88}, 3),
        ({}, 3),
    ],
)
def test_a_hover_whose_constant_set_ties_leaves_its_orbit_to_each_set(overrides, max_failures):
    """Octorotors whose best hover can hold one of several constant sets: the authority is at
    the witness the search picks (the lowest ids), which is no image of another set's, so such
    an orbit is analysed set by set and the rows agree."""
    base, path = base_document("octorotor-x")
    v = build_design(base, overrides, str(path))
    rows = [
        design_row(
            lambda: v, max_failures=max_failures, force_sets=False, relaxed=False, by_symmetry=s
        )
        for s in (True, False)
    ]
    _same_row(rows[0], rows[1])
    short = audit(
        v, max_failures=max_failures, jobs=1, relaxed=False, force_sets=False, by_symmetry=True
    )
    for case in short.cases:
        if case.symmetric_images and case.hovers:
            assert "tied_constant_sets" not in case.static.evidence
    tied = [c for c in short.cases if "tied_constant_sets" in c.static.evidence]
    assert tied and all(not c.symmetric_images for c in tied)


def test_rotor_ids_out_of_column_order_give_the_orbits_and_the_audit(write_file):
    path = write_file(
        """name = "unsorted-quad"
mass = 1.0
inertia = [0.01, 0.01, 0.02]
[rotor_defaults]
thrust = [0.0, 8.0]
drag_to_thrust = 0.015
"""
        + "".join(
            f"[[rotor]]\nid = {i}\nposition = [{x}, {y}, 0.0]\nspin = {s}\n"
            for i, x, y, s in [
                (2, -0.2, 0.2, -1),
                (1, 0.2, 0.2, 1),
                (3, -0.2, -0.2, 1),
                (4, 0.2, -0.2, -1),
            ]
        )
    )
    v = load_vehicle(path)
    sets = list(failure_sets(v, 2))
    orbits = failure_orbits(sets, rotor_symmetries(v))
    assert sorted(f for first, others in orbits for f in (first, *others)) == sorted(sets)
    full = audit(v, max_failures=2, jobs=1, relaxed=False, force_sets=False)
    short = audit(v, max_failures=2, jobs=1, relaxed=False, force_sets=False, by_symmetry=True)
    assert short.status == full.status == "answered"
    assert (short.robustness, short.counts()) == (full.robustness, full.counts())
    order = [c.failed for c in full.cases]  # the cases by symmetry come in audit order
    assert [c.failed for c in short.cases] == sorted(
        (c.failed for c in short.cases), key=order.index
    )
    full_json, short_json = full.to_dict(), short.to_dict()
    assert short_json["marginal_cases"] == full_json["marginal_cases"]


def test_the_worst_case_of_symmetric_sets_is_the_first_of_its_orbit():
    """Sets of one orbit whose values differ by round-off tie: the worst case is the first of
    them in audit order, by symmetry and in the full audit alike."""
    from dataclasses import replace

    v = replace(load_vehicle("tilted-hexarotor"), mass=2.0000000000988134)
    full = audit(v, max_failures=1, jobs=1, relaxed=False, force_sets=False)
    short = audit(v, max_failures=1, jobs=1, relaxed=False, force_sets=False, by_symmetry=True)
    assert full.worst_case.failed == short.worst_case.failed == (1,)
    assert full.least_authority_case.failed == (1,)


def test_the_json_of_a_case_by_symmetry_lists_its_images():
    v = load_vehicle("tilted-hexarotor")
    result = audit(v, max_failures=1, jobs=1, relaxed=False, force_sets=False, by_symmetry=True)
    assert [c.failed for c in result.cases] == [(), (1,)]
    single = result.to_dict()["cases"][1]
    assert single["failed"] == [1] and single["symmetric_images"] == [[2], [3], [4], [5], [6]]
    assert "symmetric_images" not in result.to_dict()["cases"][0]
    assert result.robustness == "fully robust" and result.counts()["static"] == 7


def test_with_relaxed_hover_or_force_sets_every_set_is_analysed():
    v = load_vehicle("tilted-hexarotor")
    for options in ({"relaxed": True, "force_sets": False}, {"relaxed": False, "force_sets": True}):
        result = audit(v, max_failures=1, jobs=1, by_symmetry=True, **options)
        assert len(result.cases) == 7 and not any(c.symmetric_images for c in result.cases)


def test_a_sweep_row_by_symmetry_is_the_row_of_the_full_audit():
    ranges = {
        "ring.alpha": [-10.0, 45.0],
        "ring.beta": [-5.0, 20.0],
        "rotor_defaults.thrust[1]": [6.0, 14.0],
        "mass": [1.5, 3.5],
    }
    sample = {"method": "lhs", "n": 12, "seed": 3, "ranges": ranges}
    spec = parse_spec({"base": "tilted-hexarotor", "sample": sample})
    base, path = base_document("tilted-hexarotor")
    designs = [*spec.designs(), {"ring.alpha": 30.0, "rotor.3.beta": 0.0}]  # the last: no symmetry
    for overrides in designs:
        vehicle = build_design(base, overrides, str(path))
        rows = [
            design_row(
                lambda v=vehicle: v, max_failures=2, force_sets=False, relaxed=False, by_symmetry=s
            )
            for s in (True, False)
        ]
        _same_row(rows[0], rows[1])


def test_an_interrupted_audit_by_symmetry_leaves_the_images_of_a_set_not_run_not_run():
    v = load_vehicle("tilted-hexarotor")

    def stop_after_intact(done: int, total: int) -> None:
        assert total == 6  # the orbits of the sets of <= 2 failed rotors
        if done == 1:
            raise KeyboardInterrupt

    with pytest.raises(AuditInterrupted) as stopped:
        audit(
            v,
            max_failures=2,
            jobs=1,
            relaxed=False,
            force_sets=False,
            by_symmetry=True,
            progress=stop_after_intact,
        )
    partial = stopped.value.partial
    assert [c.failed for c in partial.cases] == [()]
    assert list(partial.not_run) == list(failure_sets(v, 2))[1:]  # every other set, in order
    assert partial.robustness == "undetermined" and partial.status == "not_answered"


# --- every PX4 airframe -------------------------------------------------------------------------
PX4 = Path(__file__).parent / "data" / "px4_airframes"


def _px4_fixed_rotor_airframes():
    for path in sorted(PX4.glob("*/*.params")):
        try:
            vehicle = load_vehicle(path, mass=1.0)
        except VehicleFileError:
            continue  # the airframes PX4 itself cannot read (tests/test_px4_airframes.py)
        if not vehicle.tiltable and vehicle.n <= 8:
            yield pytest.param(path, id=path.name[: -len(".params")])


@pytest.mark.slow
@pytest.mark.parametrize("path", list(_px4_fixed_rotor_airframes()))
def test_px4_airframes_symmetries_are_the_brute_force_ones_and_the_audits_agree(path):
    v = load_vehicle(path, mass=1.0)
    v = load_vehicle(path, mass=sum(r.thrust[1] for r in v.rotors) / (2.5 * v.gravity))
    assert _as_positions(v, rotor_symmetries(v)) == _brute_force(v)
    full = audit(v, max_failures=1, jobs=1, relaxed=False, force_sets=False)
    short = audit(v, max_failures=1, jobs=1, relaxed=False, force_sets=False, by_symmetry=True)
    answer = {f: c for c in short.cases for f in c.answers_for}
    for case in full.cases:
        other = answer[case.failed]
        assert other.verdict == case.verdict, case.failed
        assert _same(other.static.bound_margin_n, case.static.bound_margin_n), case.failed
        assert _same(other.moment_authority_nm, case.moment_authority_nm), case.failed
    assert (short.robustness, short.counts()) == (full.robustness, full.counts())


# --- witnesses that are one choice of several -----------------------------------------------------
SLIDING = {  # eight rotors on a ring: each single failure holds one rotor that can slide
    "ring.count": 8,
    "ring.spin": "alternate",
    "rotor_defaults.hover_margin": 0.22039398047282532,
    "ring.beta": -9.02532743281731,
    "mass": 3.7659688657139343,
}


def test_a_held_rotor_that_can_slide_is_not_pinned_and_leaves_its_orbit_to_each_set():
    base, path = base_document("quadrotor-x")
    v = build_design(base, SLIDING, str(path))
    one = audit(v, max_failures=1, jobs=1, relaxed=False, force_sets=False)
    by_set = {c.failed: c for c in one.cases}
    # the held rotor can slide at the same direction and margin (the walk's first vertex held
    # it at 7.52 N in one set and 7.69 N in another); the witness is the central hover of each
    # set, so the orbit's sets now agree, but the audit by symmetry still checks each set
    held = {f: next(iter(by_set[f].static.constant_set.values())) for f in [(1,), (3,)]}
    assert held[(1,)] == pytest.approx(held[(3,)], rel=1e-9)
    assert by_set[(1,)].moment_authority_nm == pytest.approx(
        by_set[(3,)].moment_authority_nm, rel=1e-7
    )
    assert not witness_is_pinned(v.without((1,)), by_set[(1,)].static)
    hexa = load_vehicle("tilted-hexarotor").without((1,))
    assert witness_is_pinned(hexa, audit(hexa, max_failures=0, jobs=1).cases[0].static)
    rows = [
        design_row(lambda: v, max_failures=1, force_sets=False, relaxed=False, by_symmetry=s)
        for s in (True, False)
    ]
    _same_row(rows[0], rows[1])
    doc = design_document(base, SLIDING)
    for threshold, passes in ((35.2, True), (35.4, False)):  # every set: 35.31 % of intact
        checks = [ThrustCheck(doc, str(path), 1, threshold, by_symmetry=s) for s in (True, False)]
        assert checks[0](checks[0].base_tw) is checks[1](checks[1].base_tw) is passes


def test_the_worst_case_ties_to_the_solvers_accuracy():
    """Witnesses from the low-thrust SOCP agree to about 1e-9 across an orbit: a tie."""
    base, path = base_document("octorotor-x")
    overrides = {"ring.alpha": 26.717035697679975, "ring.beta": 14.470862241161775}
    v = build_design(base, {**overrides, "mass": 1.1088406308493433}, str(path))
    rows = [
        design_row(lambda: v, max_failures=1, force_sets=False, relaxed=False, by_symmetry=s)
        for s in (True, False)
    ]
    assert rows[0]["worst_case"] == rows[1]["worst_case"] == "1"
    _same_row(rows[0], rows[1])


@pytest.mark.parametrize(
    "overrides",
    [
        {"rotor.1.thrust": [-3.0, 1.0], "rotor.4.thrust": [-3.0, 1.0], "mass": 0.5},
        {"rotor.5.thrust": [2.0, 4.0], "rotor.8.thrust": [2.0, 4.0], "mass": 0.8},
    ],
)
def test_a_hover_at_the_last_margin_of_the_box_leaves_its_orbit_to_each_set(overrides):
    """The omnicopter with two narrow rotors: a hover whose margin is the largest any
    zero-moment input has (the last face of the shrinking box) can point in many directions,
    so its witness is one of them and the authority at it differs within the orbit."""
    base, path = base_document("omnicopter")
    v = build_design(base, overrides, str(path))
    full = audit(v, max_failures=1, jobs=1, relaxed=False, force_sets=False)
    at_last = [
        c for c in full.cases if c.hovers and not witness_is_pinned(v.without(c.failed), c.static)
    ]
    assert at_last and all(not c.static.constant_set for c in at_last)  # no rotor held
    rows = [
        design_row(lambda: v, max_failures=1, force_sets=False, relaxed=False, by_symmetry=s)
        for s in (True, False)
    ]
    _same_row(rows[0], rows[1])


def test_pinning_by_walk_and_rank_answers_as_the_lps_do(monkeypatch):
    """``witness_is_pinned`` reads the last margin off the vertex walk and skips the held
    rotors' LPs where ``[F2; F1]`` is one-to-one; with both forced back to LPs (the walk
    reported incomplete, every rank taken as deficient) it answers the same, on every bundled
    fixed-rotor vehicle intact and with each rotor failed, on the sliding ring and on the
    omnicopter whose hover sits at the box's last margin."""
    import hoverkit.feasibility.static.verdict as verdict
    from hoverkit.feasibility.static.verdict import static_hover

    base, path = base_document("omnicopter")
    vehicles = [load_vehicle(n) for n in FIXED]
    qbase, qpath = base_document("quadrotor-x")
    vehicles.append(build_design(qbase, SLIDING, str(qpath)))
    vehicles.append(
        build_design(base, {"rotor.1.thrust": [-3.0, 1.0], "rotor.4.thrust": [-3.0, 1.0],
                            "mass": 0.5}, str(path))
    )  # fmt: skip
    cases = []
    for v in vehicles:
        for failed in [(), *((i,) for i in v.ids)]:
            w = v.without(failed)
            s = static_hover(w)
            if s.feasible:
                cases.append((w, s))
    fast = [witness_is_pinned(w, s) for w, s in cases]
    monkeypatch.setattr(verdict, "last_margin", lambda p: (-np.inf, False))
    monkeypatch.setattr(verdict, "numeric_rank", lambda m, **k: 0)
    slow = [witness_is_pinned(w, s) for w, s in cases]
    assert fast == slow
    assert len(cases) > 50 and any(fast) and not all(fast)
    assert any(s.constant_set for _, s in cases)


def test_the_shared_symmetries_cannot_be_changed_by_a_caller():
    """rotor_symmetries answers every caller about one vehicle with the same objects: their
    axes are read-only, so no caller can change another's."""
    v = load_vehicle("tilted-hexarotor")
    found = rotor_symmetries(v)
    assert rotor_symmetries(v) is found
    for sym in found:
        with pytest.raises(ValueError, match="read-only"):
            sym.axes[0, 0] = 2.0
