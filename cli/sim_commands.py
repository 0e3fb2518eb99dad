"""``hoverkit simulate VEHICLE --failed ID@T``: closed-loop failure recovery (Michieletto et al.
Sec. VI), with a verdict, the numbers behind it and, on request, a Fig. 5-like plot."""

from __future__ import annotations

import argparse
import csv
import io
import math
from pathlib import Path

import numpy as np

from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.errors import OptionError, RotorIdError
from hoverkit.feasibility.audit import failed_label
from hoverkit.number_format import fmt
from hoverkit.sim.closed_loop_audit import (
    STATIC_NOT_RECOVERED,
    ClosedLoopAudit,
    ClosedLoopOptions,
    closed_loop_audit,
)
from hoverkit.sim.detector import DetectorOptions
from hoverkit.sim.result import SimulationResult
from hoverkit.sim.scenario import (
    RecoveryOptions,
    check_rate,
    check_steps,
    simulate,
)
from hoverkit.sim.series import encode_series, series_format, series_table
from hoverkit.sim.vocabulary import MAX_DURATION_S, MAX_SEED

from .disturbance_options import (
    disturbances_from_args,
    nonideal_from_args,
    parse_mismatch,
    split_partial,
)
from .options import jobs_from_args, vehicle_from_args
from .render import (
    check_output_path,
    check_plot_path,
    markdown_table,
    plot_format,
    print_json,
    printable,
    quiet_command,
    report_written,
    table,
    write_atomically,
)
from .requirement_options import given_requirements
from .sim_parser import closed_loop_option_given


def parse_failures(items: list[str], option: str = "--fail") -> list[tuple[int, float]]:
    """``["3@5", "6@8.5"]`` -> ``[(3, 5.0), (6, 8.5)]``; bad items name ``option`` and the fix."""
    out = []
    for item in items:
        rid_text, at, t_text = item.partition("@")
        if not at:
            raise OptionError(
                f"{option} {item!r} is not ID@T; give the rotor id and time, e.g. 3@5"
            )
        try:
            rid = int(rid_text)
        except ValueError:
            raise RotorIdError(
                f"{option} {item!r}: {rid_text!r} is not a rotor id; give e.g. 3@5"
            ) from None
        try:
            t = float(t_text)
        except ValueError:
            raise OptionError(
                f"{option} {item!r}: {t_text!r} is not a time in seconds; give e.g. 3@5"
            ) from None
        if not math.isfinite(t) or t < 0:
            raise OptionError(f"{option} {item!r}: the time must be a finite number of s >= 0")
        out.append((rid, t))
    return out


#: ``--detection-delay`` cap [s]
MAX_DETECTION_DELAY_S = 10.0
#: ``--altitude`` cap [m]
MAX_ALTITUDE_M = 1e4


def check_run_options(args: argparse.Namespace) -> list[tuple[int, float]]:
    """Range checks of ``--duration``, ``--rate`` (and their steps), ``--seed``,
    ``--detection-delay`` and the failure times (``--failed ID@T,...``, ``--fail ID@T`` and
    ``--stuck ID@T,...``); returns the failures (``--stuck`` ones in ``args.stuck_at``)."""
    failed_items, args.partial = split_partial(
        [item.strip() for item in args.failed_at.split(",") if item.strip()], "--failed"
    )
    given = [("--failed", item) for item in failed_items]
    given += [("--fail", item) for item in args.fail]
    stuck = [
        ("--stuck", item.strip()) for item in getattr(args, "stuck", "").split(",") if item.strip()
    ]
    failures = [(option, *parse_failures([item], option)[0]) for option, item in given + stuck]
    in_range(
        "--duration", args.duration, 0.0, MAX_DURATION_S, unit="s", low_open=True, hint="e.g. 20"
    )
    try:
        check_rate(args.rate)
    except OptionError as exc:
        raise OptionError(f"--rate: {exc}") from None
    check_steps(args.duration, args.rate, names=("--duration", "--rate"))
    in_range("--seed", args.seed, 0, MAX_SEED, hint="e.g. --seed 0")
    if hasattr(args, "altitude"):
        in_range(
            "--altitude",
            args.altitude,
            0.0,
            MAX_ALTITUDE_M,
            unit="m",
            low_open=True,
            hint="e.g. 10",
        )
    for option, rid, t in failures:
        if t >= args.duration:
            raise OptionError(
                f"{option} '{rid}@{t:g}': failure time {t!r} s of rotor {rid} must lie in "
                f"[0, {args.duration!r}) s (the run); give a time before the --duration"
            )
    args.stuck_at = [(rid, t) for option, rid, t in failures if option == "--stuck"]
    return [(rid, t) for option, rid, t in failures if option != "--stuck"]


