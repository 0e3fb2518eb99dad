"""Python API arguments: typed HoverkitErrors for bad ones, numpy accepted, the allocator's
thread-safety rule, and allocation that does not depend on the unit of force."""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from hoverkit.alloc import (
    OptionError,
    RealtimeAllocator,
    RotorIdError,
    allocate,
    load_vehicle,
)


@pytest.fixture(scope="module")
def hexa():
    return load_vehicle("tilted-hexarotor")


@pytest.mark.parametrize("ids", ["12", [3.7], [True], None, 3, [np.bool_(True)], ["3"], b"1"])
def test_set_failed_refuses_what_is_not_integer_ids(hexa, ids):
    r = RealtimeAllocator(hexa)
    with pytest.raises(RotorIdError):
        r.set_failed(ids)
    assert r.failed == frozenset()


@pytest.mark.parametrize("ids", [[np.int64(2)], np.array([1, 2]), (3,), {4, 5}, range(1, 3)])
def test_set_failed_takes_numpy_integers_and_collections(hexa, ids):
    r = RealtimeAllocator(hexa)
    r.set_failed(ids)
    assert r.failed == frozenset(int(i) for i in np.asarray(list(ids)).ravel())


@pytest.mark.parametrize("ids", [None, 3, "12", [2.0]])
def test_without_refuses_what_is_not_integer_ids(hexa, ids):
    with pytest.raises(RotorIdError):
        hexa.without(ids)


@pytest.mark.parametrize("arg", [None, 123, b"x", 1.5, ["quadrotor-x"]])
def test_load_vehicle_refuses_a_non_path(arg):
    with pytest.raises(OptionError, match="file path or a bundled vehicle name"):
        load_vehicle(arg)


def test_numpy_numbers_and_arrays_are_numbers_and_lists():
    v = load_vehicle("quadrotor-x", mass=np.float32(2), inertia=np.array([0.01, 0.01, 0.02]))
    assert v.mass == 2.0 and v.inertia[2][2] == 0.02
    v = load_vehicle("quadrotor-x", mass=np.int64(3), inertia=np.diag([0.01, 0.01, 0.02]))
    assert v.mass == 3.0
    assert replace(v, mass=np.float32(1.5)).mass == 1.5


def test_a_read_only_out_is_refused_even_after_use(hexa):
    r = RealtimeAllocator(hexa)
    out = np.zeros(hexa.n)
    w = np.array([0.0, 0.0, hexa.weight, 0.0, 0.0, 0.0])
    r.allocate(w, out=out)
    out.setflags(write=False)
    before = out.copy()
    with pytest.raises(OptionError, match="writable"):
        r.allocate(w * 1.1, out=out)
    np.testing.assert_array_equal(out, before)


def test_preferred_outside_the_bounds_is_refused(hexa):
    pref = np.full(hexa.n, 100.0)
    with pytest.raises(OptionError, match="outside its bounds"):
        allocate(hexa, [0, 0, hexa.weight, 0, 0, 0], preferred=pref)
    with pytest.raises(OptionError, match="outside its bounds"):
        RealtimeAllocator(hexa, preferred=pref)


def test_a_huge_wrench_is_refused_naming_the_axis(hexa):
    with pytest.raises(OptionError, match=r"wrench fz = 1e\+300 N"):
        allocate(hexa, [0, 0, 1e300, 0, 0, 0])
    with pytest.raises(OptionError, match=r"wrench mx"):
        allocate(hexa, [0, 0, 0, 1e12, 0, 0])


def test_one_allocator_per_thread_agrees_with_a_serial_reference(hexa):
    """The stated rule: one allocator per thread.  Two threads, each with its own allocator
    (and its own failure set), give exactly the serial answers on many wrenches."""
    rng = np.random.default_rng(7)
    scale = np.array([5.0, 5.0, 40.0, 1.0, 1.0, 0.5])
    wrenches = rng.uniform(-1.0, 1.0, (20000, 6)) * scale
    wrenches[:, 2] = np.abs(wrenches[:, 2])
    failures = [(), (3,)]

    def run(failed, into):
        r = RealtimeAllocator(hexa)
        r.set_failed(failed)
        for k, w in enumerate(wrenches):
            into[k] = r.allocate(w)

    reference = [np.empty((len(wrenches), hexa.n)) for _ in failures]
    for failed, into in zip(failures, reference, strict=True):
        run(failed, into)
    threaded = [np.empty_like(ref) for ref in reference]
    threads = [
        threading.Thread(target=run, args=(failed, into))
        for failed, into in zip(failures, threaded, strict=True)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for ref, got in zip(reference, threaded, strict=True):
        np.testing.assert_array_equal(got, ref)


def scaled(vehicle, factor):
    """The vehicle with every thrust bound and its mass times ``factor`` (N -> N * factor)."""
    rotors = tuple(
        replace(
            r, thrust=tuple(t * factor for t in r.thrust), hover=tuple(h * factor for h in r.hover)
        )
        for r in vehicle.rotors
    )
    return replace(vehicle, rotors=rotors, mass=vehicle.mass * factor)


@pytest.mark.parametrize("method", ["wls", "priority", "direct", "pinv"])
def test_a_1e9_newton_vehicle_gets_the_answer_of_the_same_vehicle_in_kilonewtons(hexa, method):
    """Rotors of 1e9 N asked for fz = 100 N, and the same vehicle written in kN (1e6 kN
    rotors, 0.1 kN): the same thrusts, 1000 times apart."""
    factor = 1e9 / hexa.upper.max()
    big = scaled(hexa, factor)
    in_kn = scaled(hexa, factor / 1e3)
    w = np.array([0.0, 0.0, 100.0, 0.0, 0.0, 0.0])
    a, b = allocate(big, w, method=method), allocate(in_kn, w / 1e3, method=method)
    assert a.status == b.status
    np.testing.assert_allclose(a.thrust, 1e3 * b.thrust, rtol=1e-9, atol=1e-9 * a.thrust.max())
    # and the vehicle at its own scale gets the same answer, scaled -- except wls, whose
    # regularization bias (~5e-6 N there, ~500 N at 1e9 N) is removed only where it exceeds the
    # absolute tolerance: at its own scale the wanted 1e-7 N is below it, the eps-optimum stands
    c = allocate(hexa, w / factor, method=method)
    if method == "wls":
        assert c.status == "ok" and np.abs(c.unallocated).max() <= 1e-4
        np.testing.assert_allclose(a.unallocated, 0.0, atol=1e-12 * factor * hexa.upper.max())
    else:
        np.testing.assert_allclose(
            a.thrust, factor * c.thrust, rtol=1e-8, atol=1e-8 * a.thrust.max()
        )
