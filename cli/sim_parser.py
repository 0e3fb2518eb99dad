"""The parser of ``hoverkit simulate``, its disturbance and model-error options, and the
``--closed-loop`` arguments of ``hoverkit audit`` (the runs are in :mod:`.sim_commands`, the
options' values read by :mod:`.disturbance_options`, both imported when the command runs)."""

from __future__ import annotations

import argparse

from hoverkit.sim.vocabulary import (
    CLOSED_LOOP_DURATION_S,
    CLOSED_LOOP_HOVER_S,
    CLOSED_LOOP_MAX_DELAY_S,
    CLOSED_LOOP_RATE_HZ,
    CLOSED_LOOP_SEED,
    DEFAULT_ALTITUDE_M,
    DETECTION_DELAY_S,
    MAPPERS,
    MAX_SEED,
    PAPER_MOTOR_TIME_CONSTANT_S,
    PLANTS,
    RECOVERY_CHOICES,
    TURBULENCE_W20_M_S,
    TYPICAL_MISMATCH,
)

from .options import Handler, add_jobs_argument, add_vehicle_arguments, examples
from .requirement_options import add_requirement_arguments

#: ``--critical-delay`` of ``simulate --runs`` and ``audit --closed-loop --runs``.
CRITICAL_DELAY_HELP = (
    "with --runs: also bisect each run's critical detection delay (the longest fixed delay "
    "from the failure to the switch that still recovers, with that run's seed, failure time, "
    f"wind and mismatch, to one control step up to {1000 * CLOSED_LOOP_MAX_DELAY_S:g} ms) and "
    "give its median and 95th percentile; some 5-8 more runs each (default: off)"
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``hoverkit simulate``."""
    p = sub.add_parser(
        "simulate",
        description="Does the vehicle recover, in closed loop, when a rotor stops in flight? "
        "Flies the rotor-failure scenario of Michieletto et al. Sec. VI: hover (phase "
        "I); a rotor stops; the controller switches to the failure set and its static hover "
        "(II, K_p = 0), holds the position (III) and returns (IV).  A failure set without a "
        "static hover flies its spinning hover when it has one (Mueller & D'Andrea Sec. 5.3: "
        "the reduced-attitude LQR); tiltable units tilt (allocation through A' every step, "
        "servos at their rate limits).  Non-idealities of Sec. VI are on unless --ideal.",
        epilog=examples(
            (
                "hoverkit simulate tilted-hexarotor --failed 3@5 --plot recovery.png",
                "does the tilted hexarotor recover when rotor 3 stops at 5 s? With a plot",
            ),
            (
                "hoverkit simulate octorotor-x --failed 1@5,2@8 --detection-delay 0.05 --json",
                "two rotors lost 3 s apart, each detected 50 ms late, as JSON",
            ),
            (
                "hoverkit simulate hummingbird --failed 4@2 --plot spin.png",
                "a quadrotor loses a propeller and settles into its spinning hover",
            ),
            (
                "hoverkit simulate dual-tilt-trirotor --stuck 1@5 --series run.csv",
                "a tiltable unit's servo sticks at 5 s; every control step to a CSV file",
            ),
            notes="verdicts: RECOVERED (back at the reference and hovering), NOT RECOVERED "
            "(stayed up, did not come back within the duration), LOST (diverged: fell or left "
            "the flight envelope).",
        ),
    )
    add_vehicle_arguments(p, failed=False)
    _add_failure_arguments(p)
    _add_run_arguments(p)
    add_disturbance_arguments(p)
    add_requirement_arguments(
        p,
        "with flight requirements given (the vehicle file's [requirements] table, a "
        "--requirements file or these options) every failure set flies the static hover that "
        "best meets them (docs/design.md §3, the best hover); without, the largest-bound-margin "
        "hover of 'hoverkit check' (the defaults do not apply here)",
    )
    p.set_defaults(run=Handler("sim_commands", "run_simulate"))


def _add_failure_arguments(p: argparse.ArgumentParser) -> None:
    """``--failed ID@T,...`` and its earlier spelling ``--fail ID@T``."""
    p.add_argument(
        "--failed",
        dest="failed_at",
        default="",
        metavar="ID@T[,ID@T...]",
        help="the rotors that fail and when: rotor ID stops at T seconds, 0 <= T < the "
        "duration, e.g. 3@5 or 3@5,6@8.5; ID@T:LEFT a partial loss, the rotor keeps the "
        "fraction LEFT of its largest thrust, e.g. 3@5:0.4 (default: none, a nominal hover)",
    )
    p.add_argument(
        "--fail",
        action="append",
        default=[],
        metavar="ID@T",
        help="one failure of --failed, the spelling of earlier versions (repeatable; default: "
        "none)",
    )
    p.add_argument(
        "--stuck",
        default="",
        metavar="ID@T[,ID@T...]",
        help="tiltable units whose servo sticks and when: unit ID keeps its tilt angles from T "
        "seconds on, 0 <= T < the duration, e.g. 1@5 (default: none)",
    )


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The run's duration, controller, non-idealities, seed, detection delay, rate and plot."""
    p.add_argument(
        "--duration",
        type=float,
        default=20.0,
        metavar="S",
        help="simulated seconds, > 0 and <= 600, 10 to 300000 control steps at --rate (default 20)",
    )
    p.add_argument(
        "--controller",
        choices=MAPPERS,
        default="mapper",
        help="rotor commands from the wrench mapper of eq. 9-11 (mapper) or the real-time "
        "allocator (allocator); default mapper",
    )
    p.add_argument(
        "--ideal",
        action="store_true",
        help="no delay, noise, motor lag or ESC quantisation (default: the non-idealities of "
        "Sec. VI)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="N",
        help=f"seed of the sensor noise, 0..{MAX_SEED} (default 0)",
    )
    p.add_argument(
        "--detector",
        choices=("residual", "fixed"),
        default=None,
        help="how the controller learns of a failure: residual, the fault detector on the "
        "measured angular acceleration (its threshold and the delay it produces reported), or "
        "fixed, a stated --detection-delay after the failure (default: residual; fixed for "
        "tiltable units or when --detection-delay is given)",
    )
    p.add_argument(
        "--detection-delay",
        type=float,
        default=None,
        metavar="S",
        help="with --detector fixed: seconds from the failure to the controller's switch, 0..10 "
        f"(default {DETECTION_DELAY_S:g})",
    )
    p.add_argument(
        "--altitude",
        type=float,
        default=DEFAULT_ALTITUDE_M,
        metavar="M",
        help="height of the reference hover above the ground, > 0 and <= 10000 m: the run ends "
        "at ground contact (z = 0), its time and impact speed reported (default %(default)g)",
    )
    p.add_argument(
        "--plant",
        choices=PLANTS,
        default="hoverkit",
        help="the simulated vehicle: hoverkit's rigid body, or RotorPy's Multirotor (extra "
        "rotorpy; rotors along body z, equal coefficients) with its aerodynamics (rotorpy: drag, "
        "rotor drag, inflow, translational lift) or without (rotorpy-no-aero); the same "
        "controller, allocator, feedback and failures fly it (default hoverkit)",
    )
    p.add_argument(
        "--recovery",
        choices=RECOVERY_CHOICES,
        default="auto",
        help="the hover a failure set flies: auto, the static hover when the static analysis "
        "finds one, else the spinning hover (Mueller & D'Andrea) when there is one, else none "
        "is known and the run shows how it ends; static, never spinning (a rotor held on its "
        "bound, else least squares); spinning, the spinning hover whenever there is one "
        "(default auto)",
    )
    p.add_argument(
        "--runs",
        type=int,
        default=None,
        metavar="N",
        help="Monte Carlo: fly the failures N times, 1..100000, run i with seed --seed + i, the "
        "failure time moved by a delay uniform within one feedback sampling period and the "
        "wind (--wind SPEED) from a direction uniform in azimuth; report the recovery "
        "probability with its 95%% Wilson interval and the median and 95th percentile of the "
        "detection delay, peak position error and tilt (default: one run)",
    )
    p.add_argument(
        "--critical-delay",
        action="store_true",
        help=CRITICAL_DELAY_HELP,
    )
    add_jobs_argument(p)
    p.add_argument(
        "--out",
        metavar="FILE",
        help="with --runs: append each finished run to FILE (JSON lines) and skip the runs it "
        "already holds for the same experiment: a cut-off Monte Carlo resumes (default: none)",
    )
    p.add_argument(
        "--rate",
        type=float,
        default=500.0,
        metavar="HZ",
        help="controller rate in Hz, 20..1e5 (default 500)",
    )
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="also write a Fig. 5-like plot of the run to FILE: .png, .svg or .pdf, the format "
        "from the extension; with --runs the fan plot, every run's position error against "
        "time with the median and 5-95 %% band (default: no plot)",
    )
    p.add_argument(
        "--series",
        metavar="FILE",
        help="also write the time series to FILE.csv or FILE.parquet (parquet needs the cluster "
        "extra): one row per control step with time (s), phase, position and reference (m), "
        "velocity (m/s), attitude and tilt (deg), body rates (rad/s) and per rotor id the "
        "command and thrust (N), speed (rad/s) and servo angles (deg) (default: none)",
    )


