"""``hoverkit relaxed``: the minimum-power relaxed (spinning) hover and its attitude control."""

from __future__ import annotations

import argparse

import numpy as np

from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.feasibility.audit import failed_label
from hoverkit.feasibility.relaxed.attitude import STATE_NAMES, AttitudeAnalysis
from hoverkit.feasibility.relaxed.hover import relaxed_hover
from hoverkit.feasibility.relaxed.results import (
    SOLUTION_KEYS,
    RelaxedHoverResult,
    RelaxedSolution,
)
from hoverkit.number_format import fmt
from hoverkit.numerics.tolerances import SOLVED_RTOL

from .options import vehicle_from_args
from .relaxed_parser import MAX_SEED, MAX_STARTS
from .render import print_json, table


def _complex_pairs(values) -> list[list[float]] | None:
    if values is None:
        return None
    return [[float(np.real(z)), float(np.imag(z))] for z in values]


def solution_record(sol: RelaxedSolution | None) -> dict | None:
    """One hover as JSON-ready data (SI units; rotor-indexed maps by id), or None."""
    return None if sol is None else sol.to_dict()


def solution_record_keys() -> tuple[str, ...]:
    """Keys of :func:`solution_record` (null in the JSON when there is no hover)."""
    return SOLUTION_KEYS


def result_record(result: RelaxedHoverResult) -> dict:
    """The ``--json`` object of ``hoverkit relaxed``."""
    sol = solution_record(result.solution) or dict.fromkeys(solution_record_keys())
    return {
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
        **_attitude_record(result.attitude),
        "local_minima": [solution_record(s) for s in result.local_minima],
        "needed_thrust_n": result.needed_thrust_n,
        "unbounded": solution_record(result.unbounded),
        "starts": result.starts,
        "seed": result.seed,
    }


def _attitude_record(att: AttitudeAnalysis | None) -> dict:
    """The attitude keys of :func:`result_record` (null values without an analysis)."""
    if att is None:
        return {
            "attitude_status": None,
            "states": list(STATE_NAMES),
            **dict.fromkeys(
                (
                    "lqr_inputs",
                    "lqr_balancing_rotor",
                    "lqr_gain",
                    "eigenvalues",
                    "open_loop_eigenvalues",
                    "uncontrollable_modes",
                    "attitude_a",
                    "attitude_b",
                )
            ),
        }
    return {
        "attitude_status": att.verdict,
        "states": list(STATE_NAMES),
        "lqr_inputs": list(att.model.input_ids),
        "lqr_balancing_rotor": att.model.balancing_id,
        "lqr_gain": att.lqr_gain,
        "eigenvalues": _complex_pairs(att.closed_loop_eigenvalues),
        "open_loop_eigenvalues": _complex_pairs(att.open_loop_eigenvalues),
        "uncontrollable_modes": [
            {
                "eigenvalue": [m.eigenvalue.real, m.eigenvalue.imag],
                "states": list(m.states),
                "stable": m.stable,
            }
            for m in att.uncontrollable_modes
        ],
        "attitude_a": att.model.a,
        "attitude_b": att.model.b,
    }


def _vec(values, digits: int = 4) -> str:
    return "(" + ", ".join(fmt(float(v), digits) for v in values) + ")"


def _eigs(values) -> str:
    out = []
    for z in values:
        z = complex(z)
        real = abs(z.imag) < SOLVED_RTOL  # an imaginary part from round-off is not shown
        out.append(fmt(z.real) if real else f"{fmt(z.real)}{z.imag:+.4g}j")
    return ", ".join(out)


#: The readable words of :attr:`AttitudeAnalysis.verdict`.
VERDICT_WORDS = {
    "controllable": "controllable",
    "stabilizable": "stabilisable, not controllable",
    "not_stabilizable": "NOT stabilisable",
    "lqr_failed": "stabilisable, LQR failed",
}


def report(result: RelaxedHoverResult) -> str:
    """The readable report of ``hoverkit relaxed``."""
    failed = failed_label(result.failed)
    head = f"{result.vehicle}, failed rotors: {failed}"
    if result.status == "not_applicable":
        return f"{head}\nrelaxed hover: does not apply -- {result.reason}"
    if result.solution is None:
        return "\n".join([f"{head}\nrelaxed hover: NONE -- {result.reason}", *_needed(result)])
    lines = _hover_lines(head, result)
    if result.attitude is not None:
        lines += _attitude_lines(result.attitude)
    if result.local_minima:
        lines += _minima_lines(result.local_minima)
    return "\n".join(lines)


