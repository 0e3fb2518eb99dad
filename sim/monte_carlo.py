"""Monte Carlo over seeds, disturbances and model errors: how likely a failure is recovered.

One failure set is flown ``runs`` times (:func:`monte_carlo`).  Run ``i`` has seed
``seed + i`` (the sensor and thrust noise, the turbulence and the mismatch each draw from their
own stream of it, :mod:`hoverkit.sim.disturbance`) and draws, from stream ``[seed + i, 3]``:

* the **failure time**: the stated time plus a delay uniform in ``[0, T)``, ``T`` the feedback's
  sampling period (10 ms in Sec. VI), so that the failure falls anywhere between two samples;
* the **wind direction**: azimuth uniform in ``[0, 360)`` deg at the stated speed (horizontal).

The turbulence intensity, the gusts and the mismatch half-widths are those stated
(:class:`MonteCarloOptions`); each run's plant errors are drawn within them.  The controller
learns of the failure from the residual detector (:mod:`hoverkit.sim.detector`) unless
``detector=False`` (then the stated fixed delay).

Per failure set (:class:`MonteCarloSummary`): the recovery probability ``k / n`` with its 95 %
Wilson score interval (:func:`wilson_interval`), and the median and 95th percentile of the
detection delay, the peak position error and the peak tilt; false alarms and missed failures
are counted.

With ``critical_delay`` each run also has its **critical detection delay**: with that run's
seed, failure time, wind and mismatch, the longest fixed delay from the (first) failure to the
controller's switch that still recovers, by bisection to one control step up to
:data:`~hoverkit.sim.vocabulary.CLOSED_LOOP_MAX_DELAY_S` (:mod:`hoverkit.sim.critical_delay`;
some 5-8 more runs each, the lost ones stopped early).  Its median and 95th percentile are over
the runs where some delay recovers, a run recovered up to the largest delay counting at that
delay (a lower bound); the runs where even immediate detection is lost are counted apart.  Set
against the detector's delay it tells how much room the detector leaves.

The runs spread over a process pool (``jobs``); with ``out`` each finished run
is appended to a JSON-lines file, and a second call with the same options reads it back and
flies only the runs missing (resumable).
"""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from hoverkit.arguments import count, in_range
from hoverkit.errors import OptionError
from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.vehicle import Vehicle
from hoverkit.results import Result

from .critical_delay import critical_delay_steps, unrecoverable_m
from .detector import DetectorOptions
from .disturbance import Disturbances, ModelMismatch
from .plant import NonIdealities
from .result import SimulationResult
from .scenario import RecoveryOptions, checked_settings, simulate
from .vocabulary import CLOSED_LOOP_MAX_DELAY_S, DEFAULT_ALTITUDE_M, TURBULENCE_W20_M_S

#: The normal quantile of a two-sided 95 % interval.
Z_95 = 1.959963984540054
#: The error series kept per run for fan plots: one sample per this many seconds.
FAN_PERIOD_S = 0.1
#: Most runs per failure set.
MAX_RUNS = 100_000


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927; Brown, Cai & DasGupta
    2001, eq. 4): ``(p + z^2/2n -+ z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)`` with
    ``p = k / n``; ``(0, 1)`` for ``n = 0``.  At ``k = 0`` the lower end is exactly 0 and at
    ``k = n`` the upper end exactly 1 (the formula's value there, which round-off would leave
    at 1e-17 from it)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    scale = 1 + z * z / n
    lower = 0.0 if k == 0 else max(0.0, (centre - half) / scale)
    upper = 1.0 if k == n else min(1.0, (centre + half) / scale)
    return (lower, upper)


