"""The report of one failure set: the readable text of ``hoverkit check`` and the JSON object
that ``check`` prints and ``audit`` lists (docs/design.md §8)."""

from __future__ import annotations

import math

from hoverkit.feasibility.audit import AuditCase, failed_label
from hoverkit.feasibility.authority.best_hover import BestHover, gap_scale
from hoverkit.feasibility.authority.grading import RequirementGrade
from hoverkit.feasibility.authority.moment_set import SIGNED_AXES, ControlAuthority
from hoverkit.feasibility.static.verdict import REASON_TEXT, StaticHoverResult
from hoverkit.number_format import fmt
from hoverkit.numerics.linalg import equal_to_round_off

from .render import table


def case_extras(case: AuditCase) -> str:
    """The report lines on tilting, force sets and relaxed hover."""
    lines = []
    t = case.tiltable
    r = case.static
    plural = "s" if len(r.failed) > 1 else ""
    failed = f", rotor{plural} {failed_label(r.failed)} failed" if r.failed else ""
    if case.through_tilt and t is None:
        lines.append(f"{r.vehicle}{failed}: the hover through A' could not be analysed")
    elif t is not None:
        if t.feasible:
            roll, pitch = (math.degrees(a) for a in t.orientation)
            lines.append(
                f"{r.vehicle}{failed}: hovers statically by tilting its units "
                f"(through A'), e.g. at roll {roll:.1f} deg, pitch {pitch:.1f} deg; "
                f"largest unit thrust {fmt(t.max_thrust_n)} N"
            )
            rows = [
                (i, t.thrust[i], math.degrees(a), math.degrees(b)) for i, (a, b) in t.angles.items()
            ]
            lines.append(table(["id", "thrust N", "alpha deg", "beta deg"], rows))
        elif t.status == "infeasible":
            lines.append(
                f"{r.vehicle}{failed}: does NOT hover statically, even tilting its units"
                f" ({t.reason})"
            )
        else:
            lines.append(
                f"{r.vehicle}{failed}: static hover by tilting NOT ANSWERED ({t.status}"
                + (f": {t.reason}" if t.reason else "")
                + ")"
            )
    fs = case.force_sets
    if fs is not None:
        d = fs.to_dict()
        gap = f" (certified within {fmt(d['odl_gap_n'], 2)} N)" if d["odl_gap_n"] else ""
        lines.append(
            f"omnidirectional lift {fmt(d['odl_n'])} N{gap} = "
            f"{fmt(d['odl_over_weight'], 3)} x weight; hover class {d['class']}"
            + (f" ({d['class_reason']})" if d["class_reason"] else "")
        )
        zero = d["moment_zero_axes"]
        if case.authority is None or zero:  # the authority block below says it at the hover
            where = "at hover" if case.hovers else "at the most centred hover within U"
            lines.append(
                f"moment margin {where}, every rotor free within U (held rotors released) "
                f"{fmt(d['free_moment_margin_nm'])} N m"
                + (f"; NO moment authority about {', '.join(zero)}" if zero else "")
            )
        if d["csh"] is not None:
            lines.append(
                f"critically statically hoverable (hovers only by tilting): "
                f"{'yes' if d['csh'] else 'no'}"
            )
        if d["lhi"] is not None:
            lines.append(f"local hoverability index {fmt(d['lhi'])} N m/s")
    r = case.relaxed
    if r is not None:
        if r.feasible:
            lines.append(
                f"relaxed (spinning) hover: {fmt(r.power_w, 3)} W at "
                f"{fmt(r.rotation_rate_rad_s, 3)} rad/s, "
                f"{'stabilizable' if r.stabilizable else 'NOT stabilizable'} "
                "(hoverkit relaxed for details)"
            )
        else:
            lines.append(f"relaxed (spinning) hover: none ({r.reason})")
    if case.authority is not None:
        lines += authority_lines(case.authority)
    if case.grade is not None:
        lines += requirement_lines(case.grade)
    if case.best is not None:
        lines += best_hover_lines(case.best)
    if not case.complete:
        lines.append(f"NOT ANSWERED ({case.status}): {case.message}")
    return "\n".join(lines)


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{fmt(value, 3)} %"


def authority_summary(a: ControlAuthority) -> str:
    """``0.03554 N m (0.747 % of intact, weakest roll- 1.72 rad/s²)``: the moment authority
    in one phrase."""
    pct = a.moment_authority_pct
    rel = "" if pct is None else f"{fmt(pct, 3)} % of intact, "
    accel = a.weakest_axis_rad_s2
    of = "" if accel is None else f" {fmt(accel, 3)} rad/s²"
    return f"{fmt(a.moment_authority_nm)} N m ({rel}weakest {a.weakest_axis}{of})"


