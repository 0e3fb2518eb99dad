"""The failure scenario of Michieletto et al. Sec. VI flown in closed loop, and its verdict."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hoverkit.alloc import OptionError, RotorIdError, load_vehicle
from hoverkit.sim import NonIdealities, RecoveryOptions, simulate
from hoverkit.sim.controller import HoverController, hover_point
from hoverkit.sim.plant import Plant
from hoverkit.sim.scenario import (
    Flight,
    HoldPosition,
    NominalFlight,
    ReturnToReference,
    SettleAttitude,
    minimum_jerk,
)
from hoverkit.sim.sensing import Feedback
from hoverkit.sim.spinning import RecoveryController

TILTED = load_vehicle("tilted-hexarotor")
COLLINEAR = load_vehicle("collinear-hexarotor")
LOWER, UPPER = np.asarray(TILTED.lower), np.asarray(TILTED.upper)


def assert_recovered(r):
    """The acceptance criterion: back within 0.1 m, attitude and yaw held, commands in bounds."""
    assert r.status == "recovered", r.note
    assert r.recovered and r.return_completed
    assert r.final_position_error_m < 0.1
    assert r.final_attitude_error_deg < 5.0
    assert abs(r.yaw["final"]) < 5.0
    assert r.yaw["max_abs_after_settle"] < 5.0  # yaw held from phase III on
    assert r.commands_within_bounds
    assert np.all(r.series.command >= LOWER - 1e-9) and np.all(r.series.command <= UPPER + 1e-9)
    failed = [TILTED.ids.index(rid) for rid, _ in r.failures]
    after = r.series.t >= r.failures[0][1]
    assert np.all(r.series.speed_hz[np.ix_(after, failed)] == 0.0)  # the failed rotor stays off


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"detection_delay_s": -0.01}, "detection_delay_s -0.01 must be a finite number >= 0"),
        ({"speed_threshold_m_s": 0.0}, "speed_threshold_m_s 0.0 must be a finite number > 0"),
        ({"position_tolerance_m": "0.1"}, "position_tolerance_m '0.1' must be a finite"),
        ({"settle_min_s": 2.0, "settle_max_s": 1.0}, "settle_max_s 1.0 is below settle_min_s"),
    ],
)
def test_recovery_options_reject_bad_values(options, match):
    with pytest.raises(OptionError, match=match):
        RecoveryOptions(**options)


@pytest.mark.parametrize(
    ("failures", "kwargs", "error", "match"),
    [
        ({9: 1.0}, {}, RotorIdError, r"rotor id 9 is not a rotor of tilted-hexarotor"),
        ({3: 25.0}, {}, OptionError, r"failure time 25.0 s of rotor 3 must lie in \[0, 20.0\)"),
        ([(3, 1.0), (3, 2.0)], {}, RotorIdError, "rotor 3 fails twice"),
        ([(3,)], {}, OptionError, r"failure \(3,\) must be an \(id, time_s\) pair"),
        ({3: 1.0}, {"controller": "pid"}, OptionError, "controller 'pid' is unknown"),
        ({3: 1.0}, {"duration": -1.0}, OptionError, "duration -1.0 must be > 0 and <= 600 s"),
        ({3: 1.0}, {"duration": "20"}, OptionError, "duration '20' is not a number"),
        ({3: 1.0}, {"rate_hz": 5.0}, OptionError, r"rate_hz 5.0 must be >= 20 and <= 100000 Hz"),
        ({3: 1.0}, {"seed": -2}, OptionError, "seed -2 must be an integer >= 0"),
        ({3: 1.0}, {"nonideal": "ideal"}, OptionError, "nonideal 'ideal' is not a NonIdealities"),
        ({3: 1.0}, {"reference_position": (0, 0)}, OptionError, "reference_position"),
    ],
)
def test_simulate_rejects_bad_input(failures, kwargs, error, match):
    with pytest.raises(error, match=match):
        simulate(TILTED, failures, **kwargs)


def test_simulate_wants_the_healthy_vehicle():
    with pytest.raises(OptionError, match="already has failed rotors"):
        simulate(TILTED.without({3}), {})


def test_minimum_jerk_is_rest_to_rest():
    a, b = np.zeros(3), np.array([1.0, -2.0, 0.5])
    for t, pos in ((0.0, a), (2.0, b), (5.0, b)):
        p, v, acc = minimum_jerk(a, b, 2.0, t)
        assert p == pytest.approx(pos) and v == pytest.approx(np.zeros(3), abs=1e-12)
    p, v, _ = minimum_jerk(a, b, 2.0, 1.0)
    assert p == pytest.approx(0.5 * b) and v == pytest.approx(1.875 * b / 2.0)


def test_plain_hover_with_the_paper_non_idealities_holds_position():
    r = simulate(TILTED, {}, duration=3.0)
    assert r.recovered and r.phase_times["II"] is None
    assert r.max_position_error_m < 0.02
    assert r.max_attitude_error_deg < 2.0
    assert r.saturated_fraction == 0.0


def test_ideal_recovery_from_a_failure():
    r = simulate(TILTED, {3: 1.0}, duration=9.0, nonideal=NonIdealities.ideal())
    assert_recovered(r)
    assert r.final_position_error_m < 0.02  # a slow, lightly damped weak-axis mode settles
    assert r.final_attitude_error_deg < 0.1
    pt = r.phase_times
    assert pt["I"] == 0.0 < 1.0 < pt["II"] < pt["III"] < pt["IV"] < pt["return_end"] < 9.0
    assert pt["II"] == pytest.approx(1.0 + 0.01)  # the detection delay
    assert r.hover.constant_set == {6: 0.0}  # the opposite rotor switched off
    assert r.max_tilt_deg > 19.6  # the new hover attitude tilts d* up (19.6 deg)


@pytest.mark.parametrize("controller", ["mapper", "allocator"])
def test_recovery_with_non_idealities_fast_case(controller):
    r = simulate(TILTED, {2: 1.5}, duration=9.0, controller=controller)
    assert_recovered(r)
    assert r.altitude_loss_m < 0.1
    assert r.saturated_fraction < 0.1


def test_runs_are_reproducible_by_seed_and_results_frozen():
    a = simulate(TILTED, {4: 0.5}, duration=1.5, seed=7)
    b = simulate(TILTED, {4: 0.5}, duration=1.5, seed=7)
    c = simulate(TILTED, {4: 0.5}, duration=1.5, seed=8)
    assert np.array_equal(a.series.position, b.series.position)
    assert not np.array_equal(a.series.position, c.series.position)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.status = "recovered"
    with pytest.raises(ValueError, match="read-only"):
        a.series.position[0, 0] = 1.0
    d = a.to_dict()
    for key in (
        "recovered",
        "final_position_error_m",
        "max_position_error_m",
        "max_tilt_deg",
        "altitude_loss_m",
        "saturated_fraction",
        "yaw_error_deg",
    ):
        assert key in d
    assert d["failures"] == [{"id": 4, "time_s": 0.5}]


def test_tilted_and_collinear_differ_as_static_hover_predicts():
    """Same code, same failure: the tilted hexarotor recovers, the collinear one cannot hold yaw.

    Pinned measurements (allocator, rotor 3 fails at 2 s, 10 s, seed 0): the tilted hexarotor is
    back within 0.02 m, yaw held within about 1 deg, a rotor on a bound about 1 % of the time.
    The collinear hexarotor (no static hover: the opposite rotor must leave H) flies the
    central hover within U (rotor 6 on its lower bound, rotors 1, 2, 4, 5 at 4.905 N: the one
    nearest the middle of the bounds among the hovers at margin 0); it keeps position (0.05 m)
    and altitude (0.01 m), but has rotor 6 on its lower bound about half of the time and its yaw
    drifts at about -4.8 deg/s, -32 deg by the end (the same to 1 % with its geometry perturbed
    by 1e-13).  (Asked for a static recovery: by default it spins, see
    :func:`test_collinear_hexarotor_recovers_into_its_spinning_hover`.)
    """
    t = simulate(TILTED, {3: 2.0}, duration=10.0, controller="allocator")
    c = simulate(
        COLLINEAR, {3: 2.0}, duration=10.0, controller="allocator", recovery_hover="static"
    )
    assert t.hover.static_hover["feasible"] and not c.hover.static_hover["feasible"]
    assert c.hover.source == "thrust_bounds"
    assert_recovered(t)
    assert t.saturated_fraction < 0.05
    assert abs(t.yaw["drift_deg_per_s"]) < 0.2
    assert c.status == "not_recovered" and "yaw" in c.note
    assert c.final_position_error_m < 0.1 and c.altitude_loss_m < 0.05  # position is held
    assert c.saturated_fraction > 0.4
    assert 2.0 < c.saturated_time_s[6] < 8.0  # of the 8 s after the failure
    assert c.yaw["drift_deg_per_s"] < -3.0
    assert c.yaw["final"] < -20.0
    assert abs(c.yaw["final"]) > 20 * abs(t.yaw["final"]) + 10.0


def test_the_mapper_loses_the_collinear_hexarotor():
    """Eq. (11) needs its hover inside the bounds (third prerequisite); the collinear failure
    puts the opposite rotor on its bound, and the mapper rolls the vehicle over."""
    r = simulate(COLLINEAR, {3: 1.0}, duration=8.0, controller="mapper", recovery_hover="static")
    assert r.status == "diverged"
    assert len(r.series.t) < 8.0 * 500  # stopped early
    assert r.altitude_loss_m > 9.5 and r.ground_contact_s is not None  # from 10 m to the ground
    assert r.note.startswith("hit the ground (z = 0)")


def test_a_lost_run_ends_at_ground_contact_with_the_motors_on_command():
    """The run stops at z = 0 with the contact time and speed on the straight line of the last
    step; until then every healthy rotor's speed is the exact first-order response (5 ms) to the
    speed its command asked for: nothing but the controller winds the motors down."""
    quiet = dataclasses.replace(NonIdealities.ideal(), motor_time_constant_s=0.005)
    r = simulate(
        COLLINEAR,
        {3: 0.2},
        duration=5.0,
        nonideal=quiet,
        reference_position=(0, 0, 2),
        recovery_hover="static",
    )
    s, dt = r.series, 1.0 / r.rate_hz
    assert r.status == "diverged" and len(s.t) < 5.0 * 500
    t_last, z_last, vz_last = s.t[-1], s.position[-1, 2], s.velocity[-1, 2]
    assert 0 < z_last < 0.5 and t_last < r.ground_contact_s <= t_last + dt
    assert z_last + vz_last * (r.ground_contact_s - t_last) == pytest.approx(0.0, abs=0.01)
    assert r.impact_vertical_speed_m_s == pytest.approx(-vz_last, rel=0.02)
    assert r.impact_speed_m_s >= r.impact_vertical_speed_m_s > 3.0
    k_f = Plant(COLLINEAR, dt=dt, nonideal=quiet, rng=np.random.default_rng(0)).k_f
    w = s.speed_hz * 2 * np.pi
    w_cmd = np.sqrt(s.command / k_f)
    decay = np.exp(-dt / 0.005)
    healthy = [i for i, rid in enumerate(COLLINEAR.ids) if rid != 3]
    predicted = w_cmd[:-1] + (w[:-1] - w_cmd[:-1]) * decay
    assert np.abs(predicted - w[1:])[:, healthy].max() < 1e-3 * w.max()
    assert w[-1, healthy].max() > 0 or np.all(s.command[-1, healthy] == 0)


@pytest.mark.parametrize(
    "kwargs", [{"reference_position": (0, 0, 0)}, {"start_position": (0, 0, -1)}]
)
def test_a_run_starts_above_the_ground(kwargs):
    with pytest.raises(OptionError, match="z > 0"):
        simulate(TILTED, {}, duration=1.0, **kwargs)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mapper", "allocator"])
@pytest.mark.parametrize("rotor", [1, 2, 3, 4, 5, 6])
def test_tilted_hexarotor_recovers_from_any_single_failure(rotor, controller):
    """Acceptance: any single rotor, both controllers, the paper's non-idealities, 20 s."""
    r = simulate(TILTED, {rotor: 5.0}, duration=20.0, controller=controller)
    assert_recovered(r)
    opposite = {1: 4, 2: 5, 3: 6, 4: 1, 5: 2, 6: 3}[rotor]
    assert r.hover.constant_set == {opposite: 0.0}


