"""The real-time allocator: exact wls optima, failure sets, invalid input, no allocation."""

from __future__ import annotations

import math
import tracemalloc
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from hoverkit.alloc import OptionError, RealtimeAllocator, RotorIdError, allocate, load_vehicle
from hoverkit.alloc.allocation_data import wls_problem
from hoverkit.alloc.realtime import (
    INVALID_INPUT,
    ITERATION_LIMIT,
    OK,
    SATURATED,
    STATUS_NAMES,
    UNREACHABLE,
    free_set_inverses,
)
from hoverkit.model.vehicle import Rotor, Vehicle, tilted_axis
from hoverkit.numerics.qp_exact import kkt_residual
from hoverkit.vocabulary import STATUS_MEANINGS

HEX = load_vehicle("tilted-hexarotor")
PROPS = settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@pytest.fixture(scope="module")
def hexa() -> RealtimeAllocator:
    return RealtimeAllocator(HEX)


def wrenches(count: int, seed: int = 0, scale: float = 1.0) -> np.ndarray:
    """Wrenches around the hexarotor's hover, about a third of them saturating at scale 1."""
    rng = np.random.default_rng(seed)
    center = np.array([0.0, 0.0, HEX.weight, 0.0, 0.0, 0.0])
    spread = np.array([4.0, 4.0, 12.0, 1.0, 1.0, 0.5])
    return center + scale * spread * rng.standard_normal((count, 6))


def exactness(prob, u) -> float:
    """How close two exact solvers can agree [N]: round-off times the condition of H.

    1e-9 N for a well-conditioned vehicle; a flat vehicle's H = A^T A + eps I has cond ~ 1e7.
    """
    return 1e-9 + 4e-15 * np.linalg.cond(prob.P) * (1 + float(np.abs(u).max()))


def reference(vehicle, w, **kw):
    return allocate(vehicle, w, method="wls", **kw).thrust


def random_vehicle(draw, n_min=4, n_max=12) -> Vehicle:
    n = draw(st.integers(n_min, n_max))
    angle = st.floats(-0.7, 0.7)
    rotors = []
    for k in range(n):
        az = 2 * math.pi * k / n + draw(st.floats(-0.2, 0.2))
        radius = draw(st.floats(0.15, 0.5))
        pos = (radius * math.cos(az), radius * math.sin(az), 0.0)
        reversible = draw(st.booleans()) and draw(st.booleans())
        top = draw(st.floats(4.0, 12.0))
        low = -top if reversible else 0.0
        rotors.append(
            Rotor(
                id=10 + k,  # ids that are not positions
                position=pos,
                axis=tuple(tilted_axis(az, draw(angle), draw(angle))),
                spin=1 if k % 2 == 0 else -1,
                drag_to_thrust=draw(st.floats(0.005, 0.03)),
                thrust=(low, top),
                hover=(low, top),
                reversible=reversible,
            )
        )
    return Vehicle(name="random", mass=1.5, inertia=(0.02, 0.02, 0.04), rotors=tuple(rotors))


@st.composite
def vehicle_wrenches(draw):
    vehicle = random_vehicle(draw)
    mid = 0.5 * (vehicle.lower + vehicle.upper)
    center = vehicle.wrench_matrix @ mid
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    spread = np.array([4.0, 4.0, 8.0, 1.0, 1.0, 0.5])
    return vehicle, center + spread * rng.standard_normal((8, 6)) * draw(
        st.sampled_from([0.3, 1.0, 3.0])
    )


# --- exactness ----------------------------------------------------------------------------------
@pytest.mark.parametrize("failed", [(), (3,), (3, 6)])
def test_matches_the_clarabel_reference_to_1e_9_newton(hexa, failed):
    hexa.set_failed(failed)
    vehicle = HEX.without(failed)
    keep = [HEX.index(rid) for rid in vehicle.ids]
    at_bound = 0
    for w in wrenches(60, seed=len(failed)):
        u = hexa.allocate(w)
        assert hexa.status in (OK, SATURATED, UNREACHABLE)
        at_bound += bool(hexa.saturated)
        np.testing.assert_allclose(u[keep], reference(vehicle, w), rtol=0, atol=1e-9)
        assert np.all(np.delete(u, keep) == 0.0)
    assert 5 < at_bound < 60  # the set exercises both kinds
    hexa.set_failed(())