def case_headline(case: AuditCase) -> str:
    """The first line of a graded ``check``: the vehicle, the failed rotors and whether it
    hovers and meets the flight requirements (the binding one when it misses them)."""
    r = case.static
    plural = "s" if len(r.failed) > 1 else ""
    failed = f", rotor{plural} {failed_label(r.failed)} failed" if r.failed else ""
    return f"{r.vehicle}{failed}: {grade_phrase(case)}"


def grade_phrase(case: AuditCase) -> str:
    """``hovers statically but misses the flight requirements: roll- acceleration 1.72 rad/s²
    < 4 rad/s² required`` (and the other outcomes) for a graded case."""
    g = case.grade
    where = "statically" + (" by tilting" if case.through_tilt else "")
    if not case.answered:
        return f"static hover NOT ANSWERED ({case.status}), so the flight requirements are not"
    if not case.hovers:
        return "does NOT hover statically, so it cannot meet the flight requirements"
    if g is None or g.status != "ok":
        return f"hovers {where}; the flight requirements could not be graded ({case.message})"
    source = f" ({g.source})" if g.source == "defaults" else ""
    if g.meets_requirements:
        check = g.binding_check
        least = "" if check is None else f"; binding: {check.phrase()}"
        return f"hovers {where} and meets the flight requirements{source}{least}"
    missed = g.missed
    more = f" (and {len(missed) - 1} more)" if len(missed) > 1 else ""
    return f"hovers {where} but misses the flight requirements{source}: {missed[0].phrase()}{more}"


def requirement_lines(g: RequirementGrade) -> list[str]:
    """The flight-requirements block of a report: each requirement's value, the required
    value and the margins, the binding one marked."""
    where = (
        "graded at the best hover below, not the largest-bound-margin hover; "
        if g.hover == "best_hover"
        else ""
    )
    lines = [f"flight requirements ({g.source}; {where}--no-requirements for static hover alone):"]
    if g.status == "not_applicable":
        lines.append("  not met: the case does not hover statically")
        return lines
    if g.status != "ok":
        lines.append("  not graded: the control authority at the hover is unknown")
        return lines
    rows = []
    for c in g.checks:
        rows.append(
            [
                c.name,
                c.value,
                ("<= " if c.at_most else ">= ") + f"{c.required:g}",
                c.unit,
                c.margin,
                f"{100 * c.relative_margin:+.1f} %",
                ("met" if c.met else "MISSED") + (" (binding)" if c.name == g.binding else ""),
            ]
        )
    text = table(["requirement", "value", "required", "unit", "margin", "relative", ""], rows)
    lines += ["  " + line for line in text.splitlines()]
    verdict = "meets them" if g.meets_requirements else "MISSES them"
    lines.append(f"  {verdict}")
    return lines


def best_hover_lines(b: BestHover) -> list[str]:
    """The best-hover block: whether the hover that best meets the flight requirements is the
    largest-bound-margin one, its binding margin beside that hover's, the certificate, and
    (when they differ) its direction and thrusts."""
    if b.status != "ok":
        return [f"best hover for the requirements: not searched ({b.reason})"]
    pct = 100 * b.gap / gap_scale(b.margin)
    how = "certified" if b.certified else "NOT certified, estimated"
    scope = "" if b.every_constant_set else "; over the hovers with no rotor held"
    where = f"{how} within {pct:.2g} % ({b.cells} cells{scope})"
    check = b.grade.binding_check if b.grade is not None else None
    binding = "" if check is None else f"binding {check.phrase()}, "
    if b.coincides:
        return [
            "best hover for the requirements: the largest-bound-margin hover "
            f"({binding}margin {100 * b.margin:+.2f} %; {where})"
        ]
    d = ", ".join(f"{x:.4f}" for x in b.direction)
    held = ",".join(str(i) for i in b.constant_set) or "-"
    thrusts = ", ".join(f"{i}: {fmt(x, 4)}" for i, x in b.u.items())
    verdict = "meets" if b.meets_requirements else "misses"
    return [
        f"best hover for the requirements (not the largest-bound-margin hover): along body "
        f"({d}), tilt {fmt(b.tilt_deg, 3)} deg, {verdict} them; {binding}margin "
        f"{100 * b.margin:+.2f} % against {100 * b.witness_margin:+.2f} % at the "
        f"largest-bound-margin hover; {where}",
        f"  thrusts {thrusts} N; held: {held}",
    ]


