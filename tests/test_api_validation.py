"""Every public entry point of ``hoverkit.__all__`` refuses an argument of the wrong type with
an ``OptionError`` (a ``HoverkitError``) naming the function, the argument, the value's type
and the fix -- never an AttributeError from deep inside; wrenches are six real numbers (no
strings, no booleans, no flattening) for ``allocate`` and the real-time allocator alike."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

import hoverkit as hk
from hoverkit.arguments import (
    choice,
    count,
    fraction,
    non_negative_finite,
    positive_finite,
)

HOVER = [0.0, 0.0, 14.7, 0.0, 0.0, 0.0]

#: public function -> the arguments after the bad first one (valid ones)
REST = {
    "allocate": (HOVER,),
    "audit": (),
    "build_report": ("quadrotor-x",),
    "closed_loop_audit": (),
    "control_authority": ([0.0, 0.0, 1.0],),
    "export_c": ("out",),
    "force_set": (),
    "force_set_summary": (),
    "relaxed_hover": (),
    "rotor_symmetries": (),
    "simulate": ({1: 1.0},),
    "static_hover": (),
    "tiltable_static_hover": (),
    "RealtimeAllocator": (),
}
BAD_VEHICLES = [
    (None, "None"),
    ("quadrotor-x", "str 'quadrotor-x'"),
    (3, "int 3"),
    ([1, 2], "list"),
]


def test_every_public_function_that_takes_a_vehicle_is_in_the_table():
    takes_vehicle = {
        name
        for name in hk.__all__
        if name != "__version__"
        and callable(obj := getattr(hk, name))
        and not (inspect.isclass(obj) and name != "RealtimeAllocator")
        and next(iter(inspect.signature(obj).parameters), None) == "vehicle"
    }
    assert takes_vehicle == set(REST)


@pytest.mark.parametrize(("bad", "shown"), BAD_VEHICLES)
@pytest.mark.parametrize("name", sorted(REST))
def test_a_vehicle_argument_of_the_wrong_type_is_an_option_error(name, bad, shown, tmp_path):
    function = getattr(hk, name)
    rest = tuple(str(tmp_path / "out") if r == "out" else r for r in REST[name])
    with pytest.raises(hk.OptionError, match=rf"{name}: vehicle is {shown}.*not a Vehicle") as e:
        function(bad, *rest)
    assert "pass a Vehicle: hoverkit.load_vehicle(" in str(e.value)
    assert isinstance(e.value, hk.HoverkitError)
    assert not any(tmp_path.iterdir())  # refused before anything is written


def test_a_name_given_for_a_vehicle_is_shown_in_the_fix():
    with pytest.raises(hk.OptionError) as e:
        hk.static_hover("quadrotor-x")
    assert str(e.value) == (
        "static_hover: vehicle is str 'quadrotor-x', not a Vehicle; "
        "pass a Vehicle: hoverkit.load_vehicle('quadrotor-x')"
    )


def test_the_vehicle_may_be_given_by_keyword_and_is_checked_there_too():
    v = hk.load_vehicle("quadrotor-x")
    assert hk.rotor_symmetries(vehicle=v)
    with pytest.raises(hk.OptionError, match="rotor_symmetries: vehicle is None"):
        hk.rotor_symmetries(vehicle=None)


@pytest.mark.parametrize("bad", [None, "report", 1])
def test_render_html_refuses_what_is_not_a_design_report(bad):
    with pytest.raises(hk.OptionError, match=r"render_html: report is .*not a DesignReport; pass"):
        hk.render_html(bad)


# --- wrenches -------------------------------------------------------------------------------
BAD_WRENCHES = [
    (["0"] * 6, r"fx is str '0'"),
    ([True] * 6, r"fx is bool True"),
    ([0, 0, np.bool_(True), 0, 0, 0], r"fz is bool"),
    ([0, 0, 14.7, 0, 0, 1j], r"mz is complex"),
    ([[0, 0, 14.7], [0, 0, 0]], r"fx is list"),
    (np.zeros((2, 3)), r"array of shape \(2, 3\).*never flattened"),
    (np.zeros((6, 1)), r"array of shape \(6, 1\)"),
    (np.ones(6, dtype=bool), r"array of bool"),
    (np.array(["0"] * 6), r"array of <U1"),
    ("0,0,14.7,0,0,0", r"is not 6 numbers"),
    (b"abcdef", r"is not 6 numbers"),
    (None, r"is not 6 numbers"),
    (14.7, r"is not 6 numbers"),
    ([0, 0, 14.7], r"has 3 entries; give 6"),
    (np.zeros(7), r"has 7 entries; give 6"),
]


@pytest.fixture(scope="module")
def quad():
    return hk.load_vehicle("quadrotor-x")


@pytest.mark.parametrize(("wrench", "match"), BAD_WRENCHES)
def test_allocate_refuses_what_is_not_six_real_numbers(quad, wrench, match):
    with pytest.raises(hk.OptionError, match=match):
        hk.allocate(quad, wrench)


@pytest.mark.parametrize(("wrench", "match"), BAD_WRENCHES)
def test_the_realtime_allocator_refuses_what_is_not_six_real_numbers(quad, wrench, match):
    r = hk.RealtimeAllocator(quad)
    before = r.allocate(np.array(HOVER)).copy()
    with pytest.raises(hk.OptionError, match=match):
        r.allocate(wrench)
    np.testing.assert_array_equal(r.u, before)  # nothing computed


@pytest.mark.parametrize(
    "wrench", [[0, 0, 14.7, 0, 0, float("nan")], [0, 0, float("inf"), 0, 0, 0]]
)
def test_allocate_refuses_non_finite_naming_the_axis(quad, wrench):
    with pytest.raises(hk.OptionError, match=r"must be 6 finite numbers .*: (mz is nan|fz is inf)"):
        hk.allocate(quad, wrench)


def test_the_realtime_allocator_answers_non_finite_with_invalid_input(quad):
    r = hk.RealtimeAllocator(quad)
    r.allocate([0, 0, 14.7, 0, 0, float("nan")])
    assert r.status_name == "invalid_input"


@pytest.mark.parametrize(
    "wrench",
    [
        HOVER,
        tuple(HOVER),
        np.array(HOVER),
        np.array(HOVER, dtype=np.float32),
        np.array([0, 0, 15, 0, 0, 0]),
        [np.float64(0), np.int64(0), np.float32(14.7), 0, 0, 0],
        np.array(HOVER, dtype=object),
    ],
)
def test_numbers_of_any_real_kind_are_a_wrench(quad, wrench):
    got = hk.allocate(quad, wrench)
    assert got.status == "ok"
    np.testing.assert_allclose(got.achieved, np.asarray(wrench, dtype=float), atol=1e-5)
    r = hk.RealtimeAllocator(quad)
    r.allocate(wrench)
    assert r.status_name == "ok"


# --- the scalar rules of api/arguments.py: count, positive_finite, fraction, choice ----------
NAN = float("nan")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: count("runs", -2, low=1), r"runs -2 must be an integer >= 1; give a whole number"),
        (lambda: count("runs", 0, low=1, high=9), r"runs 0 must be an integer >= 1 and <= 9"),
        (lambda: count("runs", 10, low=1, high=9), r"runs 10 must be an integer >= 1 and <= 9"),
        (lambda: count("runs", 2.0, low=1), r"runs 2\.0 must be an integer >= 1"),
        (lambda: count("runs", True, low=1), r"runs True must be an integer >= 1"),
        (lambda: count("runs", "3", low=1), r"runs '3' must be an integer >= 1"),
        (lambda: positive_finite("dt", 0.0, unit="s"), r"dt 0\.0 must be finite and > 0 \(s\)"),
        (lambda: positive_finite("dt", -1), r"dt -1 must be finite and > 0; give a finite dt > 0"),
        (lambda: positive_finite("dt", NAN), r"dt nan must be finite and > 0"),
        (lambda: positive_finite("dt", math.inf), r"dt inf must be finite and > 0"),
        (
            lambda: positive_finite("dt", "x"),
            r"dt 'x' is not a number: it must be finite and > 0; give a finite dt > 0",
        ),
        (lambda: positive_finite("dt", False), r"dt False is not a number"),
        (lambda: positive_finite("dt", None), r"dt None is not a number"),
        (
            lambda: non_negative_finite("lag", -0.5, unit="s"),
            r"lag -0\.5 must be finite and >= 0 \(s\)",
        ),
        (
            lambda: non_negative_finite("lag", NAN),
            r"lag nan must be finite and >= 0; give a finite lag",
        ),
        (
            lambda: non_negative_finite("lag", "1"),
            r"lag '1' is not a number: it must be finite and >= 0",
        ),
        (lambda: fraction("share", NAN), r"share nan must be between 0 and 1; give a fraction"),
        (lambda: fraction("share", 1.5), r"share 1\.5 must be between 0 and 1"),
        (lambda: fraction("share", -0.1), r"share -0\.1 must be between 0 and 1"),
        (lambda: fraction("share", 0.0, open_ends=True), r"share 0\.0 must be in \(0, 1\)"),
        (lambda: fraction("share", 1, open_ends=True), r"share 1 must be in \(0, 1\)"),
        (
            lambda: fraction("share", "half"),
            r"share 'half' is not a number: it must be between 0 and 1; give",
        ),
        (lambda: choice("mode", "fast", ("a", "b")), r"unknown mode 'fast'; choose one of a, b"),
        (lambda: choice("mode", None, ("a", "b")), r"unknown mode None; choose one of a, b"),
        (lambda: choice("mode", "A", ("a", "b")), r"unknown mode 'A'"),
    ],
)
def test_a_scalar_outside_its_rule_is_an_option_error_naming_argument_value_and_fix(call, match):
    with pytest.raises(hk.OptionError, match=match):
        call()


@pytest.mark.parametrize(
    ("call", "expected"),
    [
        (lambda: count("runs", 1, low=1), 1),
        (lambda: count("runs", np.int64(9), low=1, high=9), 9),
        (lambda: count("runs", 0, low=0), 0),
        (lambda: positive_finite("dt", np.float32(0.5)), 0.5),
        (lambda: positive_finite("dt", 3), 3.0),
        (lambda: positive_finite("dt", 5e-324), 5e-324),
        (lambda: non_negative_finite("lag", 0), 0.0),
        (lambda: fraction("share", 0), 0.0),
        (lambda: fraction("share", 1.0), 1.0),
        (lambda: fraction("share", 0.25, open_ends=True), 0.25),
        (lambda: choice("mode", "b", ("a", "b")), "b"),
    ],
)
def test_a_scalar_inside_its_rule_is_returned_as_its_kind(call, expected):
    got = call()
    assert got == expected and type(got) is type(expected)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda v: hk.allocate(v, HOVER, tolerance="x"),
            r"tolerance 'x' is not a number: it must be finite and > 0 \(N\); give a finite",
        ),
        (lambda v: hk.allocate(v, HOVER, tolerance=NAN), r"tolerance nan must be finite and > 0"),
        (lambda v: hk.allocate(v, HOVER, rank_tolerance=NAN), r"rank_tolerance nan must be in"),
        (lambda v: hk.allocate(v, HOVER, regularization=True), r"regularization True is not a"),
        (lambda v: hk.allocate(v, HOVER, method=None), r"unknown allocation method None"),
        (lambda v: hk.allocate(v, HOVER, solver="x"), r"unknown QP solver 'x'; choose one of"),
        (
            lambda v: hk.RealtimeAllocator(v, max_iterations=-3),
            r"max_iterations -3 must be an integer >= 1",
        ),
        (lambda v: hk.RealtimeAllocator(v, tolerance="1e-6"), r"tolerance '1e-6' is not a number"),
        (lambda v: hk.RealtimeAllocator(v, tolerance=-1.0), r"tolerance -1\.0 must be finite and"),
    ],
)
def test_public_entry_points_refuse_bad_scalars_with_an_option_error(quad, call, match):
    with pytest.raises(hk.OptionError, match=match):
        call(quad)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"tolerance": "x"}, r"tolerance 'x' is not a number"),
        ({"tolerance": NAN}, r"tolerance nan must be finite and > 0 \(N, N m\)"),
        ({"max_iterations": -1}, r"max_iterations -1 must be an integer >= 1"),
        ({"max_iterations": 2.0}, r"max_iterations 2\.0 must be an integer >= 1"),
    ],
)
def test_export_c_refuses_bad_scalars_and_writes_nothing(quad, tmp_path, options, match):
    out = tmp_path / "out"
    with pytest.raises(hk.OptionError, match=match):
        hk.export_c(quad, out, **options)
    assert not out.exists()