def test_result_views_describe_the_last_call(hexa):
    w = np.array([2.0, -1.0, 55.0, 1.5, -1.0, 0.6])
    u = hexa.allocate(w)
    ref = allocate(HEX, w)
    assert hexa.status == SATURATED and hexa.status_name == "saturated"
    assert hexa.saturated == ref.saturated
    np.testing.assert_allclose(hexa.achieved, HEX.wrench_matrix @ u, atol=1e-12)
    np.testing.assert_allclose(hexa.unallocated, w - hexa.achieved, atol=1e-12)
    np.testing.assert_allclose(hexa.unallocated, ref.unallocated, atol=1e-9)
    sat = {rid for rid, s in zip(hexa.ids, hexa.saturation, strict=True) if s in (-1, 1)}
    assert sat == set(ref.saturated)
    assert hexa.iterations >= 1


@PROPS
@given(vehicle_wrenches())
def test_random_vehicles_match_allocate_wls(case):
    vehicle, ws = case
    ra = RealtimeAllocator(vehicle)
    for w in ws:
        u = ra.allocate(w).copy()
        prob = wls_problem(
            vehicle.wrench_matrix,
            vehicle.lower,
            vehicle.upper,
            w,
            weights=np.ones(6),
            regularization=1e-6,
            preferred=0.5 * (vehicle.lower + vehicle.upper),
        )
        assert ra.status in (OK, SATURATED, UNREACHABLE)
        assert np.all(u >= vehicle.lower) and np.all(u <= vehicle.upper)
        ref = allocate(vehicle, w, method="wls")
        if np.allclose(u, ref.thrust, rtol=0, atol=exactness(prob, u)):
            continue
        # they differ only where the eps-optimum misses the wrench by more than the tolerance
        # and allocate solved the eps -> 0 limit exactly (another active set); the real-time
        # allocator then keeps the eps-optimum and says it misses the wrench
        assert kkt_residual(prob, u) < 1e-11 * (1 + np.abs(u).max())
        missed = float(np.abs(ra.unallocated).max())
        assert ra.status in (SATURATED, UNREACHABLE) and missed > 1e-4
        assert float(np.abs(ref.unallocated).max()) < missed


@PROPS
@given(vehicle_wrenches(), st.data())
def test_set_failed_equals_a_fresh_allocator(case, data):
    vehicle, ws = case
    k = data.draw(st.integers(1, min(3, vehicle.n - 1)))
    failed = data.draw(st.lists(st.sampled_from(vehicle.ids), min_size=k, max_size=k, unique=True))
    switched = RealtimeAllocator(vehicle)
    for w in ws[:3]:  # some history before the failure
        switched.allocate(w)
    switched.set_failed(failed)
    assert switched.failed == frozenset(failed)
    fresh = RealtimeAllocator(vehicle.without(failed))
    keep = [vehicle.index(rid) for rid in fresh.ids]
    healthy = fresh.vehicle
    for w in ws:
        a = switched.allocate(w).copy()
        b = fresh.allocate(w)
        prob = wls_problem(
            healthy.wrench_matrix,
            healthy.lower,
            healthy.upper,
            w,
            weights=np.ones(6),
            regularization=1e-6,
            preferred=0.5 * (healthy.lower + healthy.upper),
        )
        np.testing.assert_allclose(a[keep], b, rtol=0, atol=exactness(prob, b))
        assert np.all(np.delete(a, keep) == 0.0)
        assert switched.saturated == fresh.saturated


def test_set_failed_back_to_intact(hexa):
    w = wrenches(1, seed=5)[0]
    before = hexa.allocate(w).copy()
    hexa.set_failed({2, 5})
    hexa.allocate(w)
    hexa.set_failed(())
    np.testing.assert_allclose(hexa.allocate(w), before, atol=1e-12)