@quiet_command("simulate")
def detection_from_args(args: argparse.Namespace, vehicle) -> tuple[RecoveryOptions, object]:
    """The scenario's options and the detector of ``--detector`` and ``--detection-delay``
    (checked): the residual detector by default, the fixed delay for tiltable units or when a
    delay is given."""
    kind = args.detector
    if kind is None:
        kind = "fixed" if args.detection_delay is not None or vehicle.tiltable else "residual"
    if kind == "residual" and args.detection_delay is not None:
        raise OptionError(
            "--detection-delay applies to --detector fixed; drop it, or give --detector fixed"
        )
    if kind == "residual" and vehicle.tiltable:
        raise OptionError(
            f"--detector residual: the detector watches fixed rotors and {vehicle.name} has "
            "tiltable units; give --detector fixed"
        )
    delay = (
        RecoveryOptions().detection_delay_s
        if args.detection_delay is None
        else args.detection_delay
    )
    try:
        recovery = RecoveryOptions(detection_delay_s=delay)
    except OptionError as exc:
        raise OptionError(f"--detection-delay: {exc}") from None
    in_range("--detection-delay", delay, 0.0, MAX_DETECTION_DELAY_S, unit="s", hint="e.g. 0.01")
    return recovery, (DetectorOptions() if kind == "residual" else None)


def run_simulate(args: argparse.Namespace) -> int:
    vehicle = vehicle_from_args(args, apply_failed=False)
    failures = check_run_options(args)
    if args.runs is not None:
        return run_monte_carlo(args, vehicle, failures)
    if args.critical_delay:
        raise OptionError(
            "--critical-delay applies with --runs N (for one seed: audit --closed-loop); add "
            "--runs 50"
        )
    if args.plot:  # before the run: a .png name, not a device or link, in an existing folder
        check_plot_path(args.plot, "--plot")
        folder = Path(args.plot).parent
        if not (folder if str(folder) else Path(".")).is_dir():
            raise OptionError(
                f"--plot {printable(args.plot)}: cannot write there: folder "
                f"{printable(folder)} does not exist; give a path in an existing, writable folder"
            )
    series_suffix = None
    if args.series:  # before the run: a .csv/.parquet name, not a device or link
        series_suffix = series_format(args.series, "--series")
        check_output_path(args.series, "--series")
    recovery, detector = detection_from_args(args, vehicle)
    requirements = given_requirements(args)
    result = simulate(
        vehicle,
        failures,
        duration=args.duration,
        controller=args.controller,
        nonideal=nonideal_from_args(args),
        rate_hz=args.rate,
        seed=args.seed,
        reference_position=(0.0, 0.0, args.altitude),
        recovery=recovery,
        stuck=args.stuck_at,
        disturbances=disturbances_from_args(args),
        partial=args.partial,
        detector=detector,
        requirements=requirements,
        recovery_hover=args.recovery,
        plant=args.plant,
    )
    plot_info = None
    if args.plot:
        from hoverkit.figures.canvas import figure_bytes
        from hoverkit.figures.recovery import recovery_figure

        check_plot_path(args.plot, "--plot")
        fig, drawn = recovery_figure(result)
        write_atomically(args.plot, figure_bytes(fig, plot_format(args.plot)), "--plot")
        plot_info = {"path": str(args.plot), "format": plot_format(args.plot), **drawn}
    series_info = None
    if series_suffix is not None:
        write_atomically(args.series, encode_series(result, series_suffix), "--series")
        series_info = {
            "path": str(args.series),
            "format": series_suffix[1:],
            "rows": len(result.series.t),
            "columns": list(series_table(result)),
        }
    if args.json:
        record = result.to_dict()
        record["plot"] = plot_info
        record["series"] = series_info
        print_json(record)
    else:
        print(report(result))
    written = [info["path"] for info in (plot_info, series_info) if info]
    report_written(*written)
    return EXIT_OK


