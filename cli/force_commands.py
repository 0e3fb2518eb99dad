"""``hoverkit odl VEHICLE``: the zero-moment force set, hover class, moment margin, CSH, LHI."""

from __future__ import annotations

import argparse
import math

import numpy as np

from hoverkit.cli.exit_codes import EXIT_OK, exit_code_for
from hoverkit.feasibility.audit import AuditCase, check_case, failed_label, intact_authority
from hoverkit.feasibility.authority.classes import force_set_summary
from hoverkit.number_format import fmt

from .hover_report import authority_lines
from .options import vehicle_from_args
from .render import print_json

#: What the ``odl`` report's hover is, by its JSON ``hover_source``.
HOVER_SOURCES = {
    "static_hover": "the static hover of hoverkit check (its witness and constant set)",
    "tiltable_hover": "the static hover through A' of hoverkit check (its witness)",
    "most_centred": "no static hover: the most centred zero-moment hover input within U",
    "body_z": "no static hover through A': body z",
}
BOUND_NAMES = {"thrust": "thrust bounds U", "hover": "hover bounds H"}


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def _exit_code(s) -> int:
    """3 when a part of the summary was not answered (a tiltable hover that is
    ``undetermined`` or a ``solver_error``), else 0 (docs/design.md §8)."""
    th = s.tiltable_hover
    return EXIT_OK if th is None else exit_code_for(th.status)


def case_hover(args: argparse.Namespace, v) -> tuple[AuditCase, str]:
    """The case's static hover, the one ``hoverkit check`` reports (with its control authority
    relative to the intact vehicle's), and which hover the report shows (a
    :data:`HOVER_SOURCES` key)."""
    intact = None
    if v.failed:
        intact = intact_authority(vehicle_from_args(args, apply_failed=False))
    case = check_case(v, relaxed=False, force_sets=False, intact=intact)
    if v.tiltable:
        return case, "tiltable_hover" if case.hovers else "body_z"
    return case, "static_hover" if case.hovers else "most_centred"


def summary_at_hover(v, case: AuditCase, source: str, *, bounds: str = "thrust", lhi: bool = True):
    """:func:`force_set_summary` at the case's hover (its static witness, or its hover through
    A'), so that ``odl`` and ``plot --kind force-set`` show the hover ``check`` reports."""
    hover_u = hover_direction = None
    if source == "static_hover":
        hover_u = np.array([case.static.u[i] for i in v.ids])
    elif source == "tiltable_hover":
        hover_direction = case.tiltable.direction
    return force_set_summary(
        v, hover_u=hover_u, hover_direction=hover_direction, bounds=bounds, lhi=lhi
    )


def run_odl(args: argparse.Namespace) -> int:
    """``hoverkit odl``: the force set, class and moment margin at the hover of ``check``."""
    v = vehicle_from_args(args)
    case, source = case_hover(args, v)
    s = summary_at_hover(v, case, source, bounds=args.bounds, lhi=not args.no_lhi)
    code = _exit_code(s)
    authority = case.authority
    if args.json:
        print_json(
            {
                "vehicle": v.name,
                "failed": sorted(v.failed),
                "bounds": args.bounds,
                "weight_n": v.weight,
                **s.to_dict(),
                "hover_source": source,
                "marginal": case.marginal,
                "control_authority": None if authority is None else authority.to_dict(),
            }
        )
        return code
    print("\n".join(_odl_lines(args, v, s, source, authority)))
    return code


def _odl_lines(args, v, s, source, authority) -> list[str]:
    """The text report of ``hoverkit odl``: class, ODL, moment margin, tiltable hover, CSH, LHI
    and the control authority."""
    failed = f" with rotor(s) {failed_label(v.failed)} failed" if v.failed else ""
    cls = s.hover_class
    lines = [
        f"{v.name}{failed}: class {cls.hover_class} within the {BOUND_NAMES[args.bounds]} -- "
        f"{cls.reason}",
        f"  hover shown: {HOVER_SOURCES[source]}",
    ]
    gap = f"; certified to {fmt(s.odl_gap_n, 2)} N" if s.odl_gap_n > 0 else ""
    lines.append(
        f"  omnidirectional lift (ODL)  {fmt(s.odl_n)} N = {fmt(s.odl_over_weight)} x "
        f"the weight {fmt(v.weight)} N{gap}"
    )
    lines.append("    (the largest force the vehicle can push in every direction at zero moment)")
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(s.hover_direction[2])))))
    lines.append(
        f"  moment margin, all free     {fmt(s.free_moment_margin_nm)} N m (every rotor free "
        f"within the {BOUND_NAMES[args.bounds]}, none held; Hamandi's margin, decides the class),"
        f" hover thrust along body {_vec(s.hover_direction)}, "
        f"{fmt(tilt, 3)} deg from body z"
    )
    if s.moment_zero_axes:
        lines.append(f"    no moment authority about body axis {', '.join(s.moment_zero_axes)}")
    lines += _tiltable_lines(s)
    if not s.exact:
        lines.append("  note: some unit's set is not convex; the numbers are for its convex hull")
    if authority is not None:
        lines += ["  " + line for line in authority_lines(authority)]
    return lines


def _tiltable_lines(s) -> list[str]:
    """The tiltable hover through A', CSH and LHI lines of the ``odl`` report (if any)."""
    lines = []
    if s.tiltable_hover is not None:
        th = s.tiltable_hover
        if th.feasible:
            roll, pitch = th.orientation
            lines.append(
                f"  static hover through A'     yes, at roll {math.degrees(roll):.1f} deg,"
                f" pitch {math.degrees(pitch):.1f} deg; largest unit thrust "
                f"{fmt(th.max_thrust_n)} N"
            )
        elif th.status == "infeasible":
            lines.append(f"  static hover through A'     no: {th.reason}")
        else:
            lines.append(f"  static hover through A'     NOT ANSWERED ({th.status}): {th.reason}")
    if s.csh is not None:
        text = (
            "yes: it hovers only by tilting (servos stuck at the hover angles: no hover)"
            if s.csh
            else "no"
        )
        lines.append(f"  critically statically hoverable (CSH)  {text}")
    if s.lhi_nm_s is not None:
        lines.append(
            f"  local hoverability index    {fmt(s.lhi_nm_s)} N m/s at the hover "
            "(moment rate reachable in every direction)"
        )
    return lines