def test_set_failed_with_a_new_preferred_input():
    ra = RealtimeAllocator(HEX)
    pref = {rid: 3.0 for rid in HEX.ids if rid != 3}
    ra.set_failed({3}, preferred=pref)
    fresh = RealtimeAllocator(HEX.without({3}), preferred=pref)
    w = np.array([0.0, 0.0, 20.0, 0.1, 0.0, 0.05])
    np.testing.assert_allclose(np.delete(ra.allocate(w), 2), fresh.allocate(w), atol=1e-12)


def test_free_set_inverses():
    rng = np.random.default_rng(3)
    M = rng.standard_normal((7, 5))
    H = M.T @ M + 0.1 * np.eye(5)
    offsets, table = free_set_inverses(H)
    for mask in range(1, 32):
        idx = [i for i in range(5) if mask >> i & 1]
        k = len(idx)
        inv = table[offsets[mask] : offsets[mask] + k * k].reshape(k, k)
        np.testing.assert_allclose(inv @ H[np.ix_(idx, idx)], np.eye(k), atol=1e-13)


# --- robustness ---------------------------------------------------------------------------------
BAD_WRENCHES = [
    [math.nan, 0, 0, 0, 0, 0],
    [0, 0, math.inf, 0, 0, 0],
    [0, 0, -math.inf, 0, 0, 0],
    [math.inf, -math.inf, 0, 0, 0, 0],
    [0, 0, 0, 0, 0, math.nan],
]
HUGE_WRENCHES = [
    [0, 0, 1e30, 0, 0, 0],
    [1e30, -1e30, 1e30, -1e30, 1e30, -1e30],
    [0, 0, -1e30, 0, 0, 1e30],
    [1e300, 0, 0, 0, 0, 0],
    [0, 0, 5e-324, 0, 0, 0],
]


@pytest.mark.parametrize("w", BAD_WRENCHES)
def test_nan_and_inf_keep_the_previous_command(hexa, w):
    good = np.array([1.0, 0.5, 22.0, 0.1, -0.1, 0.05])
    previous = hexa.allocate(good).copy()
    u = hexa.allocate(np.array(w, dtype=float))
    assert hexa.status == INVALID_INPUT and hexa.status_name == "invalid_input"
    np.testing.assert_array_equal(u, previous)
    np.testing.assert_array_equal(hexa.unallocated, 0.0)
    assert np.all(np.isfinite(hexa.achieved))


def test_invalid_first_wrench_gives_the_hover_command():
    ra = RealtimeAllocator(HEX)
    hover = allocate(HEX, [0, 0, HEX.weight, 0, 0, 0]).thrust
    u = ra.allocate(np.array([math.nan] * 6))
    assert ra.status == INVALID_INPUT
    np.testing.assert_allclose(u, hover, atol=1e-9)


@pytest.mark.parametrize("w", BAD_WRENCHES + HUGE_WRENCHES)
def test_never_nan_never_out_of_bounds(hexa, w):
    for failed in ((), (4,)):
        hexa.set_failed(failed)
        u = hexa.allocate(np.array(w, dtype=float))
        assert np.all(np.isfinite(u))
        assert np.all(u >= HEX.lower) and np.all(u <= HEX.upper)
        assert np.all(np.isfinite(hexa.achieved)) and np.all(~np.isnan(hexa.unallocated))
    hexa.set_failed(())


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=6, max_size=6))
def test_any_float_wrench_is_safe(hexa, w):
    u = hexa.allocate(np.array(w, dtype=float))
    assert np.all(np.isfinite(u))
    assert np.all(u >= HEX.lower) and np.all(u <= HEX.upper)
    assert hexa.status in (OK, SATURATED, ITERATION_LIMIT, INVALID_INPUT, UNREACHABLE)


def test_iteration_limit_returns_a_feasible_iterate():
    ra = RealtimeAllocator(HEX, max_iterations=1)
    full = RealtimeAllocator(HEX)
    hit = 0
    for w in wrenches(40, seed=9, scale=2.0):
        u = ra.allocate(w)
        assert np.all(u >= HEX.lower) and np.all(u <= HEX.upper)
        if ra.status == ITERATION_LIMIT:
            hit += 1
            assert ra.iterations == 1
        else:
            np.testing.assert_allclose(u, full.allocate(w), atol=1e-9)
    assert hit > 0