def run_monte_carlo(args: argparse.Namespace, vehicle, failures) -> int:
    """``simulate --runs N``: the Monte Carlo of :mod:`hoverkit.sim.monte_carlo`."""
    from hoverkit.sim.monte_carlo import MAX_RUNS, MonteCarloOptions, monte_carlo

    in_range("--runs", args.runs, 1, MAX_RUNS, hint="e.g. --runs 50")
    for option, given in (
        ("--series", args.series),
        ("--gust", args.gust),
        ("--stuck", getattr(args, "stuck_at", ())),
        ("--failed ID@T:LEFT", args.partial),
        ("--drag-area", args.drag_area is not None),
        ("--motor-tau", args.motor_tau is not None),
        ("--motor-rate-limit", args.motor_rate_limit is not None),
        ("--plant", args.plant != "hoverkit"),
    ):
        if given:
            raise OptionError(f"{option} applies to a single run; drop it or drop --runs")
    jobs = jobs_from_args(args, "simulate")
    if args.out:
        check_output_path(args.out, "--out")
    recovery, detector = detection_from_args(args, vehicle)
    air = disturbances_from_args(args)
    options = MonteCarloOptions(
        runs=args.runs,
        seed=args.seed,
        wind_m_s=float(np.linalg.norm(air.wind_m_s)),
        turbulence=air.turbulence,
        mismatch=air.mismatch,
        detector=detector is not None,
        detection_delay_s=recovery.detection_delay_s,
        duration_s=args.duration,
        rate_hz=args.rate,
        controller=args.controller,
        ideal=args.ideal,
        requirements=given_requirements(args),
        recovery_hover=args.recovery,
        critical_delay=args.critical_delay,
    )
    if args.plot:  # before the runs: a .png name, not a device or link, in an existing folder
        check_plot_path(args.plot, "--plot")
        check_output_path(args.plot, "--plot")
    summary = monte_carlo(vehicle, failures, options=options, jobs=jobs, out=args.out)
    plot_info = None
    if args.plot:
        from hoverkit.figures.canvas import figure_bytes
        from hoverkit.figures.fan import fan_figure

        fig, drawn = fan_figure(summary, vehicle.name)
        write_atomically(args.plot, figure_bytes(fig, plot_format(args.plot)), "--plot")
        plot_info = {"path": str(args.plot), "format": plot_format(args.plot), **drawn}
    if args.json:
        record = summary.to_dict()
        record["plot"] = plot_info
        print_json(record)
    else:
        print(monte_carlo_text(vehicle.name, failures, summary))
    if plot_info:
        report_written(plot_info["path"])
    return EXIT_OK


def _spread(stats: dict, scale: float = 1.0, unit: str = "") -> str:
    if not stats.get("count"):
        return "-"
    return f"{fmt(scale * stats['median'], 3)} / {fmt(scale * stats['p95'], 3)}{unit}"


def _critical_rows(summary) -> list[tuple[str, str]]:
    """The critical delay's rows of ``simulate --runs --critical-delay``."""
    spread = summary.critical_detection_delay_s
    if spread is None:
        return []
    text = _spread(spread, 1000, " ms")
    if spread["at_most"]:
        text += f" ({spread['at_most']} runs recovered up to the largest delay tried)"
    return [
        ("critical detection delay, median / p95", text),
        ("runs lost even at 0 ms delay", str(spread["lost_at_zero"])),
    ]