@dataclass(frozen=True, kw_only=True)
class MonteCarloOptions(Result):
    """The distributions and the run (module docstring; its JSON: every field).

    Parameters
    ----------
    runs : int
        Runs per failure set, 1..100000.
    seed : int
        Seed of run 0 (run ``i``: ``seed + i``).
    wind_m_s : float
        Mean wind speed [m/s], direction drawn per run (default 0: calm).
    turbulence : str
        Dryden intensity (``"none"`` by default).
    mismatch : ModelMismatch
        Half-widths of the model errors (default none).
    detector : bool
        The residual detector (default) or the fixed ``detection_delay_s``.
    detection_delay_s : float
        The fixed delay when ``detector`` is off [s].
    duration_s, rate_hz : float
        Each run's simulated time [s] and control rate [Hz].
    controller : str
        ``"mapper"`` or ``"allocator"``.
    ideal : bool
        Without the non-idealities of Sec. VI (default: with them).
    requirements : FlightRequirements, optional
        Fly the static hover that best meets these flight requirements
        (:func:`~hoverkit.sim.scenario.simulate`; default ``None``: the largest-bound-margin
        hover).
    recovery_hover : str
        The recovery hover's choice (:func:`~hoverkit.sim.spinning.recovery_hover_point`).
    critical_delay : bool
        Also bisect each run's critical detection delay (module docstring; default off: it
        costs some 5-8 more runs each).
    """

    runs: int = 100
    seed: int = 0
    wind_m_s: float = 0.0
    turbulence: str = "none"
    mismatch: ModelMismatch = field(default_factory=ModelMismatch)
    detector: bool = True
    detection_delay_s: float = RecoveryOptions().detection_delay_s
    duration_s: float = 20.0
    rate_hz: float = 500.0
    controller: str = "mapper"
    ideal: bool = False
    requirements: FlightRequirements | None = None
    recovery_hover: str = "auto"
    critical_delay: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.requirements is not None and not isinstance(self.requirements, FlightRequirements):
            raise OptionError(f"requirements {self.requirements!r} is not a FlightRequirements")
        count("runs", self.runs, low=1, high=MAX_RUNS, fix="e.g. 50")
        w = in_range("wind_m_s", self.wind_m_s, 0.0, 50.0, unit="m/s", hint="a speed, e.g. 5")
        object.__setattr__(self, "wind_m_s", float(w))
        if self.turbulence not in TURBULENCE_W20_M_S:
            raise OptionError(
                f"turbulence {self.turbulence!r} is unknown; one of {', '.join(TURBULENCE_W20_M_S)}"
            )
        if not isinstance(self.mismatch, ModelMismatch):
            raise OptionError(f"mismatch {self.mismatch!r} is not a ModelMismatch")
        if not isinstance(self.critical_delay, bool):
            raise OptionError(f"critical_delay {self.critical_delay!r} must be True or False")

    @property
    def nonideal(self) -> NonIdealities:
        return NonIdealities.ideal() if self.ideal else NonIdealities()

    def to_dict(self) -> dict[str, Any]:
        """Every field; the requirements as their own JSON object (``null``: none)."""
        record = super().to_dict()
        r = self.requirements
        record["requirements"] = None if r is None else r.to_dict()
        return record


@dataclass(frozen=True, kw_only=True)
class RunRecord(Result):
    """One run of a Monte Carlo (its JSON: every field).

    ``index`` and ``seed``; ``failures`` the drawn ``(id, time_s)``; ``wind_azimuth_deg``;
    ``status``; ``detection_delay_s`` of the first failure (``None``: missed or fixed delay not
    reached); ``false_alarms``; ``max_position_error_m``, ``max_tilt_deg`` and
    ``ground_contact_s`` (``None`` without contact); ``error_m`` ``|p - p_r|`` every
    :data:`FAN_PERIOD_S` [m] from the start (for fan plots); with ``critical_delay``
    ``critical_detection_delay_s`` (``None``: lost even at 0) and ``first_lost_delay_s``
    (``None``: recovered up to the largest delay tried) [s], else both ``None``."""

    index: int
    seed: int
    failures: tuple[tuple[int, float], ...]
    wind_azimuth_deg: float
    status: str
    detection_delay_s: float | None
    false_alarms: int
    max_position_error_m: float
    max_tilt_deg: float
    ground_contact_s: float | None
    error_m: tuple[float, ...]
    critical_detection_delay_s: float | None = None
    first_lost_delay_s: float | None = None

    @property
    def recovered(self) -> bool:
        return self.status == "recovered"


def _percentiles(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"median": None, "p95": None, "count": 0}
    a = np.asarray(values, dtype=float)
    return {
        "median": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "count": len(values),
    }


def _critical_spread(records) -> dict[str, Any]:
    """The critical delays' median and 95th percentile (:class:`MonteCarloSummary`)."""
    found = [
        r.critical_detection_delay_s for r in records if r.critical_detection_delay_s is not None
    ]
    spread: dict[str, Any] = _percentiles(found)
    spread["lost_at_zero"] = sum(r.critical_detection_delay_s is None for r in records)
    spread["at_most"] = sum(
        r.critical_detection_delay_s is not None and r.first_lost_delay_s is None for r in records
    )
    return spread


