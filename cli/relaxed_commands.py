"""``hoverkit relaxed``: the minimum-power relaxed (spinning) hover and its attitude control."""

from __future__ import annotations

import argparse

import numpy as np

from hoverkit.feasibility.relaxed.attitude import STATE_NAMES
from hoverkit.feasibility.relaxed.hover import relaxed_hover
from hoverkit.feasibility.relaxed.model import BOUNDS_ON
from hoverkit.feasibility.relaxed.results import RelaxedHoverResult, RelaxedSolution

from .options import add_vehicle_arguments, check_range, vehicle_from_args
from .render import fmt, print_json, table

#: ``--starts`` cap (about 4 ms of solving per start) and ``--seed`` range (32-bit seeds)
MAX_STARTS = 1000
MAX_SEED = 2**32 - 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``relaxed``."""
    p = sub.add_parser(
        "relaxed",
        help="relaxed (spinning) hover at minimum power, its controllability and LQR",
        description="The constant body-frame hover of least mechanical power (Mueller & "
        "D'Andrea eq. 15-17, 7) within the rotors' bounds, the reduced attitude "
        "linearisation (27), its stabilisability/controllability and an LQR gain.",
    )
    add_vehicle_arguments(p)
    p.add_argument(
        "--no-bounds",
        action="store_true",
        help="lift the thrust bounds (thrust >= 0 kept for uni-directional rotors)",
    )
    p.add_argument(
        "--bounds-on",
        choices=BOUNDS_ON,
        default="thrust",
        help="bound the produced thrust (default) or the motor speed relative to the body",
    )
    p.add_argument(
        "--starts",
        type=int,
        default=8,
        metavar="N",
        help=f"multistart size, 1..{MAX_STARTS} (default 8)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help=f"seed of the random starts, 0..{MAX_SEED} (default 0)",
    )
    p.set_defaults(run=run_relaxed)


def _complex_pairs(values) -> list[list[float]] | None:
    if values is None:
        return None
    return [[float(np.real(z)), float(np.imag(z))] for z in values]


def solution_record(sol: RelaxedSolution | None) -> dict | None:
    """One hover as JSON-ready data (SI units; rotor-indexed maps by id)."""
    if sol is None:
        return None
    return {
        "speeds_rad_s": sol.speeds_rad_s,
        "air_speeds_rad_s": sol.air_speeds_rad_s,
        "thrust_n": sol.thrust_n,
        "omega_body": list(sol.omega_body),
        "axis_n": list(sol.axis_n),
        "rotation_rate_rad_s": sol.rotation_rate_rad_s,
        "power_w": sol.power_w,
        "radius_m": sol.radius_m,
        "total_thrust_n": sol.total_thrust_n,
    }


def result_record(result: RelaxedHoverResult) -> dict:
    """The ``--json`` object of ``hoverkit relaxed``."""
    sol = solution_record(result.solution) or dict.fromkeys(solution_record_keys())
    att = result.attitude
    record = {
        "vehicle": result.vehicle,
        "failed": sorted(result.failed),
        "status": result.status,
        "feasible": result.feasible,
        "reason": result.reason or None,
        **sol,
        "bounds_on": result.bounds_on,
        "bounds": {i: list(b) for i, b in result.bounds.items()},
        "stabilizable": result.stabilizable,
        "controllable": result.controllable,
        "attitude_status": att.status if att else None,
        "states": list(STATE_NAMES),
        "lqr_inputs": list(att.model.input_ids) if att else None,
        "lqr_balancing_rotor": att.model.balancing_id if att else None,
        "lqr_gain": att.lqr_gain if att is not None and att.lqr_gain is not None else None,
        "eigenvalues": _complex_pairs(att.closed_loop_eigenvalues) if att else None,
        "open_loop_eigenvalues": _complex_pairs(att.open_loop_eigenvalues) if att else None,
        "uncontrollable_modes": [
            {
                "eigenvalue": [m.eigenvalue.real, m.eigenvalue.imag],
                "states": list(m.states),
                "stable": m.stable,
            }
            for m in att.uncontrollable_modes
        ]
        if att
        else None,
        "attitude_a": att.model.a if att else None,
        "attitude_b": att.model.b if att else None,
        "local_minima": [solution_record(s) for s in result.local_minima],
        "needed_thrust_n": result.needed_thrust_n,
        "unbounded": solution_record(result.unbounded),
        "starts": result.starts,
        "seed": result.seed,
    }
    return record


def solution_record_keys() -> tuple[str, ...]:
    """Keys of :func:`solution_record` (null in the JSON when there is no hover)."""
    return (
        "speeds_rad_s",
        "air_speeds_rad_s",
        "thrust_n",
        "omega_body",
        "axis_n",
        "rotation_rate_rad_s",
        "power_w",
        "radius_m",
        "total_thrust_n",
    )


def _vec(values, digits: int = 4) -> str:
    return "(" + ", ".join(fmt(float(v), digits) for v in values) + ")"


def _eigs(values) -> str:
    out = []
    for z in values:
        z = complex(z)
        out.append(fmt(z.real) if abs(z.imag) < 1e-9 else f"{fmt(z.real)}{z.imag:+.4g}j")
    return ", ".join(out)


def report(result: RelaxedHoverResult) -> str:
    """The readable report of ``hoverkit relaxed``."""
    failed = ",".join(map(str, sorted(result.failed))) or "none"
    head = f"{result.vehicle}, failed rotors: {failed}"
    lines = []
    if result.status == "not_applicable":
        return f"{head}\nrelaxed hover: does not apply -- {result.reason}"
    unit = "N" if result.bounds_on == "thrust" else "rad/s"
    sol = result.solution
    if sol is None:
        lines.append(f"{head}\nrelaxed hover: NONE -- {result.reason}")
        free = result.unbounded
        if free is not None:
            lines.append(
                f"\nwithout bounds it would hover at {fmt(free.power_w)} W, spinning at "
                f"{fmt(free.rotation_rate_rad_s)} rad/s; thrust that would be needed:\n"
            )
            needed = result.needed_thrust_n or free.thrust_n
            rows = [
                (
                    i,
                    free.speeds_rad_s[i],
                    free.thrust_n[i],
                    needed[i],
                    f"{result.bounds[i][0]:g}..{result.bounds[i][1]:g}",
                )
                for i in result.ids
            ]
            lines.append(
                table(["id", "speed rad/s", "thrust N", "least-excess N", f"bounds {unit}"], rows)
            )
        return "\n".join(lines)
    kind = (
        "static (no rotation)"
        if sol.static
        else (f"spinning at {fmt(sol.rotation_rate_rad_s)} rad/s")
    )
    lines += [
        f"{head}\nrelaxed hover: feasible, {kind}",
        f"  power {fmt(sol.power_w)} W, hover radius {fmt(sol.radius_m * 1000)} mm, "
        f"total thrust {fmt(sol.total_thrust_n)} N",
        f"  body rate omega = {_vec(sol.omega_body)} rad/s, thrust axis n = {_vec(sol.axis_n)}",
        "",
    ]
    rows = [
        (
            i,
            sol.speeds_rad_s[i],
            sol.air_speeds_rad_s[i],
            sol.thrust_n[i],
            f"{result.bounds[i][0]:g}..{result.bounds[i][1]:g}",
        )
        for i in result.ids
    ]
    lines.append(
        table(["id", "speed rad/s", "air speed rad/s", "thrust N", f"bounds {unit}"], rows)
    )
    att = result.attitude
    if att is not None:
        verdict = {
            "controllable": "controllable",
            "stabilizable": "stabilisable, not controllable",
            "not_stabilizable": "NOT stabilisable",
            "lqr_failed": "stabilisable, LQR failed",
        }
        lines += ["", f"attitude (eq. 27, states {', '.join(STATE_NAMES)}): {verdict[att.status]}"]
        for mode in att.uncontrollable_modes:
            lines.append(f"  uncontrollable: {mode.describe()}")
        lines.append(f"  open-loop eigenvalues:   {_eigs(att.open_loop_eigenvalues)}")
        if att.closed_loop_eigenvalues is not None:
            lines.append(
                f"  closed-loop eigenvalues: {_eigs(att.closed_loop_eigenvalues)}  "
                "(LQR, Q = diag(20,20,0,0,0), R = I)"
            )
        if att.reason:
            lines.append(f"  {att.reason}")
    if result.local_minima:
        lines += ["", "other local minima (by power):"]
        rows = [
            (
                f"{s.power_w:.4g}",
                s.rotation_rate_rad_s,
                s.radius_m * 1000,
                ", ".join(f"{v:.0f}" for v in s.speeds_rad_s.values()),
            )
            for s in result.local_minima
        ]
        lines.append(table(["power W", "rate rad/s", "radius mm", "speeds rad/s"], rows))
    return "\n".join(lines)


def run_relaxed(args: argparse.Namespace) -> int:
    check_range("--starts", args.starts, 1, MAX_STARTS, hint="e.g. --starts 8")
    check_range("--seed", args.seed, 0, MAX_SEED, hint="e.g. --seed 0")
    vehicle = vehicle_from_args(args)
    result = relaxed_hover(
        vehicle,
        thrust_bounds=False if args.no_bounds else None,
        bounds_on=args.bounds_on,
        starts=args.starts,
        seed=args.seed,
    )
    if args.json:
        print_json(result_record(result))
    else:
        print(report(result))
    return 0