@pytest.mark.slow
@pytest.mark.parametrize(("delay", "recovers"), [(0.0, True), (0.02, True), (0.05, False)])
def test_detection_delay_budget(delay, recovers):
    """The weak moment direction left by the failure (0.003 N m per N) cannot stop the spin a
    late switch lets build up: 20 ms of detection delay is recovered from, 50 ms is not."""
    r = simulate(TILTED, {3: 5.0}, duration=20.0, recovery=RecoveryOptions(detection_delay_s=delay))
    assert r.recovered is recovers


def test_a_second_failure_restarts_the_recovery():
    octo = load_vehicle("octorotor-x")
    r = simulate(octo, [(5, 3.0), (1, 1.0)], duration=7.0, nonideal=NonIdealities.ideal())
    assert r.failures == ((1, 1.0), (5, 3.0))
    assert r.detections == pytest.approx((1.01, 3.01))
    assert r.phase_times["II"] == pytest.approx(3.01)  # the recovery from the latest failure
    assert r.hover.failed == (1, 5)
    assert r.recovered, r.note


def test_the_phases_hand_over_as_sec_vi_says():
    """Phase by phase, without flying: what ends each one and what the next one flies."""
    nominal, failed = hover_point(TILTED), hover_point(TILTED, [3])
    ctrl = HoverController(TILTED, nominal)
    feedback = Feedback(NonIdealities.ideal(), dt=0.002, rng=np.random.default_rng(0))
    feedback.reset(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
    flight = Flight(
        target=np.zeros(3),
        recovery=RecoveryOptions(),
        controller=RecoveryController(ctrl),
        feedback=feedback,
    )
    flight.enter(NominalFlight(start_s=0.0, hover=nominal))
    assert flight.phase.successor(flight, 100.0) is None  # only a detection ends phase I

    flight.enter(SettleAttitude(start_s=1.0, hover=failed))  # a detection
    assert ctrl.point is failed and flight.detections == [1.0]
    assert flight.phase.position_gain is False
    assert flight.phase_times == {"I": 0.0, "II": 1.0, "III": None, "IV": None, "return_end": None}
    feedback.rate = np.array([0.0, 0.0, 1.0])  # spinning: not settled until settle_max_s
    assert flight.phase.successor(flight, 3.9) is None
    feedback.rate = np.zeros(3)
    assert flight.phase.successor(flight, 1.4) is None  # settled, but before settle_min_s
    feedback.position = np.array([0.0, 1.0, 0.0])
    flight.advance(1.5)
    hold = flight.phase
    assert isinstance(hold, HoldPosition) and hold.position.tolist() == [0.0, 1.0, 0.0]
    assert flight.reference_position is hold.position and flight.phase_times["III"] == 1.5

    feedback.velocity = np.array([0.1, 0.0, 0.0])  # above the speed threshold
    assert flight.phase.successor(flight, 5.0) is None
    feedback.velocity = np.zeros(3)
    flight.advance(2.0)
    back = flight.phase
    assert isinstance(back, ReturnToReference)
    assert back.duration_s == pytest.approx(1.875 * 1.0 / 0.5)  # 1 m at 0.5 m/s peak
    flight.advance(2.0 + back.duration_s / 2)
    assert flight.reference_position == pytest.approx([0.0, 0.5, 0.0])
    assert flight.phase_times["return_end"] is None
    flight.advance(2.0 + back.duration_s)
    assert flight.phase_times["return_end"] == pytest.approx(2.0 + back.duration_s)

    flight.enter(SettleAttitude(start_s=9.0, hover=hover_point(TILTED, [3, 6])))  # another one
    assert flight.phase_times == {"I": 0.0, "II": 9.0, "III": None, "IV": None, "return_end": None}


def test_collinear_hexarotor_recovers_into_its_spinning_hover():
    """No static hover after rotor 3 (the opposite rotor would have to leave H): the default
    recovery flies the relaxed hover of Mueller & D'Andrea (141 W).  Over the last quarter of
    20 s the body rate and the thrusts are those of ``relaxed_hover`` within 1 %; asked for a
    static recovery the same failure flies the hover with rotor 6 on its bound instead."""
    from hoverkit.feasibility.relaxed.hover import relaxed_hover

    r = simulate(COLLINEAR, {3: 2.0}, duration=20.0)
    assert r.hover.source == "relaxed_hover"
    assert_recovered(r)
    s = r.series
    tail = s.t >= 15.0
    relaxed = relaxed_hover(COLLINEAR.without([3]))
    rate = np.mean(np.linalg.norm(s.rate[tail], axis=1))
    assert rate == pytest.approx(relaxed.rotation_rate_rad_s, rel=0.01)
    flown = dict(zip(s.ids, np.mean(s.thrust[tail], axis=0), strict=True))
    for rid, f in relaxed.thrust_n.items():
        assert flown[rid] == pytest.approx(f, rel=0.01, abs=0.02), rid
    static = simulate(COLLINEAR, {3: 2.0}, duration=2.1, recovery_hover="static")
    assert static.hover.source == "thrust_bounds"
    assert static.hover.static_hover["relaxed_hover"]["status"] == "not_asked"
    with pytest.raises(OptionError, match="recovery_hover 'best' is unknown"):
        simulate(COLLINEAR, {3: 2.0}, duration=2.1, recovery_hover="best")