@dataclass(frozen=True, kw_only=True)
class MonteCarloSummary(Result):
    """The runs of one failure set (module docstring; its JSON: every field but ``records``).

    ``recovery_probability`` ``k / n`` and ``interval`` (95 % Wilson); ``detection_delay_s``,
    ``max_position_error_m``, ``max_tilt_deg``: ``{"median", "p95", "count"}``;
    ``false_alarms`` (runs with one), ``missed`` (runs whose first failure was never detected),
    ``ground_contacts``; ``critical_detection_delay_s`` (with ``options.critical_delay``, else
    ``None``): ``{"median", "p95", "count", "lost_at_zero", "at_most"}`` [s], the runs lost
    even with immediate detection and those recovered up to the largest delay tried, counted
    at it."""

    _dict_fields: ClassVar[tuple[str, ...]] = (
        "failed",
        "runs",
        "recovered",
        "recovery_probability",
        "interval",
        "detection_delay_s",
        "max_position_error_m",
        "max_tilt_deg",
        "false_alarms",
        "missed",
        "ground_contacts",
        "critical_detection_delay_s",
        "options",
        "wall_time_s",
    )

    failed: tuple[int, ...]
    runs: int
    recovered: int
    recovery_probability: float
    interval: tuple[float, float]
    detection_delay_s: dict[str, float | None]
    max_position_error_m: dict[str, float | None]
    max_tilt_deg: dict[str, float | None]
    false_alarms: int
    missed: int
    ground_contacts: int
    options: MonteCarloOptions
    wall_time_s: float
    critical_detection_delay_s: dict[str, Any] | None = None
    records: tuple[RunRecord, ...] = field(repr=False, default=())

    @classmethod
    def of(cls, failed, records, options, wall_time_s) -> MonteCarloSummary:
        """The summary of ``records``."""
        n = len(records)
        k = sum(r.recovered for r in records)
        return cls(
            failed=tuple(failed),
            runs=n,
            recovered=k,
            recovery_probability=k / n if n else float("nan"),
            interval=wilson_interval(k, n),
            detection_delay_s=_percentiles(
                [r.detection_delay_s for r in records if r.detection_delay_s is not None]
            ),
            max_position_error_m=_percentiles([r.max_position_error_m for r in records]),
            max_tilt_deg=_percentiles([r.max_tilt_deg for r in records]),
            false_alarms=sum(r.false_alarms > 0 for r in records),
            missed=sum(r.detection_delay_s is None for r in records) if options.detector else 0,
            ground_contacts=sum(r.ground_contact_s is not None for r in records),
            options=options,
            wall_time_s=float(wall_time_s),
            critical_detection_delay_s=_critical_spread(records)
            if options.critical_delay
            else None,
            records=tuple(sorted(records, key=lambda r: r.index)),
        )

    def text(self) -> str:
        """``"48/50 recovered: 0.96 (95 % CI 0.865-0.989)"``."""
        lo, hi = self.interval
        return (
            f"{self.recovered}/{self.runs} recovered: {self.recovery_probability:.3g} "
            f"(95 % CI {lo:.3g}-{hi:.3g})"
        )


def draw_run(
    vehicle: Vehicle, failures, options: MonteCarloOptions, index: int, sample_period_s: float
):
    """Run ``index``'s seed, failure times, wind azimuth and disturbances (module docstring)."""
    seed = options.seed + index
    rng = np.random.default_rng([seed, 3])
    jitter = float(rng.uniform(0.0, sample_period_s))
    azimuth = float(rng.uniform(0.0, 360.0))
    a = math.radians(azimuth)
    drawn = tuple((int(rid), float(t) + jitter) for rid, t in failures)
    air = Disturbances(
        wind_m_s=(options.wind_m_s * math.cos(a), options.wind_m_s * math.sin(a), 0.0),
        turbulence=options.turbulence,
        mismatch=options.mismatch,
    )
    return seed, drawn, azimuth, air


