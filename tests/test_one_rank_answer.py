"""One rank answer (issue 27): ``check`` and ``allocate`` (and the real-time allocator) decide the
wrench rank by the same rule, block by block (moments, then forces of moment-free inputs), so
that near a singularity they agree, and an allocation is ``ok`` only when the wrench asked is
produced to the tolerance."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest

from hoverkit.alloc import RealtimeAllocator, allocate, load_vehicle
from hoverkit.alloc.allocation_data import wrench_null_space
from hoverkit.feasibility.static.verdict import ranks
from hoverkit.formats.loading import bundled_vehicles


def weak_yaw_quadrotor(drag_to_thrust: float = 2.0e-7):
    """quadrotor-x with a yaw moment 1.25e-6 of the arm (0.159 m): the moment rows' singular
    values 0.32, 0.32 and 4e-7 N m per N -- rank 3 by the rule on F2 (4e-7 / 0.32 > 1e-6),
    rank 2 if the rule were applied to [F1; F2] at once (4e-7 / 2 N per N < 1e-6)."""
    v = load_vehicle("quadrotor-x")
    rotors = tuple(replace(r, drag_to_thrust=drag_to_thrust) for r in v.rotors)
    return replace(v, rotors=rotors)


def test_the_reproducer_check_and_allocate_agree(cli, tmp_path):
    v = weak_yaw_quadrotor()
    moment_rank, wrench_rank = ranks(v.force_matrix, v.moment_matrix)
    assert (moment_rank, wrench_rank) == (3, 4)
    decision, null = wrench_null_space(v.wrench_matrix)
    assert decision.rank == 4 and len(null) == 2
    np.testing.assert_allclose(np.abs(null), np.eye(6)[:2], atol=1e-12)  # fx, fy only
    res = allocate(v, [0.0, 0.0, v.weight, 0.0, 0.0, 1e-6])
    assert res.rank == 4 and RealtimeAllocator(v).rank == 4
    # 1e-6 N m is within the wrench tolerance (1e-4): the answer is ok by that rule
    assert res.status == "ok" and np.max(np.abs(res.unallocated)) <= 1e-4


@pytest.mark.parametrize("mz", [1e-6, 5e-5, 2e-4, 1e-3, 1e-2, 1.0])
@pytest.mark.parametrize("method", ["wls", "pinv", "direct"])
def test_ok_only_when_the_wrench_is_produced(mz, method):
    """The yaw moment this quadrotor produces is a few 1e-6 N m: a request beyond the tolerance
    is never ``ok`` (it was: the axis counted as unreachable and under the tolerance)."""
    v = weak_yaw_quadrotor()
    res = allocate(v, [0.0, 0.0, v.weight, 0.0, 0.0, mz], method=method)
    produced = float(np.max(np.abs(res.unallocated))) <= 1e-4
    assert produced or res.status != "ok", (res.status, res.unallocated)
    if mz > 1e-4:  # beyond the tolerance and far beyond what the rotors produce
        assert res.status in ("saturated", "infeasible")  # a reachable axis, bounds binding
    if mz <= 1e-6:
        assert res.status == "ok"  # within the tolerance, and within the yaw authority
    ra = RealtimeAllocator(v)
    ra.allocate(np.array([0.0, 0.0, v.weight, 0.0, 0.0, mz]))
    assert float(np.max(np.abs(ra.unallocated))) <= 1e-4 or ra.status_name != "ok"
    assert ra.status_name != "unreachable"  # mz is an axis this vehicle has


CASES = [
    (name, failed)
    for name in bundled_vehicles()
    for failed in [()] + [(i,) for i in load_vehicle(name).ids[:2]]
    if not load_vehicle(name).tiltable
]


@pytest.mark.parametrize(("name", "failed"), CASES, ids=[f"{n}-{f}" for n, f in CASES])
def test_every_bundled_case_has_one_rank(name, failed):
    v = load_vehicle(name).without(set(failed))
    _, wrench_rank = ranks(v.force_matrix, v.moment_matrix)
    decision, null = wrench_null_space(v.wrench_matrix)
    assert decision.rank == wrench_rank == 6 - len(null)
    np.testing.assert_allclose(null @ null.T, np.eye(len(null)), atol=1e-12)
    assert np.max(np.abs(null @ v.wrench_matrix), initial=0.0) < 1e-9  # never produced


@pytest.mark.parametrize(("scale", "d"), list(itertools.product([1e-3, 1.0, 1e3], [2e-7, 1e-8])))
def test_the_block_rule_is_scale_free(scale, d):
    """Moments in N mm or N km: the same ranks (the plain rule on [F1; F2] was not)."""
    v = weak_yaw_quadrotor(d)
    A = v.wrench_matrix.copy()
    A[3:] *= scale
    assert wrench_null_space(A)[0].rank == wrench_null_space(v.wrench_matrix)[0].rank
    assert wrench_null_space(A)[0].rank == (4 if d == 2e-7 else 3)


def test_check_json_and_allocate_json_say_the_same_rank(cli, tmp_path):
    text = load_vehicle("quadrotor-x").source
    path = tmp_path / "weak.toml"
    with open(text) as handle:
        body = handle.read()
    path.write_text(body.replace("drag_to_thrust = 0.016", "drag_to_thrust = 2.0e-7"))
    code, out, _ = cli("check", path, "--json", "--no-requirements")
    assert code == 0
    assert json.loads(out)["ranks"] == {"moment": 3, "wrench": 4}
    code, out, _ = cli("allocate", path, "--wrench", "0,0,14.7,0,0,1e-3", "--json")
    answer = json.loads(out)
    assert answer["rank"] == 4 and answer["status"] == "saturated"