# --- hoverkit audit --closed-loop ------------------------------------------------------------
def add_closed_loop_arguments(p: argparse.ArgumentParser) -> None:
    """``--closed-loop`` of ``hoverkit audit``."""
    p.add_argument(
        "--closed-loop",
        action="store_true",
        help="also fly each single failure in closed loop (Michieletto et al. Sec. VI: the rotor "
        f"stops after {CLOSED_LOOP_HOVER_S:g} s of hover, {CLOSED_LOOP_DURATION_S:g} s "
        f"simulated at {CLOSED_LOOP_RATE_HZ:g} Hz, the non-idealities on, seed "
        f"{CLOSED_LOOP_SEED}, detected after {1000 * DETECTION_DELAY_S:g} ms) and add per case: "
        "recovered or not, peak and final position error (m), peak tilt (deg), time with a rotor "
        "on a thrust bound (s) and the critical detection delay (s): the longest delay from the "
        "failure to the controller's switch that still recovers, by bisection to one control "
        f"step ({1000 / CLOSED_LOOP_RATE_HZ:g} ms) up to {1000 * CLOSED_LOOP_MAX_DELAY_S:g} ms; "
        "--jobs runs cases in parallel (default: off)",
    )
    g = p.add_argument_group("closed-loop Monte Carlo (with --closed-loop)")
    g.add_argument(
        "--runs",
        type=int,
        default=None,
        metavar="N",
        help="also fly each case N times, 2..100000, with the residual fault detector, seeds "
        "--seed 0.. N-1, the failure time moved within one feedback period and the wind's "
        "direction drawn per run, and give its recovery probability with the 95%% Wilson "
        "interval (default: the single run)",
    )
    g.add_argument(
        "--wind",
        type=float,
        default=0.0,
        metavar="SPEED",
        help="with --runs: mean wind speed in m/s, 0..50, from a direction drawn per run, with "
        "body drag (default 0)",
    )
    g.add_argument(
        "--turbulence",
        choices=tuple(TURBULENCE_W20_M_S),
        default="none",
        help="with --runs: Dryden turbulence of MIL-F-8785C at 10 m (default none)",
    )
    add_mismatch_argument(
        g,
        "with --runs: model errors drawn per run within half-widths, as for simulate "
        "(without a value the typical set; default none)",
    )
    g.add_argument(
        "--critical-delay",
        action="store_true",
        help=CRITICAL_DELAY_HELP,
    )