def fly_run(vehicle: Vehicle, failures, options: MonteCarloOptions, index: int) -> RunRecord:
    """Fly run ``index`` (:func:`draw_run`) and keep what the summary needs."""
    nonideal = options.nonideal
    rate = nonideal.feedback_rate_hz
    sample_period = 1.0 / (options.rate_hz if rate is None else rate)
    seed, drawn, azimuth, air = draw_run(vehicle, failures, options, index, sample_period)
    result = _fly_drawn(
        vehicle,
        drawn,
        options,
        seed,
        air,
        nonideal,
        recovery=RecoveryOptions(detection_delay_s=options.detection_delay_s),
        detector=DetectorOptions() if options.detector else None,
    )
    delay = None
    false_alarms = 0
    if result.detector is not None:
        found = result.detector["detections"]
        false_alarms = sum(d["delay_s"] is None for d in found)
        first = drawn[0][0] if drawn else None
        delay = next((d["delay_s"] for d in found if d["rotor"] == first), None)
    elif result.detections and drawn:
        delay = result.detections[0] - drawn[0][1]
    critical = first_lost = None
    if options.critical_delay and drawn:
        critical, first_lost = run_critical_delay(vehicle, drawn, options, seed, air, nonideal)
    s = result.series
    every = max(1, int(round(FAN_PERIOD_S * result.rate_hz)))
    error = np.linalg.norm(s.position[::every] - np.asarray(result.reference_position), axis=1)
    return RunRecord(
        index=index,
        seed=seed,
        failures=drawn,
        wind_azimuth_deg=azimuth,
        status=result.status,
        detection_delay_s=delay,
        false_alarms=false_alarms,
        max_position_error_m=result.max_position_error_m,
        max_tilt_deg=result.max_tilt_deg,
        ground_contact_s=result.ground_contact_s,
        error_m=tuple(float(e) for e in error),
        critical_detection_delay_s=critical,
        first_lost_delay_s=first_lost,
    )


def _fly_drawn(
    vehicle: Vehicle,
    drawn,
    options: MonteCarloOptions,
    seed: int,
    air,
    nonideal,
    *,
    recovery: RecoveryOptions,
    detector: DetectorOptions | None,
) -> SimulationResult:
    """One flight of a drawn run (its failures ``drawn``, ``seed``, air and non-idealities) with
    the Monte Carlo's duration, controller, rate, requirements and recovery hover; the
    recovery (detection delay, divergence) and the detector are the caller's."""
    return simulate(
        vehicle,
        list(drawn),
        duration=options.duration_s,
        controller=options.controller,
        nonideal=nonideal,
        rate_hz=options.rate_hz,
        seed=seed,
        recovery=recovery,
        disturbances=air,
        detector=detector,
        requirements=options.requirements,
        recovery_hover=options.recovery_hover,
    )


def run_critical_delay(
    vehicle: Vehicle, drawn, options: MonteCarloOptions, seed: int, air, nonideal
) -> tuple[float | None, float | None]:
    """The critical detection delay of one drawn run and the first lost delay [s] (module
    docstring): fixed delays of whole control steps, the detector off, probes stopped once
    farther than :func:`~hoverkit.sim.critical_delay.unrecoverable_m` from ``p_r``."""
    dt = 1.0 / options.rate_hz
    stated = int(round(options.detection_delay_s / dt))
    most = max(stated, int(round(CLOSED_LOOP_MAX_DELAY_S / dt)))
    far = unrecoverable_m(options.duration_s - drawn[0][1])

    def recovers(k: int) -> bool:
        recovery = RecoveryOptions(detection_delay_s=k * dt, divergence_m=far)
        return _fly_drawn(
            vehicle, drawn, options, seed, air, nonideal, recovery=recovery, detector=None
        ).recovered

    last, first, _ = critical_delay_steps(recovers, stated, most)
    return (None if last is None else last * dt), (None if first is None else first * dt)


def _job(args) -> RunRecord:
    vehicle, failures, options, index = args
    return fly_run(vehicle, failures, options, index)


