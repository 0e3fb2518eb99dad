"""``hoverkit allocate``: rotor thrusts for a wanted wrench, what was achieved, what saturated."""

from __future__ import annotations

import argparse
import math

import numpy as np

from hoverkit.alloc.allocation import allocate
from hoverkit.alloc.allocation_data import AXES
from hoverkit.alloc.allocation_result import AllocationResult
from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import exit_code_for
from hoverkit.errors import OptionError
from hoverkit.feasibility.audit import check_case, failed_label
from hoverkit.feasibility.static.verdict import static_hover
from hoverkit.formats.px4_settings import PINV_METHOD, allocation_method
from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.vehicle import Vehicle
from hoverkit.number_format import fmt
from hoverkit.numerics.tolerances import DISPLAY_ZERO_ATOL, SOLVED_RTOL

from .alloc_parser import CRITERION, STATUS_TEXT
from .options import (
    parse_floats,
    vehicle_from_args,
)
from .render import print_json, table
from .requirement_options import given_requirements

#: ``--wrench`` components: |value| <= this [N, N m]; ``--weights``: each in (0, MAX_WEIGHT];
#: ``--regularization``: in (0, MAX_REGULARIZATION]
MAX_WRENCH = 1e12
MAX_WEIGHT = 1e6
MAX_REGULARIZATION = 1.0


def parse_wrench(text: str, weight: float) -> list[float]:
    """``--wrench``: six numbers, or ``hover``."""
    if text.strip().lower() == "hover":
        return [0.0, 0.0, weight, 0.0, 0.0, 0.0]
    values = parse_floats(text, 6, "--wrench")
    for axis, v in zip(AXES, values, strict=True):
        if abs(v) > MAX_WRENCH:
            raise OptionError(
                f"--wrench {text!r}: {axis} {v!r} is beyond +-{MAX_WRENCH:g} N (N m); give a "
                "wrench of a size rotors produce, e.g. --wrench 0,0,25,0,0,0"
            )
    return values


def parse_weights(text: str) -> list[float]:
    """``--weights``: six values, each in (0, :data:`MAX_WEIGHT`]."""
    values = parse_floats(text, 6, "--weights")
    for axis, w in zip(AXES, values, strict=True):
        if not 0 < w <= MAX_WEIGHT:
            raise OptionError(
                f"--weights {text!r}: the {axis} weight {w!r} must be > 0 and <= {MAX_WEIGHT:g}; "
                "e.g. --weights 1,1,1,10,10,10"
            )
    return values


def parse_groups(text: str | None) -> list[list[str]] | None:
    """``'mx,my,mz;fz'`` -> ``[['mx', 'my', 'mz'], ['fz']]``."""
    if text is None:
        return None
    groups = [[t.strip() for t in g.split(",") if t.strip()] for g in text.split(";")]
    if not all(groups):
        raise OptionError(f"--groups {text!r} has an empty group; separate groups with ';'")
    return groups


def case_hover(
    vehicle: Vehicle, requirements: FlightRequirements | None = None
) -> tuple[list[float] | None, np.ndarray | None, str]:
    """The static hover ``hoverkit check`` reports for this vehicle and failure set: its
    wrench ``(F1 u*, 0)`` [N, N m], its thrusts ``u*`` [N] in column order and a label; ``None``
    and ``None`` (with the label saying why) when the case has no static hover or tiltable
    units (their hover is through A', Hamandi et al. eq. 9).  With ``requirements``: the hover
    that best meets them (:mod:`hoverkit.feasibility.authority.best_hover`), which is the
    largest-bound-margin one when the two coincide."""
    if vehicle.tiltable:
        return None, None, "the vehicle has tiltable units: 'hover' is (0, 0, m g) in body axes"
    hover = static_hover(vehicle)
    if not hover.feasible:
        return None, None, f"no static hover ({hover.reason}): 'hover' is (0, 0, m g) in body axes"
    u = np.array([hover.u[rid] for rid in vehicle.ids])
    direction, tilt = hover.hover_direction, hover.tilt_deg
    what = "the static hover of 'hoverkit check'"
    best = None
    if requirements is not None:
        case = check_case(vehicle, relaxed=False, force_sets=False, requirements=requirements)
        best = case.best
    if best is not None and best.status == "ok" and not best.coincides:
        u = np.array([best.u[rid] for rid in vehicle.ids])
        direction, tilt = best.direction, best.tilt_deg
        what = (
            "the hover that best meets the flight requirements (binding margin "
            f"{100 * best.margin:+.2f} % against {100 * best.witness_margin:+.2f} % at the "
            "largest-bound-margin hover of 'hoverkit check')"
        )
    elif best is not None and best.status == "ok":
        what += " (also the hover that best meets the flight requirements)"
    force = vehicle.force_matrix @ u
    d = ", ".join(f"{c:.4f}" for c in direction)
    label = f"{what}: m g = {vehicle.weight:.4g} N along body ({d}), tilt {tilt:.3g} deg"
    return [*map(float, force), 0.0, 0.0, 0.0], u, label