def authority_lines(a: ControlAuthority) -> list[str]:
    """The control-authority block of a report: where (the hover), the moment available in
    every direction and per axis and sign (N m, % of intact), the thrust headroom, the flag."""
    held = ", ".join(f"rotor {i} held at {fmt(v)} N" for i, v in a.constant_set.items())
    d = a.direction
    lines = [
        f"control authority at this hover (force along body [{d[0]:+.3f}, {d[1]:+.3f}, "
        f"{d[2]:+.3f}], weight held along it; "
        + (held + ", the others within their" if held else "every rotor within its")
        + " thrust bounds U):"
    ]
    if a.status != "ok":
        lines.append("  none: the weight cannot be held along this direction")
        return lines
    flag = (
        f"  MARGINAL: below {fmt(a.marginal_below_pct, 3)} % of the intact vehicle's"
        if a.marginal
        else ""
    )
    intact = a.intact_moment_authority_nm
    of_intact = "" if intact is None else f" of the intact {fmt(intact)} N m"
    lines.append(
        f"  moment authority (in every direction) {fmt(a.moment_authority_nm)} N m = "
        f"{_pct(a.moment_authority_pct)}{of_intact}{flag}"
    )
    if a.limiting_direction is not None:
        n = a.limiting_direction
        lines.append(
            f"    (least along the moment direction [{n[0]:+.3f}, {n[1]:+.3f}, {n[2]:+.3f}]; "
            "the moment about each axis alone, the other two at zero:)"
        )
    pct = a.axis_pct or {}
    rows = [["N m", *(a.axis_nm[k] for k in SIGNED_AXES)]]
    if a.axis_rad_s2 is not None:
        rows.append(["rad/s² (I α = M)", *(a.axis_rad_s2[k] for k in SIGNED_AXES)])
    rows.append(["% of intact", *(pct.get(k) for k in SIGNED_AXES)])
    table_text = table(["per axis", *SIGNED_AXES], rows, digits=3)
    lines += ["  " + line for line in table_text.splitlines()]
    lines.append(
        f"  thrust headroom at zero moment: {fmt(a.thrust_above_n)} N above the weight "
        f"{fmt(a.weight_n)} N, {fmt(a.thrust_below_n)} N below it"
    )
    if a.gap_nm:
        lines.append(f"  (the moment authority is certified within {fmt(a.gap_nm, 2)} N m)")
    if not a.exact:
        lines.append("  (some unit's set is not convex: these are for its convex hull)")
    return lines


def check_report(r: StaticHoverResult, vehicle) -> str:
    """The readable report of one check: the verdict and its evidence, the ranks and the
    witness (its check and the rotor table)."""
    failed = (
        f", rotor{'s' if len(r.failed) > 1 else ''} {failed_label(r.failed)} failed"
        if r.failed
        else ""
    )
    if r.status == "infeasible":
        lines = [
            f"{r.vehicle}{failed}: does NOT hover statically: "
            f"{REASON_TEXT.get(r.reason, r.reason)} ({r.reason})",
            *_infeasible_evidence(r, vehicle),
        ]
    else:
        lines = _answer_lines(r, failed)
    lines += _witness_lines(r, vehicle)
    return "\n".join(lines)


def _answer_lines(r: StaticHoverResult, failed: str) -> list[str]:
    """The verdict of a check that hovers, or that was not answered (solver error,
    undetermined)."""
    if r.feasible:
        held = ", ".join(f"rotor {i} held at {fmt(v)} N" for i, v in r.constant_set.items())
        d = r.hover_direction
        return [
            f"{r.vehicle}{failed}: hovers statically",
            f"  bound margin {fmt(r.bound_margin_n)} N "
            f"({fmt(100 * r.bound_margin_fraction, 3)} % of the narrowest hover range: "
            "how far the controlled thrusts stay inside H)"
            + (f"; {held} (constant set C)" if held else "; every rotor takes part in control"),
            f"  hover force direction (body) [{d[0]:+.3f}, {d[1]:+.3f}, {d[2]:+.3f}], "
            f"{fmt(r.tilt_deg, 3)} deg from body z",
        ]
    if r.status == "solver_error" and r.reason == "analysis_error":
        return [
            f"{r.vehicle}{failed}: SOLVER ERROR - the static-hover analysis raised "
            f"{r.evidence.get('error', 'an error')}"
        ]
    if r.status == "solver_error" and r.reason == "witness_check_failed":
        return [f"{r.vehicle}{failed}: SOLVER ERROR - the witness failed its check"]
    if r.status == "solver_error":
        detail = r.evidence.get("message") or REASON_TEXT.get(r.reason, r.reason or "")
        return [f"{r.vehicle}{failed}: SOLVER ERROR - {detail}"]
    lines = [
        f"{r.vehicle}{failed}: static hover {r.status.upper()}"
        + (f": {REASON_TEXT.get(r.reason, r.reason)} ({r.reason})" if r.reason else "")
    ]
    note = r.evidence.get("note")
    if note:
        lines.append(f"  evidence: {note}")
    return lines