def _record_from_json(d: dict) -> RunRecord:
    return RunRecord(
        index=int(d["index"]),
        seed=int(d["seed"]),
        failures=tuple((int(a), float(b)) for a, b in d["failures"]),
        wind_azimuth_deg=float(d["wind_azimuth_deg"]),
        status=str(d["status"]),
        detection_delay_s=None if d["detection_delay_s"] is None else float(d["detection_delay_s"]),
        false_alarms=int(d["false_alarms"]),
        max_position_error_m=float(d["max_position_error_m"]),
        max_tilt_deg=float(d["max_tilt_deg"]),
        ground_contact_s=None if d["ground_contact_s"] is None else float(d["ground_contact_s"]),
        error_m=tuple(float(x) for x in d["error_m"]),
        critical_detection_delay_s=_seconds(d.get("critical_detection_delay_s")),
        first_lost_delay_s=_seconds(d.get("first_lost_delay_s")),
    )


def _seconds(value) -> float | None:
    return None if value is None else float(value)


def _key(vehicle: Vehicle, failures, options: MonteCarloOptions) -> dict[str, Any]:
    opts = options.to_dict()
    opts.pop("runs")  # more runs of the same experiment extend it
    if not opts["critical_delay"]:
        opts.pop("critical_delay")  # the key of a file written before the option
    return {
        "vehicle": vehicle.name,
        "failures": [[int(r), float(t)] for r, t in failures],
        "options": opts,
    }


def _read_done(path: Path, key: dict[str, Any]) -> dict[int, RunRecord]:
    """The runs of ``path`` made with ``key`` (other experiments' lines are kept, not read)."""
    done: dict[int, RunRecord] = {}
    if not path.exists():
        return done
    number = 0
    try:
        with path.open(encoding="utf-8") as fh:
            for line in fh:
                number += 1
                if not line.strip():
                    continue
                d = json.loads(line)
                if d.get("key") == key:
                    record = _record_from_json(d["run"])
                    done[record.index] = record
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise OptionError(
            f"{path}: line {number} is not a Monte Carlo run ({type(exc).__name__}); give a "
            "new --out file or remove it"
        ) from None
    return done


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def monte_carlo(
    vehicle: Vehicle,
    failures,
    *,
    options: MonteCarloOptions | None = None,
    jobs: int | None = 1,
    out: str | os.PathLike | None = None,
) -> MonteCarloSummary:
    """Fly the failure schedule ``failures`` (``(id, time_s)`` pairs) ``options.runs`` times
    (module docstring) and summarise.  ``jobs`` worker processes (``None``: one per core);
    ``out``: a JSON-lines file the runs are appended to and resumed from."""
    start = time.perf_counter()
    options = MonteCarloOptions() if options is None else options
    if not isinstance(options, MonteCarloOptions):
        raise OptionError(f"options {options!r} is not a MonteCarloOptions")
    failures = tuple((int(r), float(t)) for r, t in failures)
    failed = tuple(sorted(r for r, _ in failures))
    checked_settings(  # bad input fails here, once, not in every worker
        vehicle,
        list(failures),
        duration=options.duration_s,
        controller=options.controller,
        nonideal=options.nonideal,
        rate_hz=options.rate_hz,
        seed=options.seed,
        reference_position=(0.0, 0.0, DEFAULT_ALTITUDE_M),
        recovery=RecoveryOptions(detection_delay_s=options.detection_delay_s),
        detector=DetectorOptions() if options.detector else None,
        recovery_hover=options.recovery_hover,
    )
    key = _key(vehicle, failures, options)
    path = None if out is None else Path(out)
    done = {} if path is None else _read_done(path, key)
    todo = [i for i in range(options.runs) if i not in done]
    records = [done[i] for i in range(options.runs) if i in done]
    work = [(vehicle, failures, options, i) for i in todo]
    if jobs is None:
        jobs = available_cores()
    sink = None if path is None else path.open("a", encoding="utf-8")
    try:

        def keep(record: RunRecord) -> None:
            records.append(record)
            if sink is not None:
                sink.write(json.dumps({"key": key, "run": record.to_dict()}) + "\n")
                sink.flush()

        if (jobs is not None and jobs <= 1) or len(work) <= 1:
            for w in work:
                keep(_job(w))
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                for record in pool.map(
                    _job, work, chunksize=max(1, len(work) // (8 * (jobs or 2)))
                ):
                    keep(record)
    finally:
        if sink is not None:
            sink.close()
    return MonteCarloSummary.of(failed, records, options, time.perf_counter() - start)


__all__ = [
    "MonteCarloOptions",
    "MonteCarloSummary",
    "RunRecord",
    "Z_95",
    "monte_carlo",
    "wilson_interval",
]