def run_allocate(args: argparse.Namespace) -> int:
    vehicle = vehicle_from_args(args)
    if args.method is None:  # PX4's CA_METHOD 0 is hoverkit's pinv (formats/px4_settings.py)
        args.method = "pinv" if allocation_method(vehicle) == PINV_METHOD else "wls"
    asks_hover = args.wrench.strip().lower() == "hover"
    preferred = args.preferred or ("hover" if asks_hover else "mid")
    hover_wrench = hover_u = None
    label = None
    if asks_hover or preferred == "hover":
        hover_wrench, hover_u, label = case_hover(vehicle, given_requirements(args))
        if preferred == "hover" and hover_u is None:
            if args.preferred == "hover":  # asked for by name: say it cannot be had
                raise OptionError(f"--preferred hover: {vehicle.name} has {label}; use mid")
            preferred = "mid"
    wrench = (
        hover_wrench if asks_hover and hover_wrench else parse_wrench(args.wrench, vehicle.weight)
    )
    options = {"method": args.method, "solver": args.solver}
    if preferred == "hover" and args.method in ("wls", "direct"):
        options["preferred"] = hover_u
    if args.weights:
        options["weights"] = parse_weights(args.weights)
    if args.regularization is not None:
        options["regularization"] = in_range(
            "--regularization",
            args.regularization,
            0.0,
            MAX_REGULARIZATION,
            low_open=True,
            hint="e.g. --regularization 1e-6",
        )
    groups = parse_groups(args.groups)
    if groups is not None:
        if args.method != "priority":
            raise OptionError("--groups applies to --method priority only")
        options["groups"] = groups
    result = allocate(vehicle, wrench, **options)
    code = exit_code_for(result.status)
    sources = {
        "wanted_source": label if asks_hover else "--wrench",
        "preferred_source": "hover" if "preferred" in options else "mid",
    }
    if args.json:
        print_json({**result_record(result, vehicle), **sources})
        return code
    print(report(result, vehicle))
    if asks_hover:
        print(f"\nwanted: {label}")
    if "preferred" in options:
        print("preferred input: the static hover's thrusts (--preferred hover)")
    return code


def result_record(result: AllocationResult, vehicle) -> dict:
    """The JSON object of ``hoverkit allocate --json``: the result's own
    :meth:`~hoverkit.results.Result.to_dict`, with each rotor's fraction of its range
    (after ``at_upper``) and, for tiltable units, their angles in degrees."""
    base = result.to_dict()
    record = {}
    for key, value in base.items():
        record[key] = value
        if key == "at_upper":
            record["fraction_of_range"] = {
                str(r.id): _fraction(result.u[r.id], *r.thrust) for r in vehicle.rotors
            }
    if result.tilt is not None:
        record["tilt_deg"] = {
            str(rid): [math.degrees(a), math.degrees(b)] for rid, (a, b) in result.tilt.items()
        }
    return record


def _fraction(u: float, lo: float, hi: float) -> float:
    return (u - lo) / (hi - lo) if hi > lo else 0.0


def _direction(vec) -> str:
    """A wrench direction as text: an axis name, or its nonzero components."""
    v = np.asarray(vec)
    k = int(np.argmax(np.abs(v)))
    if abs(abs(v[k]) - 1) < SOLVED_RTOL:
        return ("-" if v[k] < 0 else "") + AXES[k]
    parts = [f"{c:+.3f} {AXES[i]}" for i, c in enumerate(v) if abs(c) > 5e-4]
    return "(" + " ".join(parts) + ")"


def report(result: AllocationResult, vehicle) -> str:
    """The readable report of ``hoverkit allocate``."""
    failed = f", rotor(s) {failed_label(result.failed)} failed" if result.failed else ""
    lines = [
        f"{result.vehicle}{failed}: {CRITERION[result.method]}",
        f"status: {result.status} -- {STATUS_TEXT[result.status]}",
    ]
    if result.scale is not None:
        lines.append(f"achieved fraction of the wanted wrench: {result.scale:.4g}")
    if result.unreachable:
        dirs = ", ".join(_direction(v) for v in result.unreachable)
        lines.append(
            f"these rotors produce a {result.rank}-dimensional set of wrenches; never reachable: "
            f"{dirs}"
        )
        outside = float(np.linalg.norm(np.array(result.unreachable) @ result.wanted))
        if outside > DISPLAY_ZERO_ATOL:
            lines.append(f"  (the wanted wrench's component there: {outside:.4g})")
    if result.status in ("saturated", "unreachable") and result.method == "wls":
        lines.append(
            "  hint: --method priority keeps the moment exact first, then the force along z"
        )
    if result.message:
        lines.append(result.message)
    if result.status == "solver_error":
        return "\n".join(lines)
    lines.append("")
    low, high = set(result.at_lower), set(result.at_upper)
    header = ["rotor", "thrust N", "range N", "% of range", "bound"]
    tilt = result.tilt
    if tilt is not None:
        header[2:2] = ["alpha deg", "beta deg"]
    rows = []
    for r in vehicle.rotors:
        u = result.u[r.id]
        mark = "LOWER" if r.id in low else "UPPER" if r.id in high else ""
        row = [
            r.id,
            f"{u:.4f}",
            f"{r.thrust[0]:g}..{r.thrust[1]:g}",
            f"{100 * _fraction(u, *r.thrust):.1f}",
            mark,
        ]
        if tilt is not None:
            a, b = tilt[r.id]
            row[2:2] = [f"{math.degrees(a):.2f}", f"{math.degrees(b):.2f}"]
        rows.append(row)
    lines.append(table(header, rows))
    lines.append("")
    units = ["N"] * 3 + ["N m"] * 3
    wrows = [
        (
            axis,
            unit,
            fmt(float(result.wanted[k])),
            fmt(_tidy(result.achieved[k])),
            fmt(_tidy(result.unallocated[k])),
        )
        for k, (axis, unit) in enumerate(zip(AXES, units, strict=True))
    ]
    lines.append(table(["axis", "unit", "wanted", "achieved", "unallocated"], wrows))
    lines.append("")
    sat = ",".join(map(str, result.saturated)) or "none"
    lines.append(f"saturated rotors: {sat}")
    if result.kkt_residual is not None:
        lines.append(f"optimality (KKT residual): {result.kkt_residual:.1e} N")
    return "\n".join(lines)


def _tidy(x: float) -> float:
    return 0.0 if abs(x) < DISPLAY_ZERO_ATOL else float(x)