def monte_carlo_text(name: str, failures, summary) -> str:
    """The readable report of ``simulate --runs``."""
    o = summary.options
    fails = ", ".join(f"rotor {rid} fails at {t:g} s" for rid, t in failures) or "no failure"
    air = [f"wind {o.wind_m_s:g} m/s, direction uniform"] if o.wind_m_s else []
    if o.turbulence != "none":
        air.append(f"{o.turbulence} Dryden turbulence")
    if not o.mismatch.is_zero:
        m = o.mismatch
        air.append(
            f"model mismatch within mass {fmt(m.mass, 3)}, inertia {fmt(m.inertia, 3)}, CoM "
            f"{fmt(m.com_offset_m, 3)} m, thrust {fmt(m.thrust, 3)}, drag {fmt(m.drag, 3)}"
        )
    detection = (
        "residual detector"
        if o.detector
        else f"fixed detection delay {1000 * o.detection_delay_s:g} ms"
    )
    rows = [
        ("recovered", summary.text()),
        ("detection delay, median / p95", _spread(summary.detection_delay_s, 1000, " ms")),
        *_critical_rows(summary),
        ("peak position error, median / p95", _spread(summary.max_position_error_m, 1, " m")),
        ("peak tilt, median / p95", _spread(summary.max_tilt_deg, 1, " deg")),
        ("runs with a false alarm", str(summary.false_alarms)),
        ("runs whose failure was missed", str(summary.missed)),
        ("runs that hit the ground", str(summary.ground_contacts)),
    ]
    return "\n".join(
        [
            f"{name}: {fails} (+ up to one feedback period); {summary.runs} runs, seeds "
            f"{o.seed}..{o.seed + summary.runs - 1}; "
            + ("ideal" if o.ideal else "non-idealities on")
            + f"; {detection}"
            + ("; " + ", ".join(air) if air else "; calm air, exact model"),
            "",
            table(["quantity", "value"], rows),
            "",
            f"{summary.runs} runs of {o.duration_s:g} s in {summary.wall_time_s:.1f} s wall",
        ]
    )


VERDICT = {
    "recovered": "RECOVERED",
    "not_recovered": "NOT RECOVERED",
    "diverged": "LOST (diverged)",
}


def disturbance_text(result: SimulationResult) -> str:
    """``"; wind 5 m/s, light turbulence, ..."`` for the run's disturbances (``""`` in calm air
    with an exact model)."""
    d = result.disturbances
    parts = []
    if any(d.wind_m_s):
        parts.append(f"wind {fmt(float(np.linalg.norm(d.wind_m_s)), 3)} m/s")
    if d.turbulence != "none":
        parts.append(f"{d.turbulence} Dryden turbulence")
    parts += [f"gust {fmt(g.speed_m_s, 3)} m/s at {g.start_s:g} s" for g in d.gusts]
    if not d.mismatch.is_zero:
        m = d.mismatch
        parts.append(
            f"model mismatch (mass {fmt(m.mass, 3)}, inertia {fmt(m.inertia, 3)}, CoM "
            f"{fmt(m.com_offset_m, 3)} m, thrust {fmt(m.thrust, 3)}, drag {fmt(m.drag, 3)})"
        )
    parts += [f"rotor {rid} keeps {fmt(f, 3)} of its thrust" for rid, f in result.partial.items()]
    return "; " + ", ".join(parts) if parts else ""


def _static_line(result: SimulationResult) -> str:
    h = result.hover
    stuck = getattr(h, "stuck", {})
    if h is None or not (h.failed or stuck):
        return "static hover: no failure scheduled (nominal hover)"
    s = h.static_hover
    parts = [f"rotor {failed_label(h.failed)} failed"] if h.failed else []
    if stuck:
        parts.append(f"servo of unit {','.join(map(str, stuck))} stuck")
    label = ", ".join(parts)
    if s.get("feasible"):
        const = ", ".join(f"rotor {k} held at {fmt(v, 3)} N" for k, v in h.constant_set.items())
        line = (
            f"static hover predicted ({label}): hoverable, d* tilted "
            f"{fmt(s.get('tilt_deg'), 3)} deg, bound margin {fmt(s.get('bound_margin_n'), 3)} N"
        )
        best = s.get("best_hover")
        if h.source == "best_hover" and best:
            line += (
                "; flown on the hover that best meets the flight requirements (binding margin "
                f"{100 * best['margin']:+.2f} % against {100 * best['witness_margin']:+.2f} %)"
            )
        return line + (f", {const}" if const else "") + _no_spinning_text(s)
    widened = s.get("within_thrust_bounds") or {}
    margin = s.get("bound_margin_n")
    margin_text = f"; bound margin {fmt(margin, 3)} N" if margin is not None else ""
    line = f"static hover predicted ({label}): NOT hoverable ({s.get('reason')}{margin_text})"
    if h.source == "thrust_bounds":
        line += (
            "; flown on the hover with H widened to the thrust bounds (bound margin "
            f"{fmt(widened.get('bound_margin_n'), 3)} N: some rotor sits on a bound)"
        ) + _no_spinning_text(s)
    elif h.source == "relaxed_hover":
        thrusts = ", ".join(f"{k}: {fmt(v, 3)}" for k, v in h.u.items())
        line += (
            f"; flown on the spinning hover of Mueller & D'Andrea ({fmt(h.rotation_rate_rad_s, 3)}"
            f" rad/s, {fmt(h.power_w, 3)} W, thrusts {thrusts} N)"
        )
    elif h.source == "least_squares":
        line += "; flown on the least-squares hover (it leaves a wrench error)"
        line += _no_spinning_text(s, "either")
    return line