def _traced(body) -> tuple[int, int]:
    """``(retained, peak)`` bytes that tracemalloc sees while ``body()`` runs."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        body()
        current, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return current - base, peak - base


def test_no_memory_is_allocated_per_call(hexa):
    ws = [np.ascontiguousarray(w) for w in wrenches(200, seed=11)]
    out = np.zeros(HEX.n)

    def empty():
        for _w in ws:
            pass

    def plain():
        for w in ws:
            hexa.allocate(w)

    def into():
        for w in ws:
            hexa.allocate(w, out=out)

    def converting():  # a list is converted per call: this allocates, and the test sees it
        for w in ws:
            hexa.allocate(w.tolist())

    for body in (plain, into, converting):  # warm up: compilation, caches, out's address
        body()
    retained, peak = _traced(empty)
    assert retained == 0
    for body in (plain, into):
        r, p = _traced(body)
        assert r == 0  # nothing retained, however many calls
        # numba's unboxing of the wrench array allocates one record (48 bytes on 64-bit) and
        # frees it before the call returns; nothing else is allocated, not even temporarily
        assert p - peak <= 64
    assert _traced(converting)[1] - peak > 64


def test_out_argument(hexa):
    w = np.array([0.5, 0.0, 21.0, 0.0, 0.05, 0.0])
    out = np.full(HEX.n, -1.0)
    ret = hexa.allocate(w, out=out)
    assert ret is out
    np.testing.assert_array_equal(out, hexa.u)
    assert hexa.allocate(w) is hexa.u


@pytest.mark.parametrize(
    "w",
    [
        [0.0, 0.0, 20.0, 0.0, 0.0, 0.0],  # a list
        (0, 0, 20, 0, 0, 0),  # ints
        np.array([0, 0, 20, 0, 0, 0]),  # an int64 array (the compiled path would misread it)
        np.array([0, 9, 0, 9, 20.0, 9, 0, 9, 0, 9, 0, 9])[::2],  # strided
        np.array([0, 0, 20, 0, 0, 0], dtype=np.float32),
    ],
)
def test_wrench_types(hexa, w):
    expected = allocate(HEX, [0, 0, 20, 0, 0, 0]).thrust
    np.testing.assert_allclose(hexa.allocate(w), expected, atol=1e-9)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda ra: ra.allocate(np.zeros(5)), "wrench has 5 entries; give 6"),
        (lambda ra: ra.allocate(np.zeros((6, 2))), r"array of shape \(6, 2\)"),
        (lambda ra: ra.allocate(np.zeros((6, 1))), r"array of shape \(6, 1\).*never flattened"),
        (lambda ra: ra.allocate(np.array(3.0)), r"array of shape \(\)"),
        (lambda ra: ra.allocate("up"), "is not 6 numbers"),
        (lambda ra: ra.allocate(np.zeros(6), out=np.zeros(5)), r"out must be .* shape \(5,\)"),
        (lambda ra: ra.allocate(np.zeros(6), out=np.zeros(6, dtype=np.float32)), "out must be"),
        (lambda ra: ra.set_failed({9}), "rotor id 9 is not a rotor"),
        (lambda ra: ra.set_failed(HEX.ids), "leaves no rotor"),
    ],
)
def test_misuse(hexa, call, match):
    error = RotorIdError if "rotor" in match else OptionError
    with pytest.raises(error, match=match):
        call(hexa)


@pytest.mark.parametrize(
    ("vehicle", "kwargs", "match"),
    [
        ("dual-tilt-trirotor", {}, "tiltable units; the real-time allocator is for fixed rotors"),
        ("tilted-hexarotor", {"max_iterations": 0}, "max_iterations 0 must be an integer >= 1"),
        ("tilted-hexarotor", {"regularization": -1.0}, "regularization -1.0 must be finite"),
        ("tilted-hexarotor", {"weights": [1, 2]}, "weights has 2 entries; give 6"),
        ("tilted-hexarotor", {"preferred": [1, 2]}, "preferred must give 6"),
        ("tilted-hexarotor", {"hover_wrench": [0, 0]}, "hover_wrench has 2 entries"),
    ],
)
def test_bad_construction(vehicle, kwargs, match):
    with pytest.raises(OptionError, match=match):
        RealtimeAllocator(load_vehicle(vehicle), **kwargs)


def test_too_many_rotors():
    rotors = tuple(
        Rotor(
            id=k + 1,
            position=(math.cos(k), math.sin(k), 0.0),
            axis=(0, 0, 1),
            spin=1 if k % 2 else -1,
            drag_to_thrust=0.01,
            thrust=(0, 5),
            hover=(0, 5),
        )
        for k in range(13)
    )
    vehicle = Vehicle(name="thirteen", mass=1.0, inertia=(1, 1, 1), rotors=rotors)
    with pytest.raises(OptionError, match="at most 12"):
        RealtimeAllocator(vehicle)


def test_status_names_are_words_of_the_one_vocabulary():
    codes = (OK, SATURATED, ITERATION_LIMIT, INVALID_INPUT, UNREACHABLE)
    assert (OK, SATURATED, ITERATION_LIMIT, INVALID_INPUT, UNREACHABLE) == (0, 1, 2, 3, 4)
    assert [STATUS_NAMES[s] for s in codes] == [
        "ok",
        "saturated",
        "solver_error",
        "invalid_input",
        "unreachable",
    ]
    assert set(STATUS_NAMES) <= set(STATUS_MEANINGS)


def test_an_iteration_limit_is_a_solver_error_with_its_reason():
    ra = RealtimeAllocator(HEX, max_iterations=1)
    for w in wrenches(40, seed=9, scale=2.0):
        ra.allocate(w)
        if ra.status == ITERATION_LIMIT:
            assert ra.status_name == "solver_error" and "iteration cap" in ra.status_reason
            break
    else:
        pytest.fail("no call reached the iteration cap")
    fresh = RealtimeAllocator(HEX)  # has allocated the hover wrench: an answer
    assert fresh.status == OK and fresh.status_reason == ""


def test_a_rotor_fixed_at_a_nonzero_thrust():
    """``lower == upper != 0``: held at that value, in the shortcut and in the active set."""
    rotors = tuple(
        replace(r, thrust=(3.0, 3.0), hover=(3.0, 3.0)) if r.id == 2 else r for r in HEX.rotors
    )
    vehicle = replace(HEX, rotors=rotors)
    ra = RealtimeAllocator(vehicle)
    for w in wrenches(30, seed=4, scale=0.5):
        u = ra.allocate(w)
        assert u[1] == 3.0
        np.testing.assert_allclose(u, reference(vehicle, w), rtol=0, atol=1e-9)


# --- status: the words and meaning of allocate ----------------------------------------------------
def test_a_wrench_left_1_7_n_m_short_is_unreachable():
    """Rotor 3 lost: a yaw moment of 1.8 N m at hover is left 1.69 N m short with every rotor
    inside its bounds (the old status said "ok"); allocate and the CLI say "unreachable"."""
    ra = RealtimeAllocator(HEX)
    ra.set_failed({3})
    w = np.array([0.0, 0.0, HEX.weight, 0.0, 0.0, 1.8])
    ra.allocate(w)
    assert ra.saturated == ()  # no rotor at a bound
    assert np.linalg.norm(ra.unallocated[3:]) == pytest.approx(1.69, abs=0.01)
    assert ra.status == UNREACHABLE and ra.status_name == "unreachable"
    ref = allocate(HEX.without({3}), w)
    assert ref.status == "unreachable"
    assert ra.rank == ref.rank == 5
    np.testing.assert_allclose(np.abs(ra.unreachable), np.abs(ref.unreachable), atol=1e-12)
    # 5 columns: the sixth direction is missing by dimension; the decision rests on the
    # smallest singular value kept
    assert ra.rank_decision.deciding_value == ra.rank_decision.smallest_kept > 0.1


def test_an_interior_wrench_is_ok(hexa):
    hexa.set_failed(())
    hexa.allocate(np.array([0.0, 0.0, HEX.weight, 0.0, 0.0, 0.0]))
    assert hexa.status == OK and hexa.status_name == "ok" and hexa.saturated == ()
    assert np.abs(hexa.unallocated).max() < 1e-4
    assert hexa.rank == 6 and hexa.unreachable.shape == (0, 6)


def test_a_wrench_out_of_the_bounds_reach_is_saturated(hexa):
    hexa.set_failed(())
    w = np.array([2.0, -1.0, 55.0, 1.5, -1.0, 0.6])  # every direction producible, too much
    hexa.allocate(w)
    assert hexa.status == SATURATED and hexa.status_name == "saturated"
    assert allocate(HEX, w).status == "saturated"
    assert np.abs(hexa.unallocated).max() > 0.3


def test_a_rotor_at_its_bound_with_the_wrench_met_is_ok():
    """Bounds active but the wrench produced: "ok", as allocate says (saturated lists the rotor)."""
    octo = load_vehicle("octorotor-x")
    ra = RealtimeAllocator(octo)
    w = np.array([0.0, 0.0, 38.85, 0.12, -5.92, -0.09])
    ra.allocate(w)
    assert ra.saturated != ()
    assert ra.status_name == "ok" == allocate(octo, w).status


def test_iteration_limit_and_invalid_input_keep_their_status():
    ra = RealtimeAllocator(HEX, max_iterations=1)
    statuses = {int(ra.allocate(w) is not None and ra.status) for w in wrenches(40, 9, 2.0)}
    assert ITERATION_LIMIT in statuses
    ra.allocate(np.array([math.nan] * 6))
    assert ra.status == INVALID_INPUT


@pytest.mark.parametrize("tolerance", [0.0, -1.0, math.nan, "x"])
def test_bad_tolerance(tolerance):
    with pytest.raises(OptionError, match="tolerance .* must be finite and > 0"):
        RealtimeAllocator(HEX, tolerance=tolerance)


def test_the_tolerance_is_the_one_of_allocate():
    """A 2e-4 N m null-space component: unreachable at the shared 1e-4, ok at 1e-3."""
    vehicle = HEX.without({3})
    null = RealtimeAllocator(vehicle).unreachable[0]
    w = np.array([0.0, 0.0, HEX.weight, 0.0, 0.0, 0.0])
    w = w - null * (null @ w) + 2e-4 * null / np.abs(null).max()
    assert allocate(vehicle, w).status == "unreachable"
    assert allocate(vehicle, w, tolerance=1e-3).status != "unreachable"
    strict, loose = RealtimeAllocator(vehicle), RealtimeAllocator(vehicle, tolerance=1e-3)
    strict.allocate(w)
    loose.allocate(w)
    assert strict.status_name == "unreachable" and loose.status_name != "unreachable"


@st.composite
def status_cases(draw):
    """A vehicle (bundled or random), a failure set, weights, and wrenches around its hover,
    half of them with the component outside the range of ``A`` removed."""
    if draw(st.booleans()):
        vehicle = load_vehicle(draw(st.sampled_from(BUNDLED)))
    else:
        vehicle = random_vehicle(draw, 4, 8)
    k = draw(st.integers(0, min(2, vehicle.n - 4)))
    failed = draw(st.lists(st.sampled_from(vehicle.ids), min_size=k, max_size=k, unique=True))
    weights = draw(st.sampled_from([None, [1.0, 1.0, 1.0, 4.0, 4.0, 2.0]]))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    healthy = vehicle.without(failed) if failed else vehicle
    A = healthy.wrench_matrix
    center = A @ (0.5 * (healthy.lower + healthy.upper))
    spread = np.sqrt(np.sum(A * A, axis=1))
    ws = center + spread * rng.standard_normal((10, 6)) * draw(st.sampled_from([0.3, 1.0, 3.0]))
    return vehicle, tuple(failed), weights, ws, rng.random(10) < 0.5


BUNDLED = ("tilted-hexarotor", "quadrotor-x", "octorotor-x", "collinear-hexarotor", "hummingbird")

#: A random four-rotor vehicle of ``status_cases`` (rotor 11 reversible) and a wrench in the
#: range of its ``A`` (rank 4): the reference's reachability LP over the six dependent rows of
#: ``A u = w`` came back "infeasible" with a certificate that did not check, so ``allocate``
#: said ``solver_error`` where the real-time allocator said ``ok`` (now ``ok`` both).
FOUR_ROTORS = Vehicle(
    name="random",
    mass=1.5,
    inertia=(0.02, 0.02, 0.04),
    rotors=tuple(
        Rotor(
            id=i,
            position=p,
            axis=a,
            spin=s,
            drag_to_thrust=c,
            thrust=t,
            hover=t,
            reversible=t[0] < 0,
        )
        for i, p, a, t, c, s in (
            (
                10,
                (0.2880395881140568, 2.880395881140568e-301, 0.0),
                (1.013307641798605e-123, -0.5056535174081908, 0.8627366459892175),
                (0.0, 11.845336746034343),
                0.015686784374984827,
                1,
            ),
            (
                11,
                (1.8589255059594283e-17, 0.3035855737758323, 0.0),
                (0.34220932228798234, -2.095427755891813e-17, 0.9396237437076608),
                (-9.021976665166282, 9.021976665166282),
                0.022842834040991786,
                -1,
            ),
            (
                12,
                (-0.28312867099181627, 3.467326206769719e-17, 0.0),
                (-0.47955749050512564, 1.0000000587288547e-09, 0.8775104633566635),
                (0.0, 11.701718587376664),
                0.029619607070335723,
                1,
            ),
            (
                13,
                (0.0023274132855798627, -0.17143056494224898, 0.0),
                (-9.999078531532597e-09, -1.357516859708486e-10, 1.0),
                (0.0, 7.49467762445994),
                0.008419915745950614,
                -1,
            ),
        )
    ),
)
FOUR_ROTOR_WRENCH = np.array(
    [
        -2.7723525235703392,
        -3.029572981625548,
        14.34159664870883,
        -0.735583639492409,
        -0.09298372749788492,
        -0.684434157315067,
    ]
)


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(status_cases())
@example((FOUR_ROTORS, (), None, FOUR_ROTOR_WRENCH[None, :], np.array([False])))
def test_status_agrees_with_allocate(case):
    """300 wrenches: the real-time status is allocate's (wls) status, wrench by wrench."""
    vehicle, failed, weights, ws, project = case
    ra = RealtimeAllocator(vehicle, weights=weights)
    ra.set_failed(failed)
    healthy = vehicle.without(failed) if failed else vehicle
    null = ra.unreachable
    for w, p in zip(ws, project, strict=True):
        if p:
            w = w - null.T @ (null @ w)
        ra.allocate(w)
        expected = allocate(healthy, w, weights=weights).status
        assert ra.status_name == expected, (w.tolist(), ra.saturated)


@pytest.mark.parametrize("name", ["quadrotor-x", "octorotor-x", "tilted-hexarotor"])
@pytest.mark.parametrize(("beyond", "status"), [(5e-5, "ok"), (3e-4, "saturated")])
def test_a_wrench_just_out_of_reach_has_one_status(name, beyond, status):
    """The collective thrust of every rotor at its upper bound and ``beyond`` N more: out of
    reach, by less than the tolerance (1e-4) or by more.  ``allocate`` and the real-time
    allocator give it the one status the vocabulary defines: ``ok`` when the wrench is produced
    within the tolerance (before, ``allocate``'s reachability LP said ``saturated`` there: a
    collinear hexarotor without rotor 6 had both at 8.93e-5 N, one ``ok``, one
    ``saturated``), ``saturated`` beyond it."""
    v = load_vehicle(name)
    w = v.wrench_matrix @ np.asarray(v.upper) + np.array([0.0, 0.0, beyond, 0.0, 0.0, 0.0])
    ref = allocate(v, w)
    ra = RealtimeAllocator(v)
    ra.allocate(w)
    assert ref.status == ra.status_name == status
    missed = float(np.abs(ref.unallocated).max())
    assert 0.0 < missed <= beyond * (1 + 1e-6)
