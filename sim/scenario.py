"""The rotor-failure scenario of Michieletto et al. Sec. VI, flown in closed loop.

* Phase I: hover at ``p_r`` with the reference orientation.
* At ``t_f`` rotor ``k``'s thrust drops to 0 in the plant.  The controller does not know yet.
* Phase II (from ``t_f`` + the detection delay): the controller switches to the failure set and
  its hover (:func:`~hoverkit.sim.controller.hover_point`: new ``d*``, ``b2``, constant set, e.g.
  the opposite rotor off) with ``K_p = 0``, until the attitude has settled (attitude error and
  body rate below thresholds, after a minimum time; or a maximum time).
* Phase III: ``K_p`` back on, holding the position measured at that instant, until the speed
  falls below a threshold (after a minimum time).
* Phase IV: back to ``p_r`` along a minimum-jerk trajectory (its velocity and acceleration fed
  forward), whose duration follows from the distance and a peak speed.

Another failure restarts phase II with the larger failure set.  The run stops early if the
vehicle flies off (``divergence_m``) or the state stops being finite.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields

import numpy as np

from hoverkit.alloc.errors import OptionError, RotorIdError
from hoverkit.alloc.vehicle import Vehicle

from .controller import ControllerGains, HoverController, HoverPoint, hover_point
from .plant import NonIdealities, Plant
from .result import SimulationResult, build_result
from .sensing import Feedback

PHASES = ("I", "II", "III", "IV")

#: Limits of a run: ``duration`` in (0, MAX_DURATION_S] s, ``rate_hz`` in RATE_RANGE_HZ, and
#: ``duration * rate_hz`` between MIN_STEPS and MAX_STEPS control steps (the recorded state is
#: about 0.4 kB per step for 8 rotors, and each step costs some 60 us); ``seed`` in [0, MAX_SEED].
MAX_DURATION_S = 600.0
RATE_RANGE_HZ = (20.0, 1e5)
MIN_STEPS = 10
MAX_STEPS = 300_000
MAX_SEED = 2**32 - 1


def check_rate(rate_hz: float) -> float:
    """``rate_hz`` [Hz] if a finite number in :data:`RATE_RANGE_HZ`, else :class:`OptionError`."""
    lo, hi = RATE_RANGE_HZ
    if not (
        isinstance(rate_hz, int | float)
        and not isinstance(rate_hz, bool)
        and math.isfinite(rate_hz)
        and lo <= rate_hz <= hi
    ):
        raise OptionError(f"rate_hz {rate_hz!r} must be in [20, 1e5] Hz (default 500)")
    return float(rate_hz)


def check_steps(duration: float, rate_hz: float, *, names=("duration", "rate_hz")) -> int:
    """The number of control steps of a run of ``duration`` [s] at ``rate_hz`` [Hz], if in
    [:data:`MIN_STEPS`, :data:`MAX_STEPS`], else :class:`OptionError` naming ``names`` (the
    duration's and the rate's, e.g. the command-line options) and the fix."""
    steps = int(round(duration * rate_hz))
    d, r = names
    if steps < MIN_STEPS:
        raise OptionError(
            f"{d} {duration!r} s at {r} {rate_hz:g} Hz is {steps} control steps; give at least "
            f"{MIN_STEPS} ({d} >= {MIN_STEPS / rate_hz:g} s)"
        )
    if steps > MAX_STEPS:
        raise OptionError(
            f"{d} {duration!r} s at {r} {rate_hz:g} Hz is {steps} control steps, more than "
            f"{MAX_STEPS}; give {d} <= {MAX_STEPS / rate_hz:g} s or a lower {r}"
        )
    return steps


@dataclass(frozen=True, kw_only=True)
class RecoveryOptions:
    """Thresholds and timings of the failure scenario (Sec. VI leaves them open).

    Parameters
    ----------
    detection_delay_s : float
        From the failure to the controller's switch to the failure set [s].
    settle_min_s, settle_max_s : float
        Phase II lasts at least / at most this long [s].
    settle_attitude_deg, settle_rate_rad_s : float
        Phase II ends once the attitude error and the body rate are below these.
    hold_min_s : float
        Phase III lasts at least this long [s].
    speed_threshold_m_s : float
        Phase IV starts once the measured speed is below this [m/s].
    return_speed_m_s, return_min_s : float
        Peak speed [m/s] and shortest duration [s] of the return trajectory.
    position_tolerance_m, attitude_tolerance_deg : float
        "Recovered" needs the final position error, attitude error and yaw error within these.
    divergence_m : float
        The run stops when the position error exceeds this [m].
    """

    detection_delay_s: float = 0.01
    settle_min_s: float = 0.5
    settle_max_s: float = 3.0
    settle_attitude_deg: float = 3.0
    settle_rate_rad_s: float = 0.3
    hold_min_s: float = 0.5
    speed_threshold_m_s: float = 0.05
    return_speed_m_s: float = 0.5
    return_min_s: float = 2.0
    position_tolerance_m: float = 0.1
    attitude_tolerance_deg: float = 5.0
    divergence_m: float = 50.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            zero_ok = f.name in ("detection_delay_s", "settle_min_s", "hold_min_s")
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or value < 0
                or (value == 0 and not zero_ok)
            ):
                need = ">= 0" if zero_ok else "> 0"
                raise OptionError(f"{f.name} {value!r} must be a finite number {need}")
            object.__setattr__(self, f.name, float(value))
        if self.settle_max_s < self.settle_min_s:
            raise OptionError(
                f"settle_max_s {self.settle_max_s} is below settle_min_s {self.settle_min_s}; "
                "give settle_max_s >= settle_min_s"
            )


def _failure_schedule(vehicle: Vehicle, failures, duration: float) -> list[tuple[int, float]]:
    if isinstance(failures, Mapping):
        items = list(failures.items())
    else:
        try:
            items = [tuple(f) for f in failures]
        except TypeError:
            raise OptionError(
                f"failures {failures!r} must be {{id: time_s}} or (id, time_s) pairs"
            ) from None
    schedule = []
    seen = set()
    for item in items:
        if len(item) != 2:
            raise OptionError(f"failure {item!r} must be an (id, time_s) pair")
        rid, t = item
        if isinstance(rid, bool) or not isinstance(rid, int | np.integer):
            raise RotorIdError(f"failure rotor id {rid!r} is not an integer")
        rid = int(rid)
        if rid not in vehicle.ids:
            raise RotorIdError(
                f"rotor id {rid} is not a rotor of {vehicle.name} "
                f"(ids: {','.join(map(str, vehicle.ids))})"
            )
        if rid in seen:
            raise RotorIdError(f"rotor {rid} fails twice; give each rotor one failure time")
        seen.add(rid)
        if isinstance(t, bool) or not isinstance(t, int | float) or not 0 <= t < duration:
            raise OptionError(
                f"failure time {t!r} s of rotor {rid} must lie in [0, {duration}) s (the run)"
            )
        schedule.append((rid, float(t)))
    if len(schedule) >= vehicle.n:
        raise RotorIdError(f"failing all {vehicle.n} rotors leaves nothing to fly with")
    return sorted(schedule, key=lambda f: (f[1], f[0]))


def minimum_jerk(start: np.ndarray, end: np.ndarray, duration: float, t: float):
    """Position, velocity, acceleration at ``t`` [s] of the quintic rest-to-rest path."""
    s = min(max(t / duration, 0.0), 1.0)
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    acc = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    delta = end - start
    return start + pos * delta, vel * delta, acc * delta


def simulate(
    vehicle: Vehicle,
    failures: Mapping[int, float] | Iterable[tuple[int, float]],
    *,
    duration: float = 20.0,
    controller: str = "mapper",
    nonideal: NonIdealities | None = None,
    rate_hz: float = 500.0,
    seed: int = 0,
    reference_position: Iterable[float] = (0.0, 0.0, 0.0),
    recovery: RecoveryOptions | None = None,
    gains: ControllerGains | None = None,
) -> SimulationResult:
    """Fly the failure scenario of Sec. VI and measure the recovery.

    Parameters
    ----------
    vehicle : Vehicle
        The healthy vehicle (fixed rotors).
    failures : {id: time_s} or (id, time_s) pairs
        Which rotors fail and when [s]; ``{}`` flies a plain hover.
    duration : float
        Simulated time [s], in (0, 600]; with ``rate_hz`` it makes 10 to 300 000 control steps.
    controller : str
        ``"mapper"`` (eq. 9-11) or ``"allocator"`` (the real-time allocator).
    nonideal : NonIdealities, optional
        Default: every effect of Sec. VI on (``NonIdealities()``); ``NonIdealities.ideal()``
        for none.
    rate_hz : float
        Controller and integration rate [Hz] (500), in [20, 1e5].
    seed : int
        Seed of every noise source, in [0, 2**32 - 1].
    reference_position : 3 floats
        ``p_r`` [m].
    recovery : RecoveryOptions, optional
        Scenario thresholds.
    gains : ControllerGains, optional
        Controller gains.

    Returns
    -------
    SimulationResult
    """
    t_start = time.perf_counter()
    if not isinstance(vehicle, Vehicle):
        raise OptionError(f"vehicle {vehicle!r} is not a Vehicle; load one with load_vehicle")
    if vehicle.failed:
        raise OptionError(
            f"{vehicle.name} already has failed rotors {sorted(vehicle.failed)}; give the healthy "
            "vehicle and schedule the failures"
        )
    if not (
        isinstance(duration, int | float)
        and not isinstance(duration, bool)
        and math.isfinite(duration)
        and 0 < duration <= MAX_DURATION_S
    ):
        raise OptionError(f"duration {duration!r} s must be a finite number > 0 and <= 600 s")
    rate_hz = check_rate(rate_hz)
    check_steps(float(duration), rate_hz)
    if (
        isinstance(seed, bool)
        or not isinstance(seed, int | np.integer)
        or not 0 <= seed <= MAX_SEED
    ):
        raise OptionError(f"seed {seed!r} must be an integer >= 0 and <= {MAX_SEED}")
    nonideal = NonIdealities() if nonideal is None else nonideal
    if not isinstance(nonideal, NonIdealities):
        raise OptionError(f"nonideal {nonideal!r} is not a NonIdealities")
    recovery = RecoveryOptions() if recovery is None else recovery
    if not isinstance(recovery, RecoveryOptions):
        raise OptionError(f"recovery {recovery!r} is not a RecoveryOptions")
    p_r = np.array(tuple(reference_position), dtype=float)
    if p_r.shape != (3,) or not np.all(np.isfinite(p_r)):
        raise OptionError(f"reference_position {reference_position!r} must be 3 finite numbers")
    schedule = _failure_schedule(vehicle, failures, float(duration))

    dt = 1.0 / float(rate_hz)
    steps = int(round(duration * rate_hz))
    rng = np.random.default_rng(int(seed))
    nominal = hover_point(vehicle)
    # the hover of every failure set to come, computed before flight (as a vehicle would)
    points: list[HoverPoint] = []
    failed_so_far: list[int] = []
    for rid, _ in schedule:
        failed_so_far.append(rid)
        points.append(hover_point(vehicle, failed_so_far))
    fail_steps = [int(math.ceil(t / dt - 1e-9)) for _, t in schedule]
    delay_steps = int(round(recovery.detection_delay_s / dt))
    detect_steps = [k + delay_steps for k in fail_steps]
    ids = vehicle.ids
    u_hover = np.array([nominal.u[rid] for rid in ids])

    plant = Plant(vehicle, dt=dt, nonideal=nonideal, rng=rng, position=p_r, thrust=u_hover)
    feedback = Feedback(nonideal, dt=dt, rng=rng)
    feedback.reset(plant.position, plant.velocity, plant.rotation, plant.rate)
    ctrl = HoverController(vehicle, nominal, gains=gains, mapper=controller)
    n = vehicle.n
    lower, upper = np.asarray(vehicle.lower), np.asarray(vehicle.upper)

    X = np.empty((steps, 13 + n))
    U = np.empty((steps, n))
    RD = np.empty((steps, 3, 3))
    REF = np.empty((steps, 3))
    PH = np.empty(steps, dtype=np.int8)
    BOUND = np.zeros((steps, n), dtype=bool)
    excess = 0.0

    phase = 1
    phase_times: dict[str, float | None] = {"I": 0.0, "II": None, "III": None, "IV": None}
    phase_times["return_end"] = None
    t_phase = 0.0
    p_hold = p_r.copy()
    ret_start = ret_T = t_ret = None
    zero3 = np.zeros(3)
    p_ref, v_ref, a_ref = p_r.copy(), zero3, zero3
    settle_cos = math.cos(math.radians(recovery.settle_attitude_deg))
    settle_rate2 = recovery.settle_rate_rad_s**2
    speed2 = recovery.speed_threshold_m_s**2
    diverge2 = recovery.divergence_m**2
    next_fail = 0
    next_detect = 0
    detections: list[float] = []
    stopped = steps
    loop_start = time.perf_counter()
    x = plant.x
    for k in range(steps):
        t = k * dt
        while next_fail < len(schedule) and fail_steps[next_fail] == k:
            plant.fail([schedule[next_fail][0]])
            next_fail += 1
        while next_detect < len(schedule) and detect_steps[next_detect] == k:
            ctrl.configure(points[next_detect])
            next_detect += 1
            detections.append(t)
            phase, t_phase = 2, t
            # the phase times describe the recovery from the latest failure
            phase_times.update(II=t, III=None, IV=None, return_end=None)
        R = plant.rotation
        feedback.update(k, x[0:3], x[3:6], R, x[10:13])
        pm, vm, Rm, wm = feedback.position, feedback.velocity, feedback.rotation, feedback.rate
        if phase == 2 and t - t_phase >= recovery.settle_min_s:
            E = ctrl.R_d.T @ Rm
            settled = (E[0, 0] + E[1, 1] + E[2, 2] - 1.0) / 2.0 >= settle_cos and float(
                wm @ wm
            ) <= settle_rate2
            if settled or t - t_phase >= recovery.settle_max_s:
                phase, t_phase = 3, t
                p_hold = pm.copy()
                p_ref, v_ref, a_ref = p_hold, zero3, zero3
                phase_times["III"] = t
        elif phase == 3 and t - t_phase >= recovery.hold_min_s and float(vm @ vm) <= speed2:
            phase, t_phase = 4, t
            ret_start = p_hold
            dist = float(np.linalg.norm(p_r - p_hold))
            ret_T = max(recovery.return_min_s, 1.875 * dist / recovery.return_speed_m_s)
            t_ret = t
            phase_times["IV"] = t
        if phase == 4:
            p_ref, v_ref, a_ref = minimum_jerk(ret_start, p_r, ret_T, t - t_ret)
            if phase_times["return_end"] is None and t - t_ret >= ret_T:
                phase_times["return_end"] = t
        u = ctrl.command(pm, vm, Rm, wm, p_ref, v_ref, a_ref, position_gain=phase != 2)
        X[k] = x
        U[k] = u
        RD[k] = ctrl.R_d
        REF[k] = p_ref
        PH[k] = phase
        BOUND[k] = ctrl.mapper.at_bound
        if ctrl.mapper.excess > excess:
            excess = ctrl.mapper.excess
        plant.step(u)
        e = x[0:3] - p_r
        if not float(e @ e) <= diverge2:  # also catches NaN
            stopped = k + 1
            break
    loop_time = time.perf_counter() - loop_start

    return build_result(
        vehicle=vehicle.name,
        controller=controller,
        schedule=schedule,
        detections=detections,
        duration=float(duration),
        rate_hz=float(rate_hz),
        seed=int(seed),
        nonideal=nonideal,
        p_r=p_r,
        phase_times=phase_times,
        fail_steps=fail_steps,
        detect_steps=detect_steps,
        steps=steps,
        stopped=stopped,
        ids=ids,
        lower=lower,
        upper=upper,
        record={"X": X, "U": U, "RD": RD, "REF": REF, "PH": PH, "BOUND": BOUND},
        excess=excess,
        hover=points[-1] if points else nominal,
        position_tolerance_m=recovery.position_tolerance_m,
        attitude_tolerance_deg=recovery.attitude_tolerance_deg,
        divergence_m=recovery.divergence_m,
        wall_time_s=time.perf_counter() - t_start,
        loop_wall_time_s=loop_time,
        gains={name: m.tolist() for name, m in ctrl.gains.matrices(vehicle).items()},
    )


__all__ = [
    "PHASES",
    "RecoveryOptions",
    "minimum_jerk",
    "simulate",
]