def _no_spinning_text(s: dict, either: str = "") -> str:
    """Why no spinning hover was flown, when one was sought (``--recovery spinning``, or
    ``auto`` without a static hover), else ``""``."""
    relaxed = s.get("relaxed_hover") or {}
    if not relaxed.get("reason") or relaxed.get("status") == "not_asked":
        return ""
    return f"; no spinning hover{' ' + either if either else ''} ({relaxed['status']}: " + (
        f"{relaxed['reason']})"
    )


def _phase_line(result: SimulationResult) -> str:
    pt = result.phase_times
    parts = []
    names = [("II", "K_p = 0"), ("III", "hold"), ("IV", "return")]
    for key, what in names:
        if pt.get(key) is not None:
            parts.append(f"{key} ({what}) from {pt[key]:.2f} s")
    if pt.get("return_end") is not None:
        parts.append(f"back at p_r at {pt['return_end']:.2f} s")
    return "phases: I from 0 s" + ("; " + "; ".join(parts) if parts else "")


def _spinning_lines(result: SimulationResult) -> list[str]:
    """For a spinning hover: the body rate and the rotor thrusts flown over the last quarter of
    the run (means) beside the relaxed hover's ``|omega_bar|`` and ``f_bar`` (Mueller &
    D'Andrea Sec. 5), so that a reader sees the hover reached, not only the position."""
    hover = result.hover
    s = result.series
    if getattr(hover, "source", "") != "relaxed_hover" or s.thrust is None or len(s.t) < 4:
        return []
    tail = s.t >= s.t[0] + 0.75 * (s.t[-1] - s.t[0])
    rate = float(np.mean(np.linalg.norm(s.rate[tail], axis=1)))
    flown = dict(zip(s.ids, np.mean(s.thrust[tail], axis=0), strict=True))
    thrusts = ", ".join(
        f"{rid}: {fmt(float(flown[rid]), 3)} ({fmt(f, 3)}) N" for rid, f in hover.u.items()
    )
    return [
        "",
        f"spinning hover over the last quarter (relaxed hover in parentheses): |omega| "
        f"{fmt(rate, 4)} ({fmt(hover.rotation_rate_rad_s, 4)}) rad/s; thrusts {thrusts}",
    ]


def _detection_line(result: SimulationResult) -> str:
    """How the controller learnt of the failures: the detector's threshold and findings, or
    the fixed delay."""
    d = result.detector
    if d is None:
        if not result.failures:
            return "detection: fixed delay (no failure)"
        first = result.detections[0] - result.failures[0][1] if result.detections else None
        return "detection: fixed delay" + (
            f" {1000 * first:.3g} ms after the failure"
            if first is not None
            else ", none in the run"
        )
    found = []
    for item in d["detections"]:
        what = (
            f"{1000 * item['delay_s']:.3g} ms after its failure"
            if item["delay_s"] is not None
            else "a false alarm: it had not failed"
        )
        found.append(f"rotor {item['rotor']} at {item['time_s']:.3f} s ({what})")
    found += [f"rotor {rid} never detected" for rid in d["missed"]]
    return (
        f"detection: residual of the angular acceleration, threshold "
        f"{fmt(d['threshold_rad_s2'], 3)} rad/s^2: " + ("; ".join(found) or "nothing detected")
    )