def _infeasible_evidence(r: StaticHoverResult, vehicle) -> list[str]:
    """Why a check does not hover: the certificate, the forced rotors, the bounds touched, the
    thrust that would be needed and the constant sets tried."""
    lines = []
    ev = r.evidence
    if "farkas_certificate" in ev:
        lines.append(
            "  evidence: no zero-moment input lies within the hover bounds H "
            f"(Farkas certificate y = {[round(x, 4) for x in ev['farkas_certificate']['y']]})"
        )
    for rid, (lo, hi) in ev.get("forced_rotors", {}).items():
        span = f"{fmt(lo)} N" if equal_to_round_off(lo, hi) else f"{fmt(lo)}..{fmt(hi)} N"
        lines.append(
            f"  rotor {rid} is forced to {span} by zero moment, outside its hover "
            f"bounds {fmt(vehicle.rotor(rid).hover[0])}..{fmt(vehicle.rotor(rid).hover[1])} N"
        )
    at_bound = ev.get("rotors_at_bound") or {}
    if at_bound:
        where = ", ".join(
            f"rotor {rid} would sit at its bound {fmt(x)} N" for rid, x in at_bound.items()
        )
        lines.append(
            f"  the best hover only touches the hover bounds: {where} "
            "(a controlled rotor must stay strictly inside H to move both ways)"
        )
    elif "outside_hover_bounds_n" in ev:
        lines.append(
            f"  a hover would need rotors {fmt(ev['outside_hover_bounds_n'])} N "
            "outside their hover bounds H"
        )
    if "thrust_needed_factor" in ev:
        lines.append(
            f"  the largest zero-moment force is {fmt(ev['max_zero_moment_force_n'])} N"
            f" for a weight of {fmt(ev['weight_n'])} N: "
            f"{fmt(ev['thrust_needed_factor'], 3)}x the thrust would be needed"
        )
    if r.reason in ("moment_rank", "no_zero_moment_thrust", "too_few_rotors"):
        lines.append(f"  evidence: {ev.get('note', '')}")
    tried = [a for a in r.attempts if a["constant_set"]]
    if tried:
        why: dict[str, list[str]] = {}
        for a in tried:
            why.setdefault(a["reason"], []).append(
                "{" + ",".join(map(str, a["constant_set"])) + "}"
            )
        lines.append(
            "  holding rotors constant does not help: "
            + "; ".join(
                f"C = {' '.join(v[:6])}{' ...' if len(v) > 6 else ''}: {k}" for k, v in why.items()
            )
        )
    return lines


def _thrust_to_weight(r: StaticHoverResult) -> str:
    """The largest zero-moment thrust with every rotor (constant ones too) within ``H`` over
    ``m g``; a dash and why when no such input exists."""
    if r.thrust_to_weight is None:
        return "- (no zero-moment input has every rotor within H)"
    return fmt(r.thrust_to_weight, 3)


def _witness_lines(r: StaticHoverResult, vehicle) -> list[str]:
    """Thrust-to-weight and ranks, the witness check and the rotor table of the witness."""
    lines = [
        f"  thrust-to-weight (every rotor within H): {_thrust_to_weight(r)}; "
        f"ranks: moment {r.moment_rank}, wrench {r.wrench_rank}"
    ]
    if r.nominal_tilt:
        lines.append("  tiltable units taken at their nominal axes (servos fixed)")
    if r.check is not None:
        c = r.check
        lines.append(
            f"  witness check: bounds {fmt(c.bound_violation_n, 2)} N, |F2 u| "
            f"{fmt(c.moment_residual_nm, 2)} N m, ||F1 u| - m g| {fmt(c.force_error_n, 2)}"
            f" N ({'passed' if c.passed else 'FAILED'}, tolerance 1e-7)"
        )
    if r.u is not None:
        rows = []
        for rid, u in r.u.items():
            rotor = vehicle.rotor(rid)
            role = "constant" if rid in r.constant_set else "controlled"
            lo, hi = rotor.thrust if role == "constant" else rotor.hover
            speed = None
            if rotor.k_f:
                speed = (abs(u) / rotor.k_f) ** 0.5
            rows.append((rid, u, f"{lo:g}..{hi:g}", min(u - lo, hi - u), speed, role))
        lines.append("")
        lines.append(table(["id", "thrust N", "bounds N", "room N", "speed rad/s", "role"], rows))
    return lines
