"""Failure audits: enumeration order, robustness classes, summaries, parallel runs."""

from __future__ import annotations

import pytest

from hoverkit.alloc import OptionError, load_vehicle
from hoverkit.feasibility.audit import audit, failure_sets


def test_failure_sets_are_ordered_by_size_then_ids():
    v = load_vehicle("quadrotor-x")
    sets = list(failure_sets(v, 2))
    assert sets[:6] == [(), (1,), (2,), (3,), (4,), (1, 2)]
    assert len(sets) == 1 + 4 + 6
    assert len(list(failure_sets(v, 9))) == 2**4 - 1  # never every rotor


def test_failure_sets_keep_ids_after_failures():
    v = load_vehicle("tilted-hexarotor").without({2})
    assert list(failure_sets(v, 1))[1:] == [(1,), (3,), (4,), (5,), (6,)]


@pytest.mark.parametrize(
    ("name", "robustness", "tolerates"),
    [
        ("tilted-hexarotor", "fully robust", 1),
        ("beta-hexarotor", "fully robust", 1),
        ("collinear-hexarotor", "fully vulnerable", 0),
        ("quadrotor-x", "fully vulnerable", 0),
    ],
)
def test_robustness_classes_of_bundled_vehicles(name, robustness, tolerates):
    result = audit(load_vehicle(name), max_failures=1, jobs=1)
    assert result.robustness == robustness
    assert result.tolerates_failures == tolerates


def test_partially_robust():
    """A tilted hexarotor with 8 N rotors and a weak rotor 1 (3 N): it survives losing rotor 1
    or its opposite 4 (that pair is switched off), not any other rotor, whose opposite would have
    to be switched off while the weak rotor 1 carries a full share."""
    from hoverkit.alloc.vehicle_file import parse_vehicle

    v = parse_vehicle(
        {
            "name": "lopsided",
            "mass": 2.0,
            "inertia": [0.05, 0.05, 0.09],
            "rotor_defaults": {"thrust": [0.0, 8.0], "hover_margin": 0.05, "drag_to_thrust": 0.016},
            "ring": {"count": 6, "radius": 0.4, "beta": 10.0, "alpha": 35.0},
            "rotor": [{"id": 1, "thrust": [0.0, 3.0], "hover_margin": 0.05}],
        }
    )
    result = audit(v, max_failures=1, jobs=1)
    verdicts = [c.static.feasible for c in result.cases[1:]]
    assert verdicts == [True, False, False, True, False, False]
    assert result.robustness == "partially robust"


def test_summary_worst_case_and_counts():
    result = audit(load_vehicle("tilted-hexarotor"), max_failures=2, jobs=1)
    assert len(result.cases) == 1 + 6 + 15
    counts = result.counts()
    assert sum(counts.values()) == 22 and counts["relaxed"] == 0
    worst = result.worst_case
    assert worst.failed  # a failure case, not the healthy vehicle
    feasible_margins = [c.static.margin_n for c in result.cases if c.failed and c.static.feasible]
    if not worst.static.feasible:
        assert counts["none"] > 0
    else:
        assert worst.static.margin_n == min(feasible_margins)
    assert result.tolerates_failures == (2 if counts["none"] == 0 else 1)


def test_parallel_audit_equals_serial():
    v = load_vehicle("octorotor-x")
    serial = audit(v, max_failures=2, jobs=1)
    parallel = audit(v, max_failures=2, jobs=2)
    assert [c.failed for c in serial.cases] == [c.failed for c in parallel.cases]
    for a, b in zip(serial.cases, parallel.cases, strict=True):
        assert a.static.status == b.static.status
        assert (
            a.static.margin_n == pytest.approx(b.static.margin_n, nan_ok=True)
            if a.static.margin_n is not None
            else b.static.margin_n is None
        )


def test_progress_is_reported():
    seen = []
    audit(
        load_vehicle("quadrotor-x"),
        max_failures=1,
        jobs=1,
        progress=lambda done, total: seen.append((done, total)),
    )
    assert seen == [(k, 5) for k in range(1, 6)]


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"max_failures": -1}, "max_failures -1"),
        ({"max_failures": 1.5}, "max_failures 1.5"),
        ({"jobs": 0}, "jobs 0"),
    ],
)
def test_bad_options(options, match):
    with pytest.raises(OptionError, match=match):
        audit(load_vehicle("quadrotor-x"), **options)
