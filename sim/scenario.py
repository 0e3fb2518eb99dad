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
vehicle flies off (``divergence_m``), the state stops being finite, or it reaches the ground
(``z = 0``; ``p_r`` is 10 m up by default): the contact's time and velocity are reported, and the
motors follow the controller's commands until then.

Each phase is a :class:`Phase` (:class:`NominalFlight`, :class:`SettleAttitude`,
:class:`HoldPosition`, :class:`ReturnToReference`): when it starts, the hover it flies and when it
ends.  :func:`simulate` checks its arguments, sets the vehicle up, flies the phases step by step
(:func:`fly`) and reports (:func:`~hoverkit.sim.result.build_result`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import ClassVar

import numpy as np

from hoverkit.arguments import count, in_range
from hoverkit.errors import OptionError, RotorIdError
from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.tolerances import SOLVED_RTOL

from .controller import ControllerGains, HoverController, HoverPoint
from .detector import DetectorOptions, ResidualDetector
from .disturbance import Disturbances
from .plant import NonIdealities, Plant
from .result import FlightLog, RunSettings, SimulationResult, build_result
from .sensing import Feedback
from .spinning import RecoveryController, recovery_hover_point
from .tilting_control import TiltController
from .vocabulary import (
    DEFAULT_ALTITUDE_M,
    DETECTION_DELAY_S,
    MAX_DURATION_S,
    MAX_SEED,
    PLANTS,
    RECOVERY_CHOICES,
)

#: Limits of a run: ``duration`` in (0, MAX_DURATION_S] s, ``rate_hz`` in RATE_RANGE_HZ, and
#: ``duration * rate_hz`` between MIN_STEPS and MAX_STEPS control steps (the recorded state is
#: about 0.4 kB per step for 8 rotors, and each step costs some 60 us); ``seed`` in [0, MAX_SEED].
RATE_RANGE_HZ = (20.0, 1e5)
MIN_STEPS = 10
MAX_STEPS = 300_000
#: Peak speed of the minimum-jerk path over its mean speed: the largest of ``30 s^2 (1 - s)^2``
#: (at ``s = 1/2``); a return of length ``L`` at peak speed ``v`` takes ``1.875 L / v``.
MINIMUM_JERK_PEAK_RATIO = 1.875


def check_rate(rate_hz: float) -> float:
    """``rate_hz`` [Hz] if a finite number in :data:`RATE_RANGE_HZ`, else :class:`OptionError`."""
    lo, hi = RATE_RANGE_HZ
    return float(
        in_range("rate_hz", rate_hz, lo, hi, unit="Hz", hint="give one in [20, 1e5] (default 500)")
    )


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

    detection_delay_s: float = DETECTION_DELAY_S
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


def _partial_losses(partial, schedule) -> dict[int, float]:
    """``{id: fraction}`` checked: rotors of the schedule, each fraction in [0, 1) of the
    largest thrust left to the rotor (0: a total loss)."""
    if partial is None:
        return {}
    if not isinstance(partial, Mapping):
        raise OptionError(f"partial {partial!r} must be {{id: fraction of the thrust left}}")
    failing = {rid for rid, _ in schedule}
    out = {}
    for rid, fraction in partial.items():
        if rid not in failing:
            raise RotorIdError(
                f"partial loss of rotor {rid!r}: it is not among the failures "
                f"{sorted(failing)}; schedule its failure too"
            )
        if (
            isinstance(fraction, bool)
            or not isinstance(fraction, int | float)
            or not 0 <= fraction < 1
        ):
            raise OptionError(
                f"partial loss of rotor {rid}: the thrust left {fraction!r} must be a fraction "
                "in [0, 1) of the rotor's largest thrust (0: a total loss)"
            )
        out[int(rid)] = float(fraction)
    return out


def _stuck_schedule(vehicle: Vehicle, stuck, duration: float) -> list[tuple[int, float]]:
    """The servos that stick, ``{id: time_s}`` or ``(id, time_s)`` pairs, checked: tiltable
    units of ``vehicle``, each once, within the run; sorted by time."""
    items = list(stuck.items()) if isinstance(stuck, Mapping) else [tuple(f) for f in stuck]
    out, seen = [], set()
    for item in items:
        if len(item) != 2:
            raise OptionError(f"stuck servo {item!r} must be an (id, time_s) pair")
        rid, t = item
        if isinstance(rid, bool) or not isinstance(rid, int | np.integer) or rid not in vehicle.ids:
            raise RotorIdError(
                f"stuck servo {rid!r} is not a unit of {vehicle.name} "
                f"(ids: {','.join(map(str, vehicle.ids))})"
            )
        rid = int(rid)
        if not vehicle.rotors[vehicle.index(rid)].tiltable:
            raise RotorIdError(f"unit {rid} of {vehicle.name} does not tilt: no servo to stick")
        if rid in seen:
            raise RotorIdError(f"the servo of unit {rid} sticks twice; give it one time")
        seen.add(rid)
        if isinstance(t, bool) or not isinstance(t, int | float) or not 0 <= t < duration:
            raise OptionError(
                f"servo stuck time {t!r} s of unit {rid} must lie in [0, {duration}) s (the run)"
            )
        out.append((rid, float(t)))
    return sorted(out, key=lambda f: (f[1], f[0]))


def minimum_jerk(start: np.ndarray, end: np.ndarray, duration: float, t: float):
    """Position, velocity, acceleration at ``t`` [s] of the quintic rest-to-rest path."""
    duration = float(duration)  # Python floats: the same IEEE arithmetic, faster
    s = min(max(float(t) / duration, 0.0), 1.0)
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    acc = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    delta = end - start
    return start + pos * delta, vel * delta, acc * delta


# --- the phases ----------------------------------------------------------------------------------
@dataclass(kw_only=True)
class Phase:
    """One phase of the scenario (Sec. VI).

    It starts at ``start_s`` [s] (:meth:`Flight.enter`, which calls :meth:`begin`); it flies the
    controller (mapper or allocator, chosen for the run) on ``hover``, the hover point of its
    failure set, with ``K_p`` on unless :attr:`position_gain` is false; :meth:`track` sets the
    position reference of each step; :meth:`successor` says when the phase ends and which
    phase follows.  A detected failure ends any phase (:class:`SettleAttitude` follows).
    """

    #: 1-4 as recorded in the time series; the key of ``phase_times``
    number: ClassVar[int]
    name: ClassVar[str]
    position_gain: ClassVar[bool] = True

    start_s: float
    hover: HoverPoint

    def begin(self, flight: Flight) -> None:
        """Set up at the start: nothing by default."""

    def track(self, flight: Flight, t: float) -> None:
        """Set the reference for the step at ``t`` [s]: by default keep the one it has."""

    def successor(self, flight: Flight, t: float) -> Phase | None:
        """The phase that follows if this one ends at ``t`` [s]; ``None`` while it goes on."""
        return None


@dataclass(kw_only=True)
class NominalFlight(Phase):
    """Phase I: hover at ``p_r`` on the healthy vehicle's hover point.  Only a detected
    failure ends it."""

    number: ClassVar[int] = 1
    name: ClassVar[str] = "I"

    def begin(self, flight: Flight) -> None:
        zero = np.zeros(3)
        flight.set_reference(flight.target.copy(), zero, zero)


@dataclass(kw_only=True)
class SettleAttitude(Phase):
    """Phase II: from a detection on, the controller flies the failure set's ``hover`` (new
    ``d*``, ``b2``, constant set) with ``K_p = 0``, until the attitude has settled.

    It ends once it has lasted ``settle_min_s`` and the attitude error (angle of ``R_d^T R``,
    measured) is below ``settle_attitude_deg`` and the measured body rate below
    ``settle_rate_rad_s``, or once it has lasted ``settle_max_s``; :class:`HoldPosition`
    follows.  The reference stays what the previous phase left (its velocity and acceleration
    are still fed forward): ``p_r`` after phase I, the last point of the return when a further
    failure comes during phase IV.  Starting it resets the later phase times: they describe
    the recovery from the latest failure.
    """

    number: ClassVar[int] = 2
    name: ClassVar[str] = "II"
    position_gain: ClassVar[bool] = False

    def begin(self, flight: Flight) -> None:
        flight.controller.configure(self.hover)
        flight.detections.append(self.start_s)
        flight.phase_times.update(III=None, IV=None, return_end=None)

    def successor(self, flight: Flight, t: float) -> Phase | None:
        elapsed = t - self.start_s
        if elapsed < flight.recovery.settle_min_s:
            return None
        if self.settled(flight) or elapsed >= flight.recovery.settle_max_s:
            fb = flight.feedback
            position = flight.controller.centre_position(fb.position, fb.rotation).copy()
            return HoldPosition(start_s=t, hover=self.hover, position=position)
        return None

    @staticmethod
    def settled(flight: Flight) -> bool:
        """Measured attitude error and body rate below the settling thresholds."""
        E = flight.controller.R_d.T @ flight.feedback.rotation
        rate = flight.controller.rate_error(flight.feedback.rate)
        cos_error = (E[0, 0] + E[1, 1] + E[2, 2] - 1.0) / 2.0
        return cos_error >= flight.settle_cos and float(rate @ rate) <= flight.settle_rate_sq


@dataclass(kw_only=True)
class HoldPosition(Phase):
    """Phase III: ``K_p`` back on, holding ``position`` (measured when phase II ended) [m].

    It ends once it has lasted ``hold_min_s`` and the measured speed is below
    ``speed_threshold_m_s``; :class:`ReturnToReference` follows, over a duration
    ``max(return_min_s, 1.875 L / return_speed_m_s)`` for a distance ``L`` to ``p_r`` (the
    minimum-jerk path's peak speed is 1.875 times its mean).

    On a spinning hover the speed is that of the hover circle's centre, the mean of the
    measured velocity over the last revolution (``2 pi / |omega|`` at the measured rate, and
    the phase at least that long): it does not lean on the model's circle, which is not the one
    flown when the plant spins at another rate (RotorPy's rotor drag slows the hummingbird's
    spin from 19.9 to 12.8 rad/s, and the model's centre velocity then never fell below the
    threshold, so the return never began).
    """

    number: ClassVar[int] = 3
    name: ClassVar[str] = "III"

    position: np.ndarray
    _seen: list = field(default_factory=list, repr=False, compare=False)  # (t, v) if spinning

    def begin(self, flight: Flight) -> None:
        zero = np.zeros(3)
        flight.set_reference(self.position, zero, zero)

    def centre_velocity(self, flight: Flight, t: float) -> np.ndarray | None:
        """The velocity [m/s] the hold must bring below the threshold (class docstring);
        ``None`` while a spinning hover has not yet made one revolution in the phase."""
        fb = flight.feedback
        if getattr(flight.controller, "spinning", None) is None:
            return flight.controller.centre_velocity(fb.velocity, fb.rotation)
        self._seen.append((t, np.array(fb.velocity, dtype=float)))
        rate = math.sqrt(float(fb.rate @ fb.rate))
        period = 2.0 * math.pi / rate if rate > 0.0 else math.inf
        if t - self.start_s < period:
            return None
        while self._seen[0][0] < t - period:
            self._seen.pop(0)
        return np.mean([v for _, v in self._seen], axis=0)

    def successor(self, flight: Flight, t: float) -> Phase | None:
        recovery = flight.recovery
        v = self.centre_velocity(flight, t)
        if (
            v is None
            or t - self.start_s < recovery.hold_min_s
            or not float(v @ v) <= flight.speed_sq
        ):
            return None
        distance = float(np.linalg.norm(flight.target - self.position))
        duration = max(
            recovery.return_min_s, MINIMUM_JERK_PEAK_RATIO * distance / recovery.return_speed_m_s
        )
        return ReturnToReference(
            start_s=t, hover=self.hover, origin=self.position, duration_s=duration
        )


@dataclass(kw_only=True)
class ReturnToReference(Phase):
    """Phase IV: from ``origin`` [m] back to ``p_r`` along the minimum-jerk path of
    ``duration_s`` [s] (:func:`minimum_jerk`; its velocity and acceleration fed forward), then
    hovering there.  ``phase_times["return_end"]`` marks the arrival; only a further failure
    ends the phase."""

    number: ClassVar[int] = 4
    name: ClassVar[str] = "IV"

    origin: np.ndarray
    duration_s: float

    def track(self, flight: Flight, t: float) -> None:
        elapsed = t - self.start_s
        flight.set_reference(*minimum_jerk(self.origin, flight.target, self.duration_s, elapsed))
        if flight.phase_times["return_end"] is None and elapsed >= self.duration_s:
            flight.phase_times["return_end"] = t


PHASES = tuple(p.name for p in (NominalFlight, SettleAttitude, HoldPosition, ReturnToReference))


@dataclass(kw_only=True)
class Flight:
    """The scenario in flight: the phase flown, the reference it gives the controller
    (``reference_position`` [m], ``reference_velocity`` [m/s], ``reference_acceleration``
    [m/s^2], world frame), the start of each phase [s] and the detection times [s]."""

    target: np.ndarray
    recovery: RecoveryOptions
    controller: RecoveryController
    feedback: Feedback
    phase: Phase | None = None
    reference_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    reference_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    reference_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    phase_times: dict[str, float | None] = field(
        default_factory=lambda: dict.fromkeys((*PHASES, "return_end"))
    )
    detections: list[float] = field(default_factory=list)
    detector: ResidualDetector | None = None
    detected: list[tuple[int, float]] = field(default_factory=list)
    hover_flown: HoverPoint | None = None
    recovery_choice: str = "auto"

    def __post_init__(self) -> None:
        recovery = self.recovery
        self.settle_cos = math.cos(math.radians(recovery.settle_attitude_deg))
        self.settle_rate_sq = recovery.settle_rate_rad_s**2
        self.speed_sq = recovery.speed_threshold_m_s**2
        self.recovery_dt = self.feedback.dt

    def set_reference(self, position: np.ndarray, velocity: np.ndarray, acceleration) -> None:
        self.reference_position = position
        self.reference_velocity = velocity
        self.reference_acceleration = acceleration

    def enter(self, phase: Phase) -> None:
        """Start ``phase`` (at its ``start_s``)."""
        self.phase = phase
        self.phase_times[phase.name] = phase.start_s
        phase.begin(self)

    def advance(self, t: float) -> None:
        """The step at ``t`` [s], after the feedback: end the phase if it is over, then let the
        phase flown set the reference."""
        following = self.phase.successor(self, t)
        if following is not None:
            self.enter(following)
        self.phase.track(self, t)

    def command(self) -> np.ndarray:
        """The rotor commands [N] for the latest measurement and the reference."""
        fb = self.feedback
        return self.controller.command(
            fb.position,
            fb.velocity,
            fb.rotation,
            fb.rate,
            self.reference_position,
            self.reference_velocity,
            self.reference_acceleration,
            position_gain=self.phase.position_gain,
            age_s=fb.age_steps * self.recovery_dt,
        )


# --- failures, the record and the loop ------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class FailureEvent:
    """Rotor ``rotor`` stops at ``time_s`` [s] (control step ``failure_step``; ``kind``
    ``"thrust"``), or its servo sticks (``kind`` ``"servo"``, a tiltable unit); the controller
    learns of it at ``detection_step`` and flies ``hover``, the hover of every failure so far."""

    rotor: int
    time_s: float
    failure_step: int
    detection_step: int
    hover: HoverPoint
    kind: str = "thrust"


def failure_events(
    vehicle: Vehicle,
    schedule: Iterable[tuple[int, float]],
    dt: float,
    detection_delay_s: float,
    stuck: Iterable[tuple[int, float]] = (),
    nominal: HoverPoint | None = None,
    requirements=None,
    choice: str = "auto",
) -> tuple[FailureEvent, ...]:
    """The events of a checked, time-sorted schedule (and of the servos that stick, ``stuck``),
    with the hover of every failure set to come computed before flight (as a vehicle would).
    A failure at ``t`` falls on the first step at or after ``t``; its detection
    ``round(detection_delay_s / dt)`` steps later.  A stuck servo is taken to hold the angles
    of the hover flown before it sticks (``nominal`` at first)."""
    delay_steps = int(round(detection_delay_s / dt))
    failed: list[int] = []
    held: dict[int, tuple[float, float]] = {}
    events = []
    hover = nominal
    timeline = sorted(
        [(t, rid, "thrust") for rid, t in schedule] + [(t, rid, "servo") for rid, t in stuck]
    )
    for t, rid, kind in timeline:
        if kind == "thrust":
            failed.append(rid)
        else:
            held[rid] = getattr(hover, "angles", {}).get(rid, (0.0, 0.0))
        step = int(math.ceil(t / dt - SOLVED_RTOL))
        hover = recovery_hover_point(vehicle, failed, dict(held), requirements, choice)
        events.append(
            FailureEvent(
                rotor=rid,
                time_s=t,
                failure_step=step,
                detection_step=step + delay_steps,
                hover=hover,
                kind=kind,
            )
        )
    return tuple(events)


class FlightRecorder:
    """What the loop records at every step, preallocated for the whole run (:class:`FlightLog`
    names the arrays)."""

    def __init__(self, steps: int, n: int, *, tiltable: bool = False) -> None:
        self.state = np.empty((steps, 13 + n))
        self.tilt = np.empty((steps, n, 2)) if tiltable else None
        self.command = np.empty((steps, n))
        self.desired_rotation = np.empty((steps, 3, 3))
        self.reference = np.empty((steps, 3))
        self.phase = np.empty(steps, dtype=np.int8)
        self.at_bound = np.zeros((steps, n), dtype=bool)
        self.max_command_excess_n = 0.0
        self.ground_contact: tuple[float, np.ndarray] | None = None

    def touch_down(self, t, dt, z0, v0, z1, v1) -> None:
        """The step from ``t`` [s] took the vehicle from height ``z0 > 0`` to ``z1 <= 0`` [m]:
        the contact time and velocity, linear in the step (``s = z0 / (z0 - z1)`` of it)."""
        s = z0 / (z0 - z1) if z0 > z1 else 1.0
        self.ground_contact = (t + s * dt, np.asarray(v0) + s * (np.asarray(v1) - v0))

    def record(self, k: int, x: np.ndarray, u: np.ndarray, flight: Flight, plant: Plant) -> None:
        """Step ``k``: the plant state ``x`` before it (and the servo angles), the commands
        ``u`` and the controller."""
        ctrl = flight.controller
        self.state[k] = x
        if self.tilt is not None:
            self.tilt[k] = plant.servos.angles
        self.command[k] = u
        self.desired_rotation[k] = ctrl.R_d
        self.reference[k] = flight.reference_position
        self.phase[k] = flight.phase.number
        self.at_bound[k] = ctrl.mapper.at_bound
        if ctrl.mapper.excess > self.max_command_excess_n:
            self.max_command_excess_n = ctrl.mapper.excess

    def log(
        self, flown: int, flight: Flight, events: tuple[FailureEvent, ...], nominal: HoverPoint
    ) -> FlightLog:
        """The first ``flown`` steps as a :class:`FlightLog`."""
        ctrl = flight.controller
        detector_log = None
        detection_steps = tuple(e.detection_step for e in events)
        hover = events[-1].hover if events else nominal
        if flight.detector is not None:
            detector_log = detector_findings(flight, events)
            dt = flight.recovery_dt
            detection_steps = tuple(int(round(t / dt)) for _, t in flight.detected)
            hover = flight.hover_flown if flight.detected else nominal
        return FlightLog(
            state=self.state[:flown],
            command=self.command[:flown],
            desired_rotation=self.desired_rotation[:flown],
            reference=self.reference[:flown],
            phase=self.phase[:flown],
            at_bound=self.at_bound[:flown],
            tilt=None if self.tilt is None else self.tilt[:flown],
            failure_steps=tuple(e.failure_step for e in events),
            detection_steps=detection_steps,
            detections=tuple(flight.detections),
            phase_times=flight.phase_times,
            max_command_excess_n=self.max_command_excess_n,
            ground_contact=self.ground_contact,
            detector=detector_log,
            hover=hover,
            gains={name: m.tolist() for name, m in ctrl.gains.matrices(ctrl.vehicle).items()},
        )


def switch_on_detection(
    vehicle: Vehicle, flight: Flight, column: int, t: float, hovers: dict, requirements=None
) -> None:
    """The residual detector found column ``column``'s rotor failed at ``t`` [s]: phase II on
    the hover of every rotor detected so far (computed now unless the schedule had it)."""
    rid = vehicle.ids[column]
    flight.detected.append((rid, t))
    failed = frozenset(r for r, _ in flight.detected)
    hover = hovers.get(failed)
    if hover is None:
        hover = hovers[failed] = recovery_hover_point(
            vehicle, sorted(failed), requirements=requirements, choice=flight.recovery_choice
        )
    flight.enter(SettleAttitude(start_s=t, hover=hover))
    flight.hover_flown = hover
    u = np.array([hover.u.get(r, 0.0) for r in vehicle.ids])
    flight.detector.set_hover(u, [column])


def detector_findings(flight: Flight, events: tuple[FailureEvent, ...]) -> dict:
    """The detector's settings and findings for the result (:attr:`SimulationResult.detector`):
    each detection's delay from its rotor's failure (``None``: that rotor had not failed, a
    false alarm), and the failed rotors never detected."""
    det = flight.detector
    failed_at = {e.rotor: e.time_s for e in events if e.kind == "thrust"}
    detections = []
    for rid, t in flight.detected:
        t_fail = failed_at.get(rid)
        delay = None if t_fail is None or t_fail > t else t - t_fail
        detections.append({"rotor": rid, "time_s": t, "delay_s": delay})
    seen = {r for r, _ in flight.detected}
    return {
        "threshold_fraction": det.options.threshold_fraction,
        "confirm_samples": det.options.confirm_samples,
        "threshold_rad_s2": det.nominal_threshold_rad_s2,
        "detections": detections,
        "missed": sorted(r for r in failed_at if r not in seen),
    }


def fly(
    settings: RunSettings,
    flight: Flight,
    plant: Plant,
    events: tuple[FailureEvent, ...],
    recorder: FlightRecorder,
) -> int:
    """The control loop: per step the failures and detections due, the feedback, the phase,
    the commands and one plant step.  Returns the steps flown: all of them, or up to the one
    that left ``divergence_m`` of ``p_r`` (or made the state non-finite), or that reached the
    ground ``z = 0`` (:meth:`FlightRecorder.touch_down`).  Until then the motors follow the
    commands: nothing in the plant winds them down."""
    dt, p_r = settings.dt, settings.reference_position
    diverge_sq = flight.recovery.divergence_m**2
    next_failure = next_detection = 0
    detector = flight.detector
    hovers = {frozenset(e.hover.failed): e.hover for e in events if e.kind == "thrust"}
    x = plant.x  # updated in place by plant.step
    for k in range(settings.steps):
        t = k * dt
        while next_failure < len(events) and events[next_failure].failure_step == k:
            event = events[next_failure]
            if event.kind == "servo":
                plant.stick([event.rotor])
            else:
                plant.fail([event.rotor], settings.partial.get(event.rotor, 0.0))
            next_failure += 1
        while (
            detector is None
            and next_detection < len(events)
            and events[next_detection].detection_step == k
        ):
            flight.enter(SettleAttitude(start_s=t, hover=events[next_detection].hover))
            next_detection += 1
        fb = flight.feedback
        fb.update(k, x[0:3], x[3:6], plant.rotation if fb.samples(k) else None, x[10:13])
        if detector is not None:
            column = detector.observe(k, fb.sampled_step, fb.rate)
            if column is not None:
                switch_on_detection(
                    settings.vehicle, flight, column, t, hovers, settings.requirements
                )
        flight.advance(t)
        u = flight.command()
        if detector is not None:
            detector.command(k, u)
        recorder.record(k, x, u, flight, plant)
        z_before, v_before = x[2], x[3:6].copy()
        plant.step(u, flight.controller.tilt_command)
        if x[2] <= 0.0 and math.isfinite(x[2]):
            recorder.touch_down(t, dt, z_before, v_before, x[2], x[3:6])
            return k + 1
        e = x[0:3] - p_r
        if not float(e @ e) <= diverge_sq:  # also catches NaN
            return k + 1
    return settings.steps


# --- the run -------------------------------------------------------------------------------------
def checked_settings(
    vehicle: Vehicle,
    failures,
    *,
    duration,
    controller: str,
    nonideal,
    rate_hz,
    seed,
    reference_position,
    recovery,
    stuck=(),
    start_position=None,
    disturbances=None,
    partial=None,
    detector=None,
    recovery_hover="auto",
    plant="hoverkit",
) -> tuple[RunSettings, RecoveryOptions]:
    """The arguments of :func:`simulate` checked (:class:`OptionError`, :class:`RotorIdError`
    naming the argument and the fix), defaults filled in."""
    if not isinstance(vehicle, Vehicle):
        raise OptionError(f"vehicle {vehicle!r} is not a Vehicle; load one with load_vehicle")
    if vehicle.failed:
        raise OptionError(
            f"{vehicle.name} already has failed rotors {sorted(vehicle.failed)}; give the healthy "
            "vehicle and schedule the failures"
        )
    in_range("duration", duration, 0.0, MAX_DURATION_S, unit="s", low_open=True, hint="e.g. 20")
    rate_hz = check_rate(rate_hz)
    check_steps(float(duration), rate_hz)
    count("seed", seed, low=0, high=MAX_SEED)
    nonideal = NonIdealities() if nonideal is None else nonideal
    if not isinstance(nonideal, NonIdealities):
        raise OptionError(f"nonideal {nonideal!r} is not a NonIdealities")
    recovery = RecoveryOptions() if recovery is None else recovery
    if not isinstance(recovery, RecoveryOptions):
        raise OptionError(f"recovery {recovery!r} is not a RecoveryOptions")
    p_r = np.array(tuple(reference_position), dtype=float)
    if p_r.shape != (3,) or not np.all(np.isfinite(p_r)) or not p_r[2] > 0:
        raise OptionError(
            f"reference_position {reference_position!r} must be 3 finite numbers with z > 0 m "
            f"(above the ground z = 0; default height {DEFAULT_ALTITUDE_M:g} m)"
        )
    start = p_r.copy() if start_position is None else np.array(tuple(start_position), float)
    if start.shape != (3,) or not np.all(np.isfinite(start)) or not start[2] > 0:
        raise OptionError(
            f"start_position {start_position!r} must be 3 finite numbers with z > 0 m (above "
            "the ground z = 0)"
        )
    disturbances = Disturbances() if disturbances is None else disturbances
    if not isinstance(disturbances, Disturbances):
        raise OptionError(f"disturbances {disturbances!r} is not a Disturbances")
    schedule = tuple(_failure_schedule(vehicle, failures, float(duration)))
    remaining = _partial_losses(partial, schedule)
    if plant not in PLANTS:
        raise OptionError(f"plant {plant!r} is unknown; one of {', '.join(PLANTS)}")
    if plant != "hoverkit" and not disturbances.mismatch.is_zero:
        raise OptionError(
            f"plant {plant!r}: model mismatch is applied to hoverkit's plant only; drop it or "
            "fly plant 'hoverkit'"
        )
    if plant == "rotorpy" and vehicle.rotor_drag is None:
        from .rotorpy_plant import controller_model

        vehicle = controller_model(vehicle)
    elif plant == "hoverkit" and vehicle.rotor_drag is not None:
        raise OptionError(
            f"{vehicle.name} has a rotor_drag, which hoverkit's plant does not simulate; drop it "
            "or fly plant 'rotorpy'"
        )
    if recovery_hover not in RECOVERY_CHOICES:
        raise OptionError(
            f"recovery_hover {recovery_hover!r} is unknown; one of {', '.join(RECOVERY_CHOICES)}"
        )
    if detector is not None:
        if not isinstance(detector, DetectorOptions):
            raise OptionError(f"detector {detector!r} is not a DetectorOptions (or None)")
        if vehicle.tiltable:
            raise OptionError(
                f"detector: the residual detector watches fixed rotors; {vehicle.name} has "
                "tiltable units, fly it with the fixed detection delay (detector=None)"
            )
    settings = RunSettings(
        start_position=start,
        vehicle=vehicle,
        controller="tilt_allocation" if vehicle.tiltable else controller,
        failures=schedule,
        partial=remaining,
        disturbances=disturbances,
        detector=detector,
        recovery_hover=recovery_hover,
        plant=plant,
        stuck=tuple(_stuck_schedule(vehicle, stuck, float(duration))),
        duration_s=float(duration),
        rate_hz=rate_hz,
        seed=int(seed),
        nonideal=nonideal,
        reference_position=p_r,
        position_tolerance_m=recovery.position_tolerance_m,
        attitude_tolerance_deg=recovery.attitude_tolerance_deg,
        divergence_m=recovery.divergence_m,
    )
    return settings, recovery


def _set_up(
    settings: RunSettings,
    recovery: RecoveryOptions,
    nominal: HoverPoint,
    gains: ControllerGains | None,
) -> tuple[Plant, Flight]:
    """The vehicle at rest in its nominal hover at ``p_r``, its exact state fed back, and the
    controller in phase I."""
    vehicle, dt = settings.vehicle, settings.dt
    rng = np.random.default_rng(settings.seed)  # the sensor and thrust noise draw from it
    u_hover = np.array([nominal.u[rid] for rid in vehicle.ids])
    air = settings.disturbances
    plant_class, extra = Plant, {}
    if settings.plant != "hoverkit":
        from .rotorpy_plant import RotorPyPlant

        plant_class, extra = RotorPyPlant, {"aero": settings.plant == "rotorpy"}
    plant = plant_class(
        vehicle,
        dt=dt,
        nonideal=settings.nonideal,
        rng=rng,
        position=settings.start_position,
        thrust=u_hover,
        errors=settings.plant_errors,
        air=air.air_velocity(settings.steps, dt, settings.reference_position[2], settings.seed)
        if air.windy or settings.drag_area_m2 > 0
        else None,
        drag_area_m2=settings.drag_area_m2,
        **extra,
    )
    feedback = Feedback(settings.nonideal, dt=dt, rng=rng)
    feedback.reset(plant.position, plant.velocity, plant.rotation, plant.rate)
    if vehicle.tiltable:
        plant.set_tilt([nominal.angles.get(rid, (0.0, 0.0)) for rid in vehicle.ids])
        static = TiltController(vehicle, nominal, gains=gains)
    else:
        static = HoverController(vehicle, nominal, gains=gains, mapper=settings.controller)
    controller = RecoveryController(static)
    flight = Flight(
        target=settings.reference_position,
        recovery=recovery,
        controller=controller,
        feedback=feedback,
    )
    flight.recovery_choice = settings.recovery_hover
    if settings.detector is not None:
        detector = ResidualDetector(
            vehicle,
            settings.detector,
            dt=dt,
            steps=settings.steps,
            motor_time_constant_s=settings.nonideal.motor_time_constant_s,
            sample_period_s=feedback.period_steps * dt,
            rate_noise_rad_s=settings.nonideal.rate_noise_rad_s,
            thrust_noise_n=settings.nonideal.thrust_noise_n,
        )
        detector.start(u_hover)
        detector.set_hover(u_hover)
        detector.nominal_threshold_rad_s2 = detector.threshold_rad_s2
        flight.detector = detector
    flight.enter(NominalFlight(start_s=0.0, hover=nominal))
    return plant, flight


def simulate(
    vehicle: Vehicle,
    failures: Mapping[int, float] | Iterable[tuple[int, float]],
    *,
    duration: float = 20.0,
    controller: str = "mapper",
    nonideal: NonIdealities | None = None,
    rate_hz: float = 500.0,
    seed: int = 0,
    reference_position: Iterable[float] = (0.0, 0.0, DEFAULT_ALTITUDE_M),
    recovery: RecoveryOptions | None = None,
    gains: ControllerGains | None = None,
    stuck: Mapping[int, float] | Iterable[tuple[int, float]] = (),
    start_position: Iterable[float] | None = None,
    disturbances: Disturbances | None = None,
    partial: Mapping[int, float] | None = None,
    detector: DetectorOptions | None = None,
    recovery_hover: str = "auto",
    requirements: FlightRequirements | None = None,
    plant: str = "hoverkit",
) -> SimulationResult:
    """Fly the failure scenario of Sec. VI and measure the recovery.

    Set-up (the vehicle hovering at ``p_r``, the hover of every failure set computed before
    flight), the phases (:class:`NominalFlight`, :class:`SettleAttitude`, :class:`HoldPosition`,
    :class:`ReturnToReference`) flown step by step (:func:`fly`), then the report
    (:func:`~hoverkit.sim.result.build_result`).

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
        ``p_r`` [m], above the ground ``z = 0`` (default 10 m up): the run ends at ground
        contact, its time and impact speed reported.
    recovery : RecoveryOptions, optional
        Scenario thresholds.
    gains : ControllerGains, optional
        Controller gains.
    stuck : {id: time_s} or (id, time_s) pairs
        Tiltable units whose servo sticks, and when [s] (it keeps its angles).
    start_position : 3 floats, optional
        Where the vehicle starts, at rest in its hover [m] (default ``p_r``; elsewhere: a
        position step, as in Mueller & D'Andrea Fig. 7).
    disturbances : Disturbances, optional
        Wind, Dryden turbulence, gusts, body drag and model mismatch
        (:mod:`hoverkit.sim.disturbance`; default: calm air, the plant is the model).
    partial : {id: fraction}, optional
        Failures that are partial losses: the rotor keeps this fraction in [0, 1) of its largest
        thrust (default: every failure a total loss).  The controller, once it switches, flies
        the failure set without the rotor either way.
    detector : DetectorOptions, optional
        Detect each failure with the residual detector of :mod:`hoverkit.sim.detector` (on the
        measured angular acceleration; the switch comes when it fires, for the rotor it names)
        instead of switching ``recovery.detection_delay_s`` after it (default ``None``: the fixed
        delay, the paper's scenario).  Fixed rotors only.
    recovery_hover : str
        Which hover a failure set flies (:func:`~hoverkit.sim.spinning.recovery_hover_point`):
        ``"auto"`` (default) the static hover when the static analysis finds one, else the
        spinning hover when there is one; ``"static"`` never spinning; ``"spinning"`` the
        spinning hover whenever there is one.
    plant : str
        ``"hoverkit"`` (default) the plant of :mod:`hoverkit.sim.plant`; ``"rotorpy"`` RotorPy's
        ``Multirotor`` with its aerodynamics, ``"rotorpy-no-aero"`` without
        (:mod:`hoverkit.sim.rotorpy_plant`, extra ``rotorpy``; rotors along body z only).
    requirements : FlightRequirements, optional
        Flight requirements: every failure set (and the nominal vehicle) flies the static
        hover that best meets them (:mod:`hoverkit.feasibility.authority.best_hover`), the
        largest-bound-margin one when the two coincide (default ``None``: that one always).

    A vehicle with tiltable units flies the level hover through ``A'``
    (:class:`~hoverkit.sim.tilting_control.TiltController`; ``controller`` does not apply and
    the result says ``"tilt_allocation"``); a
    fixed-rotor failure set without a static hover flies the spinning hover when it has one
    (:func:`~hoverkit.sim.spinning.recovery_hover_point`).

    Returns
    -------
    SimulationResult
    """
    t_start = time.perf_counter()
    settings, recovery = checked_settings(
        vehicle,
        failures,
        duration=duration,
        controller=controller,
        nonideal=nonideal,
        rate_hz=rate_hz,
        seed=seed,
        reference_position=reference_position,
        recovery=recovery,
        stuck=stuck,
        start_position=start_position,
        disturbances=disturbances,
        partial=partial,
        detector=detector,
        recovery_hover=recovery_hover,
        plant=plant,
    )
    from hoverkit.feasibility.audit import check_requirements

    requirements = check_requirements(requirements)
    settings = replace(settings, requirements=requirements)
    vehicle = settings.vehicle  # the controller's model (with RotorPy's rotor drag, if flown)
    nominal = recovery_hover_point(vehicle, requirements=requirements)
    events = failure_events(
        vehicle,
        settings.failures,
        settings.dt,
        recovery.detection_delay_s,
        stuck=settings.stuck,
        nominal=nominal,
        requirements=requirements,
        choice=settings.recovery_hover,
    )
    plant, flight = _set_up(settings, recovery, nominal, gains)
    recorder = FlightRecorder(settings.steps, vehicle.n, tiltable=vehicle.tiltable)
    loop_start = time.perf_counter()
    flown = fly(settings, flight, plant, events, recorder)
    loop_time = time.perf_counter() - loop_start
    return build_result(
        settings=settings,
        log=recorder.log(flown, flight, events, nominal),
        wall_time_s=time.perf_counter() - t_start,
        loop_wall_time_s=loop_time,
    )


__all__ = [
    "DEFAULT_ALTITUDE_M",
    "PHASES",
    "RecoveryOptions",
    "minimum_jerk",
    "simulate",
]