def _bounds_unit(result: RelaxedHoverResult) -> str:
    return "N" if result.bounds_on == "thrust" else "rad/s"


def _bounds_cell(result: RelaxedHoverResult, rotor_id: int) -> str:
    lo, hi = result.bounds[rotor_id]
    return f"{lo:g}..{hi:g}"


def _needed(result: RelaxedHoverResult) -> list[str]:
    """An infeasible result: the unbounded hover and the thrusts that would be needed."""
    free = result.unbounded
    if free is None:
        return []
    needed = result.needed_thrust_n or free.thrust_n
    rows = [
        (i, free.speeds_rad_s[i], free.thrust_n[i], needed[i], _bounds_cell(result, i))
        for i in result.ids
    ]
    headers = [
        "id",
        "speed rad/s",
        "thrust N",
        "closest thrust N",
        f"bounds {_bounds_unit(result)}",
    ]
    return [
        f"\nwithout bounds it would hover at {fmt(free.power_w)} W, spinning at "
        f"{fmt(free.rotation_rate_rad_s)} rad/s; thrust that would be needed:\n",
        table(headers, rows),
        "  (speed and thrust: that least-power hover; closest thrust: the hover whose largest "
        "step outside the bounds is the least found, another solution of the same equations)",
    ]


def _hover_lines(head: str, result: RelaxedHoverResult) -> list[str]:
    """A feasible result: the hover and its rotors."""
    sol = result.solution
    rate = fmt(sol.rotation_rate_rad_s)
    kind = "static (no rotation)" if sol.static else f"spinning at {rate} rad/s"
    rows = [
        (i, sol.speeds_rad_s[i], sol.air_speeds_rad_s[i], sol.thrust_n[i], _bounds_cell(result, i))
        for i in result.ids
    ]
    headers = ["id", "speed rad/s", "air speed rad/s", "thrust N", f"bounds {_bounds_unit(result)}"]
    return [
        f"{head}\nrelaxed hover: feasible, {kind}",
        f"  power {fmt(sol.power_w)} W, hover radius {fmt(sol.radius_m * 1000)} mm, "
        f"total thrust {fmt(sol.total_thrust_n)} N",
        f"  body rate omega = {_vec(sol.omega_body)} rad/s, thrust axis n = {_vec(sol.axis_n)}",
        "",
        table(headers, rows),
    ]


def _attitude_lines(att: AttitudeAnalysis) -> list[str]:
    """The attitude verdict, its modes and eigenvalues (eq. 27, Sec. 5.3)."""
    states = ", ".join(STATE_NAMES)
    lines = ["", f"attitude (eq. 27, states {states}): {VERDICT_WORDS[att.verdict]}"]
    lines += [f"  uncontrollable: {mode.describe()}" for mode in att.uncontrollable_modes]
    lines.append(f"  open-loop eigenvalues:   {_eigs(att.open_loop_eigenvalues)}")
    if att.closed_loop_eigenvalues is not None:
        lines.append(
            f"  closed-loop eigenvalues: {_eigs(att.closed_loop_eigenvalues)}  "
            "(LQR, Q = diag(20,20,0,0,0), R = I)"
        )
    if att.reason:
        lines.append(f"  {att.reason}")
    return lines


def _minima_lines(minima: tuple[RelaxedSolution, ...]) -> list[str]:
    """The other local minima, by power."""
    rows = [
        (
            f"{s.power_w:.4g}",
            s.rotation_rate_rad_s,
            s.radius_m * 1000,
            ", ".join(f"{v:.0f}" for v in s.speeds_rad_s.values()),
        )
        for s in minima
    ]
    headers = ["power W", "rate rad/s", "radius mm", "speeds rad/s"]
    return ["", "other local minima (by power):", table(headers, rows)]


def run_relaxed(args: argparse.Namespace) -> int:
    in_range("--starts", args.starts, 1, MAX_STARTS, hint="e.g. --starts 8")
    in_range("--seed", args.seed, 0, MAX_SEED, hint="e.g. --seed 0")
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
    return EXIT_OK