def add_mismatch_argument(group, help_text: str) -> None:
    """``--mismatch [KEY=X,...]`` (``simulate`` and ``audit --closed-loop``, each with its own
    help): without a value the typical set, by default none."""
    group.add_argument(
        "--mismatch", nargs="?", const="typical", default="", metavar="KEY=X,...", help=help_text
    )


#: ``--mismatch`` keys -> :class:`ModelMismatch` fields
MISMATCH_KEYS = {
    "mass": "mass",
    "inertia": "inertia",
    "com": "com_offset_m",
    "thrust": "thrust",
    "drag": "drag",
}


def add_disturbance_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options (module docstring)."""
    typical = TYPICAL_MISMATCH
    g = p.add_argument_group("disturbances and model error (each off by default)")
    g.add_argument(
        "--wind",
        metavar="SPEED[@AZ]",
        default="",
        help="steady wind of SPEED m/s (0..50) blowing towards azimuth AZ deg from +x, "
        "counter-clockwise (default 0 deg), e.g. 5 or 5@90; with body drag (default: calm)",
    )
    g.add_argument(
        "--turbulence",
        choices=tuple(TURBULENCE_W20_M_S),
        default="none",
        help="Dryden turbulence of MIL-F-8785C at the reference height (--altitude): light, "
        "moderate or severe (wind at 20 ft 15, 30, 45 kt), deterministic given --seed; "
        "carried past by the mean wind (at least 1 m/s) (default none)",
    )
    g.add_argument(
        "--gust",
        action="append",
        default=[],
        metavar="SPEED@T[:DUR]",
        help="a 1-cosine gust peaking at SPEED m/s along the wind (+x in calm air), from T s "
        "over DUR s (default 1), e.g. 4@6:0.5; repeatable (default: none)",
    )
    g.add_argument(
        "--drag-area",
        type=float,
        default=None,
        metavar="M2",
        help="C_D A of the body drag -1/2 rho C_D A |v_a| v_a in m^2, 0..10 (default: 0.2 r^2 "
        "with r the largest rotor distance when the air moves, none in still air)",
    )
    add_mismatch_argument(
        g,
        "the plant differs from the controller's model by errors drawn uniformly "
        "(from --seed) within half-widths: mass, inertia (fractions), com (centre-of-mass "
        "offset, m), thrust and drag (per-rotor coefficient fractions), e.g. mass=0.1,com=0.02; "
        "without a value: "
        + ",".join(f"{k}={typical[f]:g}" for k, f in MISMATCH_KEYS.items())
        + " (default: none)",
    )
    g.add_argument(
        "--motor-tau",
        type=float,
        default=None,
        metavar="S",
        help="motor time constant in s, 0..1, 0 for an instant motor (default "
        f"{PAPER_MOTOR_TIME_CONSTANT_S:g}, Sec. VI; off with --ideal)",
    )
    g.add_argument(
        "--motor-rate-limit",
        type=float,
        default=None,
        metavar="RAD_S2",
        help="largest change of a rotor's speed in rad/s^2, > 0 (default: no limit)",
    )


def closed_loop_option_given(args: argparse.Namespace) -> str | None:
    """The first option given to ``hoverkit audit`` that applies only with ``--closed-loop``
    (``None``: none), read from the arguments alone: an audit without ``--closed-loop`` decides
    from this whether it needs the simulator at all (it imports none of it otherwise)."""
    for option, given in (
        ("--runs", getattr(args, "runs", None) is not None),
        ("--wind", getattr(args, "wind", 0.0)),
        ("--turbulence", getattr(args, "turbulence", "none") != "none"),
        ("--mismatch", getattr(args, "mismatch", "")),
        ("--critical-delay", getattr(args, "critical_delay", False)),
    ):
        if given:
            return option
    return None