def report(result: SimulationResult) -> str:
    """The readable report of one run."""
    fails = ", ".join(
        [f"rotor {rid} fails at {t:g} s" for rid, t in result.failures]
        + [f"servo of unit {rid} sticks at {t:g} s" for rid, t in result.stuck]
    )
    effects = "ideal" if result.nonideal.is_ideal else f"non-idealities on, seed {result.seed}"
    if result.plant != "hoverkit":
        effects += f"; plant {result.plant} (RotorPy's Multirotor)"
    effects += disturbance_text(result)
    lines = [
        f"{result.vehicle}: {fails or 'no failure'}; controller {result.controller}; {effects}",
        f"verdict: {VERDICT[result.status]}" + (f" -- {result.note}" if result.note else ""),
        _static_line(result),
        _detection_line(result),
        _phase_line(result),
        "",
    ]
    y = result.yaw
    spinning = getattr(result.hover, "source", "") == "relaxed_hover"
    yaw_rows = [
        ("yaw error: max after failure", y["max_abs_after_failure"], "deg"),
        ("yaw error: rms after settling (III on)", y["rms_after_settle"], "deg"),
        ("yaw error: final", y["final"], "deg"),
        ("yaw drift over the last quarter", y["drift_deg_per_s"], "deg/s"),
    ]
    rows = [
        ("final position error", result.final_position_error_m, "m"),
        ("max position error", result.max_position_error_m, "m"),
        ("altitude loss", result.altitude_loss_m, "m"),
        *(
            []
            if result.ground_contact_s is None
            else [
                ("ground contact (z = 0) at", result.ground_contact_s, "s"),
                ("impact speed", result.impact_speed_m_s, "m/s"),
                ("impact speed, downward", result.impact_vertical_speed_m_s, "m/s"),
            ]
        ),
        ("max tilt of body z", result.max_tilt_deg, "deg"),
        ("final attitude error", result.final_attitude_error_deg, "deg"),
        ("max attitude error after failure", result.max_attitude_error_deg, "deg"),
        *([] if spinning else yaw_rows),  # a spinning hover has no yaw to hold (its JSON keeps it)
        ("time with a rotor on a bound (from detection)", result.saturated_fraction, "fraction"),
        ("commands sent within the thrust bounds", result.commands_within_bounds, ""),
        ("mapper demand beyond bounds (clipped)", result.max_command_excess_n, "N"),
    ]
    lines.append(table(["quantity", "value", "unit"], rows))
    lines += _spinning_lines(result)
    sat = {k: v for k, v in result.saturated_time_s.items() if v > 0}
    if sat:
        lines.append("")
        lines.append(
            "rotors on a thrust bound: "
            + ", ".join(
                f"{k}: {fmt(v, 3)} s (longest {fmt(result.longest_saturation_s[k], 3)} s)"
                for k, v in sat.items()
            )
        )
    lines.append("")
    lines.append(
        f"{result.duration_s:g} s simulated at {result.rate_hz:g} Hz in "
        f"{result.wall_time_s:.2f} s wall (control loop {result.loop_wall_time_s:.2f} s)"
    )
    return "\n".join(lines)


def closed_loop_for(args: argparse.Namespace, vehicle, jobs: int | None) -> ClosedLoopAudit | None:
    """The closed-loop audit of ``vehicle`` when ``--closed-loop`` is given, else ``None``;
    each case flies the hover that best meets the flight requirements when some are given (the
    vehicle file's table, ``--requirements`` or ``--require-...``: :func:`given_requirements`),
    as ``simulate`` does."""
    if not getattr(args, "closed_loop", False):
        option = closed_loop_option_given(args)
        if option is not None:
            raise OptionError(f"{option} applies with --closed-loop; add --closed-loop")
        return None
    runs = 1 if args.runs is None else args.runs
    in_range("--runs", runs, 1, 100_000, hint="e.g. --runs 50")
    in_range("--wind", args.wind, 0.0, 50.0, unit="m/s", hint="e.g. --wind 5")
    if runs == 1 and (args.wind or args.turbulence != "none" or args.mismatch):
        raise OptionError("--wind, --turbulence and --mismatch apply with --runs N; add --runs 50")
    if runs == 1 and args.critical_delay:
        raise OptionError(
            "--critical-delay applies with --runs N (one run's critical delay is in the "
            "table already); add --runs 50"
        )
    options = ClosedLoopOptions(
        runs=runs,
        wind_m_s=args.wind,
        turbulence=args.turbulence,
        mismatch=parse_mismatch(args.mismatch),
        requirements=given_requirements(args) if hasattr(args, "require_accel") else None,
        critical_delay=args.critical_delay,
    )
    return closed_loop_audit(vehicle, options=options, jobs=jobs)


