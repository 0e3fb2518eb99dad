"""The run's metrics and verdict, from a recorded run (no flight needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoverkit.alloc.vehicle import rot_x, rot_y, rot_z
from hoverkit.sim import NonIdealities, hover_point
from hoverkit.sim.plant import rotation_to_quaternion
from hoverkit.sim.result import (
    build_result,
    euler_zyx_deg,
    longest_run,
    quaternions_to_rotations,
    rotation_vectors,
)


def test_rotation_helpers_agree_with_the_closed_forms():
    Rs = [rot_z(0.3) @ rot_y(-0.2) @ rot_x(0.1), rot_z(-2.0), np.eye(3)]
    q = np.array([rotation_to_quaternion(R) for R in Rs])
    assert np.allclose(quaternions_to_rotations(q), np.array(Rs), atol=1e-12)
    assert euler_zyx_deg(np.array(Rs))[0] == pytest.approx(np.degrees([0.1, -0.2, 0.3]))
    v = rotation_vectors(np.array([rot_z(0.5), rot_x(-1.0), np.eye(3)]))
    assert v == pytest.approx(np.array([[0, 0, 0.5], [-1.0, 0, 0], [0, 0, 0]]), abs=1e-12)


@pytest.mark.parametrize(
    ("mask", "longest"),
    [([], 0), ([0, 0], 0), ([1, 1, 0, 1], 2), ([0, 1, 1, 1], 3), ([1], 1)],
)
def test_longest_run(mask, longest):
    assert longest_run(np.array(mask, dtype=bool)) == longest


def record(steps: int, n: int = 6, *, offset=(0.0, 0.0, 0.0), yaw=0.0, bound_rotor=None):
    """A run that sits still at ``p_r + offset`` with heading ``yaw`` [rad] from R_d = I."""
    X = np.zeros((steps, 13 + n))
    X[:, 0:3] = offset
    X[:, 6:10] = rotation_to_quaternion(rot_z(yaw))
    RD = np.tile(np.eye(3), (steps, 1, 1))
    BOUND = np.zeros((steps, n), dtype=bool)
    if bound_rotor is not None:
        BOUND[steps // 2 :, bound_rotor] = True
    return {
        "X": X,
        "U": np.full((steps, n), 3.0),
        "RD": RD,
        "REF": np.zeros((steps, 3)),
        "PH": np.full(steps, 4, dtype=np.int8),
        "BOUND": BOUND,
    }


def result(rec, *, stopped=None, return_end=1.5):
    from hoverkit.alloc import load_vehicle

    v = load_vehicle("tilted-hexarotor")
    steps = len(rec["X"])
    return build_result(
        vehicle=v.name,
        controller="mapper",
        schedule=[(3, 0.5)],
        detections=[0.51],
        duration=steps / 500,
        rate_hz=500.0,
        seed=0,
        nonideal=NonIdealities(),
        p_r=np.zeros(3),
        phase_times={"I": 0.0, "II": 0.51, "III": 0.8, "IV": 1.0, "return_end": return_end},
        fail_steps=[250],
        detect_steps=[255],
        steps=steps,
        stopped=steps if stopped is None else stopped,
        ids=v.ids,
        lower=np.asarray(v.lower),
        upper=np.asarray(v.upper),
        record=rec,
        excess=0.0,
        hover=hover_point(v, [3]),
        position_tolerance_m=0.1,
        attitude_tolerance_deg=5.0,
        divergence_m=50.0,
        wall_time_s=0.0,
        loop_wall_time_s=0.0,
        gains={},
    )


def test_a_still_run_on_the_reference_is_recovered():
    r = result(record(1000))
    assert r.status == "recovered" and r.note == ""
    assert r.final_position_error_m == 0.0 and r.max_tilt_deg == pytest.approx(0.0, abs=1e-6)
    assert r.saturated_fraction == 0.0 and r.commands_within_bounds


def test_position_and_yaw_errors_make_it_not_recovered_and_say_why():
    r = result(record(1000, offset=(0.0, 0.3, -0.2), yaw=math.radians(-12.0)))
    assert r.status == "not_recovered"
    assert "final position error 0.361 m" in r.note and "yaw -12 deg" in r.note
    assert r.yaw["final"] == pytest.approx(-12.0)
    assert r.yaw["drift_deg_per_s"] == pytest.approx(0.0, abs=1e-9)
    assert r.altitude_loss_m == pytest.approx(0.2)
    assert r.final_attitude_error_deg == pytest.approx(12.0)


def test_saturation_is_counted_from_the_detection():
    r = result(record(1000, bound_rotor=5))  # rotor 6 on a bound for the last 500 steps
    assert r.saturated_time_s[6] == pytest.approx(1.0)
    assert r.longest_saturation_s[6] == pytest.approx(1.0)
    assert r.saturated_fraction == pytest.approx(500 / (1000 - 255))


def test_an_unfinished_return_and_an_early_stop():
    assert "did not complete" in result(record(1000), return_end=None).note
    stopped = result(record(1000), stopped=600)
    assert stopped.status == "diverged" and len(stopped.series.t) == 600
    assert "stopped at t = 1.20 s" in stopped.note