def closed_loop_json(record: dict, closed: ClosedLoopAudit | None) -> dict:
    """The audit's JSON with each single-failure case's ``closed_loop`` object
    (:class:`~hoverkit.sim.closed_loop_audit.ClosedLoopCase` keys: ``recovered``,
    ``critical_detection_delay_s``, ``max_position_error_m``, ...; ``null`` for a case not
    flown) and ``closed_loop_audit``: how the cases were flown and which hover statically but
    are not recovered."""
    if closed is None:
        return record
    for case in record.get("cases", []):
        flown = closed.case(case.get("failed", ()))
        case["closed_loop"] = None if flown is None else flown.to_dict()
    record["closed_loop_audit"] = {
        "options": closed.options.to_dict(),
        "resolution_s": closed.options.resolution_s,
        "static_not_recovered": [list(c.failed) for c in closed.cases if c.flag],
        "wall_time_s": closed.wall_time_s,
    }
    return record


#: The closed-loop columns appended to ``hoverkit audit --csv`` (header, case attribute).
CLOSED_LOOP_CSV = (
    ("closed_loop_recovered", "recovered"),
    ("closed_loop_critical_detection_delay_s", "critical_detection_delay_s"),
    ("closed_loop_max_position_error_m", "max_position_error_m"),
    ("closed_loop_final_position_error_m", "final_position_error_m"),
    ("closed_loop_max_tilt_deg", "max_tilt_deg"),
    ("closed_loop_time_at_bound_s", "time_at_bound_s"),
    ("closed_loop_static_not_recovered", "flag"),
)


def _critical(summary, key: str):
    spread = summary.critical_detection_delay_s
    return None if spread is None else spread[key]


#: The Monte Carlo columns of the audit CSV (``audit --closed-loop --runs N``): header and the
#: cell of a :class:`~hoverkit.sim.monte_carlo.MonteCarloSummary`; empty without one.
MONTE_CARLO_CSV = (
    ("closed_loop_runs", lambda s: s.runs),
    ("closed_loop_runs_recovered", lambda s: s.recovered),
    ("closed_loop_recovery_probability", lambda s: s.recovery_probability),
    ("closed_loop_recovery_ci_low", lambda s: s.interval[0]),
    ("closed_loop_recovery_ci_high", lambda s: s.interval[1]),
    ("closed_loop_detection_delay_median_s", lambda s: s.detection_delay_s["median"]),
    ("closed_loop_detection_delay_p95_s", lambda s: s.detection_delay_s["p95"]),
    ("closed_loop_critical_delay_median_s", lambda s: _critical(s, "median")),
    ("closed_loop_critical_delay_p95_s", lambda s: _critical(s, "p95")),
    ("closed_loop_critical_delay_lost_at_zero", lambda s: _critical(s, "lost_at_zero")),
    ("closed_loop_position_error_median_m", lambda s: s.max_position_error_m["median"]),
    ("closed_loop_position_error_p95_m", lambda s: s.max_position_error_m["p95"]),
    ("closed_loop_tilt_median_deg", lambda s: s.max_tilt_deg["median"]),
    ("closed_loop_tilt_p95_deg", lambda s: s.max_tilt_deg["p95"]),
    ("closed_loop_false_alarm_runs", lambda s: s.false_alarms),
    ("closed_loop_missed_runs", lambda s: s.missed),
    ("closed_loop_ground_contacts", lambda s: s.ground_contacts),
)


def closed_loop_csv(text: str, closed: ClosedLoopAudit | None) -> str:
    """The audit CSV ``text`` with the :data:`CLOSED_LOOP_CSV` and :data:`MONTE_CARLO_CSV`
    columns appended (empty cells for a case not flown: the intact vehicle, sets of two or
    more; the Monte Carlo's also without ``--runs`` above 1).  The peak position error and
    tilt of the Monte Carlo are the median and 95th percentile over its runs of each run's
    peak."""
    if closed is None:
        return text
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return text
    failed_col = rows[0].index("failed")
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(rows[0] + [name for name, _ in CLOSED_LOOP_CSV + MONTE_CARLO_CSV])
    for row in rows[1:]:
        ids = [int(x) for x in row[failed_col].split()]  # the ids, space-separated
        flown = closed.case(ids) if ids else None
        cells = []
        for name, attr in CLOSED_LOOP_CSV:
            value = None if flown is None else getattr(flown, attr)
            if name == "closed_loop_static_not_recovered" and flown is not None:
                value = bool(value)
            if isinstance(value, bool):
                value = "true" if value else "false"
            cells.append("" if value is None else value)
        sampled = None if flown is None else flown.monte_carlo
        for _, cell in MONTE_CARLO_CSV:
            value = None if sampled is None else cell(sampled)
            cells.append("" if value is None else value)
        writer.writerow(row + cells)
    return out.getvalue()


def _monte_carlo_header(critical: bool) -> list[str]:
    """The Monte Carlo columns of the closed-loop table (``--runs N``)."""
    return [
        "Monte Carlo: recovered (95 % Wilson interval)",
        "detection ms median / p95",
        *(["critical delay ms median / p95"] if critical else []),
        "max error m median / p95",
        "max tilt deg median / p95",
    ]


def _monte_carlo_cells(summary) -> list[str]:
    """A case's cells under :func:`_monte_carlo_header`."""
    critical = summary.critical_detection_delay_s
    return [
        summary.text(),
        _spread(summary.detection_delay_s, 1000),
        *([] if critical is None else [_spread(critical, 1000)]),
        _spread(summary.max_position_error_m),
        _spread(summary.max_tilt_deg),
    ]


def closed_loop_text(closed: ClosedLoopAudit, *, markdown: bool = False) -> str:
    """The closed-loop table of ``hoverkit audit --closed-loop``: static and closed-loop
    verdicts side by side, one row per single failure, and the flagged cases (``markdown``: a
    Markdown table)."""
    o = closed.options
    rows = []
    for c in closed.cases:
        delay = c.critical_detection_delay_s
        if delay is None:
            delay_cell = "none (lost even at 0 ms)"
        elif c.first_lost_delay_s is None:
            delay_cell = f">= {1000 * delay:g}"
        else:
            delay_cell = f"{1000 * delay:g}"
        sampled = [] if c.monte_carlo is None else _monte_carlo_cells(c.monte_carlo)
        rows.append(
            (
                failed_label(c.failed),
                "hovers"
                if c.hovers_statically
                else ("no; spins" if c.hover_source == "relaxed_hover" else "no"),
                VERDICT[c.status],
                delay_cell,
                c.max_position_error_m,
                c.final_position_error_m,
                c.max_tilt_deg,
                c.time_at_bound_s,
                c.flag or "-",
                *sampled,
            )
        )
    header = [
        "failed",
        "static",
        "closed loop",
        "critical delay ms",
        "max error m",
        "final error m",
        "max tilt deg",
        "at bound s",
        "flag",
        *(_monte_carlo_header(o.critical_delay) if o.runs > 1 else []),
    ]
    flagged = [failed_label(c.failed) for c in closed.cases if c.flag]
    lines = [
        f"closed loop (Michieletto et al. Sec. VI): each rotor stops after {o.hover_time_s:g} s "
        f"of hover, {o.duration_s:g} s at {o.rate_hz:g} Hz, "
        + ("ideal" if o.ideal else f"non-idealities on, seed {o.seed}")
        + f", controller {o.controller}, detected after {1000 * o.detection_delay_s:g} ms; "
        f"critical delay by bisection to {1000 * o.resolution_s:g} ms "
        f"(up to {1000 * o.max_delay_s:g} ms)",
        "",
        (markdown_table if markdown else table)(header, rows, digits=3),
        "",
        (
            f"{STATIC_NOT_RECOVERED}: failed {', '.join(flagged)}"
            if flagged
            else "every case that hovers statically is recovered in closed loop"
        ),
        *(
            [
                f"Monte Carlo: {o.runs} runs per case, seeds {o.seed}..{o.seed + o.runs - 1}, "
                "residual fault detector, failure time within one feedback period, "
                + (f"wind {o.wind_m_s:g} m/s from a drawn direction" if o.wind_m_s else "calm")
                + ("" if o.turbulence == "none" else f", {o.turbulence} turbulence")
                + ("" if o.mismatch.is_zero else ", model mismatch")
            ]
            if o.runs > 1
            else []
        ),
        f"closed loop: {len(closed.cases)} cases in {closed.wall_time_s:.1f} s wall",
    ]
    return "\n".join(lines)
