"""``hoverkit check`` (one failure set) and ``hoverkit audit`` (every failure set up to K): the
arguments, the runs and the audit table; one case's report is in :mod:`.hover_report`."""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from collections.abc import Callable
from typing import Any

from hoverkit.arguments import in_range
from hoverkit.errors import OptionError
from hoverkit.feasibility.assumption_effects import assumption_effects, assumption_lines
from hoverkit.feasibility.audit import (
    AuditCase,
    AuditInterrupted,
    AuditResult,
    audit,
    check_case,
    failed_label,
    intact_authority,
)
from hoverkit.feasibility.authority.moment_set import SIGNED_AXES
from hoverkit.feasibility.static.verdict import REASON_TEXT, StaticHoverResult
from hoverkit.number_format import fmt
from hoverkit.numerics.linalg import equal_to_round_off
from hoverkit.numerics.tolerances import WORST_TIE_RTOL

from .exit_codes import EXIT_OK, EXIT_REQUIREMENT, EXIT_SIGINT, EXIT_UNANSWERED, exit_code_for
from .hover_report import (
    authority_summary,
    case_extras,
    case_headline,
    check_report,
)
from .options import (
    jobs_from_args,
    marginal_below,
    vehicle_from_args,
)
from .progress import Progress
from .render import markdown_table, print_json, table, write_whole
from .requirement_options import requirements_from_args
from .sim_parser import closed_loop_option_given


def run_check(args: argparse.Namespace) -> int:
    """``hoverkit check``: exit 0 when answered, 3 when the case could not be answered (a solver
    error or an undetermined hover; the report is printed whole all the same)."""
    pct = marginal_below(args)
    requirements = requirements_from_args(args)
    vehicle = vehicle_from_args(args)
    intact = None
    if vehicle.failed:  # the reference of the authority's percentages
        intact = intact_authority(vehicle_from_args(args, apply_failed=False), solver=args.solver)
    case = check_case(
        vehicle,
        solver=args.solver,
        relaxed=not args.no_relaxed,
        intact=intact,
        marginal_below_pct=pct,
        requirements=requirements,
    )
    code = exit_code_for(case.status)
    effects = assumption_effects(vehicle, grade=case.grade, solver=args.solver)
    if args.json:
        record = case.to_dict()
        if vehicle.assumptions:
            record["assumptions"] = effects
        print_json(record)
    else:
        # graded: a hover's first line says whether it meets the flight requirements
        headline = case_headline(case) if case.grade is not None and case.hovers else None
        extra = case_extras(case)
        if case.through_tilt:  # the verdict is the tilting one; the fixed-servo one after
            if headline:
                print(headline)
            print(extra)
            print("\nwith the servos fixed at their nominal angles:")
            report = check_report(case.static, vehicle)
            print("\n".join("  " + line for line in report.splitlines()))
        else:
            report = check_report(case.static, vehicle).splitlines()
            if headline:  # it replaces the verdict line "...: hovers statically"
                report[0] = headline
            print("\n".join(report))
            if extra:
                print("\n" + extra)
        if effects:
            print("\n" + "\n".join(assumption_lines(effects)))
    if code == EXIT_UNANSWERED:
        print(f"hoverkit check: could not be answered: {case.message}", file=sys.stderr)
    return code


def case_row(case: AuditCase) -> list:
    """One row of the audit table (:data:`HEADER`); a case that could not be answered has its
    message in the reason column."""
    s = case.static
    constant = ",".join(f"{i}" for i in s.constant_set) or "-"
    if case.through_tilt:  # tiltable units: the verdict is the one through A'
        t = case.tiltable
        tilt = None
        if t is not None and t.direction is not None:
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(t.direction[2])))))
        return [
            failed_label(case.failed),
            case.verdict,
            None,
            None,
            None,
            "-",
            tilt,
            *_authority_cells(case),
            None if case.force_sets is None else case.force_sets.odl_n,
            _class_cell(case),
            _relaxed_cell(case),
            case.message if not case.complete else ("" if t.feasible else t.reason),
        ]
    return [
        failed_label(case.failed),
        case.verdict,
        s.bound_margin_n,
        None if s.bound_margin_fraction is None else 100 * s.bound_margin_fraction,
        s.thrust_to_weight,
        constant,
        s.tilt_deg,
        *_authority_cells(case),
        None if case.force_sets is None else case.force_sets.odl_n,
        _class_cell(case),
        _relaxed_cell(case),
        case.message if not case.complete else _reason_cell(s),
    ]


def _authority_cells(case: AuditCase) -> list:
    """``authority N m``, ``authority %``, ``weakest``, ``weakest rad/s2`` and ``flag``
    (``marginal``)."""
    a = case.authority
    if a is None:
        return [None, None, "-", None, ""]
    return [
        a.moment_authority_nm,
        a.moment_authority_pct,
        a.weakest_axis or "-",
        a.weakest_axis_rad_s2,
        _flag(case),
    ]


def requirement_cell(case: AuditCase) -> str:
    """``meets``, ``MISSES roll- accel 1.72 < 4 rad/s²`` (the binding requirement missed) or
    ``-`` (no static hover, or not graded)."""
    g = case.grade
    if g is None or not case.hovers or g.status != "ok":
        return "-"
    if g.meets_requirements:
        return "meets"
    return "MISSES " + g.missed[0].phrase().replace(" acceleration", " accel").replace(
        " required", ""
    )


def _flag(case: AuditCase) -> str:
    return "marginal" if case.marginal else ""


#: Marks a hover class given to a case that does not hover statically (see the table's note).
CLASS_WITHOUT_HOVER = "*"


def _class_cell(case: AuditCase) -> str:
    """The hover class; marked when the case does not hover statically (the class is Hamandi's
    within U, the verdict needs H strictly)."""
    if case.force_sets is None:
        return ""
    name = case.force_sets.hover_class.hover_class
    if case.answered and not case.hovers and name != "none":
        return name + CLASS_WITHOUT_HOVER
    return name


def _axis_name(axis: str) -> str:
    """``roll+`` -> ``roll_pos`` (snake_case for CSV headers)."""
    return axis[:-1] + ("_pos" if axis.endswith("+") else "_neg")


def _ids_cell(ids) -> str:
    return " ".join(str(i) for i in sorted(ids))


def csv_columns() -> list[tuple[str, Callable[[str, AuditCase], Any]]]:
    """The audit CSV, one column per quantity: ``(header, cell(vehicle, case))``.

    Headers are snake_case with the unit (``_n``, ``_nm``, ``_pct``, ``_deg``, ``_w``,
    ``_rad_s``); a missing value is an empty cell, so every quantity column holds numbers only
    and the CSVs of several audits (the ``vehicle`` column tells them apart) concatenate into
    one table with numeric columns.
    """

    def static(case):
        return case.static if case.static.feasible else None

    def authority(case):
        a = case.authority
        return a if a is not None and a.status == "ok" else None

    def relaxed(case):
        r = case.relaxed
        return r if r is not None and r.feasible and not case.hovers else None

    def pct(fraction):
        return None if fraction is None else 100 * fraction

    columns = [
        ("vehicle", lambda name, c: name),
        ("failed", lambda name, c: _ids_cell(c.failed)),
        ("verdict", lambda name, c: c.verdict),
        ("bound_margin_n", lambda name, c: c.static.bound_margin_n),
        ("bound_margin_pct", lambda name, c: pct(c.static.bound_margin_fraction)),
        ("thrust_to_weight", lambda name, c: c.static.thrust_to_weight),
        ("constant_set", lambda name, c: _ids_cell(c.static.constant_set or {})),
        ("tilt_deg", lambda name, c: static(c) and static(c).tilt_deg),
        ("moment_authority_nm", lambda name, c: authority(c) and authority(c).moment_authority_nm),
        (
            "moment_authority_pct",
            lambda name, c: authority(c) and authority(c).moment_authority_pct,
        ),
        ("weakest_axis", lambda name, c: authority(c) and authority(c).weakest_axis),
        (
            "weakest_axis_rad_s2",
            lambda name, c: authority(c) and authority(c).weakest_axis_rad_s2,
        ),
        ("marginal", lambda name, c: c.marginal),
        ("odl_n", lambda name, c: None if c.force_sets is None else c.force_sets.odl_n),
        ("hover_class", lambda name, c: _class_cell(c)),
        ("relaxed_power_w", lambda name, c: relaxed(c) and relaxed(c).power_w),
        ("relaxed_rate_rad_s", lambda name, c: relaxed(c) and relaxed(c).rotation_rate_rad_s),
        ("reason", lambda name, c: c.message if not c.complete else _reason_cell(c.static)),
    ]
    for axis in SIGNED_AXES:
        columns.append(
            (
                f"{_axis_name(axis)}_nm",
                lambda n, c, k=axis: authority(c) and authority(c).axis_nm[k],
            )
        )
    for axis in SIGNED_AXES:
        columns.append(
            (
                f"{_axis_name(axis)}_pct",
                lambda n, c, k=axis: authority(c) and (authority(c).axis_pct or {}).get(k),
            )
        )
    columns += [
        ("thrust_above_n", lambda name, c: authority(c) and authority(c).thrust_above_n),
        ("thrust_below_n", lambda name, c: authority(c) and authority(c).thrust_below_n),
    ]
    for axis in SIGNED_AXES:
        columns.append(
            (
                f"{_axis_name(axis)}_rad_s2",
                lambda n, c, k=axis: authority(c) and (authority(c).axis_rad_s2 or {}).get(k),
            )
        )

    def graded(case):
        g = case.grade
        return g if g is not None and g.status == "ok" else None

    columns += [
        ("meets_requirements", lambda name, c: c.meets_requirements),
        ("binding_requirement", lambda name, c: graded(c) and graded(c).binding),
        (
            "binding_relative_margin",
            lambda name, c: graded(c) and graded(c).binding_relative_margin,
        ),
    ]
    return columns


def csv_text(result) -> str:
    """The audit as CSV (:func:`csv_columns`); empty cells for missing values."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    columns = csv_columns()
    writer.writerow([name for name, _ in columns])
    for case in result.cases:
        writer.writerow([_csv_cell(cell(result.vehicle, case)) for _, cell in columns])
    return buf.getvalue()


def _csv_cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return value


def _relaxed_cell(case: AuditCase) -> str:
    """``power W @ rate rad/s`` of the relaxed hover, ``no`` / ``n/a`` / ``-``."""
    r = case.relaxed
    if case.hovers or r is None:
        return "-"
    if r.feasible:
        stab = "" if r.stabilizable else " (not stabilizable)"
        return f"{r.power_w:.1f} W @ {r.rotation_rate_rad_s:.1f} rad/s{stab}"
    return "n/a" if r.status == "not_applicable" else "no"


def _reason_cell(s: StaticHoverResult) -> str:
    if not s.reason:
        return ""
    forced = s.evidence.get("forced_rotors", {})
    if forced:
        return (
            s.reason
            + ": "
            + ", ".join(
                f"rotor {i} forced to {fmt(v[0])}"
                + ("" if equal_to_round_off(v[0], v[1]) else f"..{fmt(v[1])}")
                + " N"
                for i, v in forced.items()
            )
        )
    return s.reason


HEADER = [
    "failed",
    "verdict",
    "bound margin N",
    "bound margin %",
    "T/W",
    "C",
    "tilt deg",
    "authority N m",
    "authority %",
    "weakest",
    "weakest rad/s2",
    "flag",
    "ODL N",
    "class",
    "relaxed hover",
    "reason",
]


def audit_sizes(args: argparse.Namespace, name: str, rotors: int) -> int:
    """The largest failure set to audit: ``--max-failures`` (default 1, 0 for a single rotor),
    raised to ``--require-tolerance`` so that the requirement is checked, not assumed."""
    if args.max_failures is not None and args.max_failures >= rotors:
        raise OptionError(
            f"--max-failures {args.max_failures}: {name} has only "
            f"{rotors} rotors; give at most {rotors - 1}"
        )
    k = args.max_failures if args.max_failures is not None else min(1, rotors - 1)
    required = args.require_tolerance
    if required is not None:
        in_range("--require-tolerance", required, 0, None, hint="e.g. --require-tolerance 1")
        if required >= rotors:
            raise OptionError(
                f"--require-tolerance {required}: {name} has only {rotors} rotors and cannot"
                f" hover with all of them failed; give at most {rotors - 1}"
            )
        k = max(k, required)
    return k


def run_audit(args: argparse.Namespace) -> int:
    """``hoverkit audit``: exit 0 when answered, 1 when ``--require-tolerance`` fails, 3 when
    some case could not be answered (the table or JSON is printed whole all the same)."""
    if args.max_failures is not None:
        in_range("--max-failures", args.max_failures, 0, None, hint="e.g. --max-failures 1")
    jobs = jobs_from_args(args, "audit")
    pct = marginal_below(args)
    requirements = requirements_from_args(args)
    vehicle = vehicle_from_args(args, apply_failed=False)
    if getattr(args, "degraded_all", None) is not None:
        return run_degraded_audit(args, vehicle, requirements, pct)
    max_failures = audit_sizes(args, vehicle.name, vehicle.n)
    bar = Progress("hoverkit audit", quiet=args.quiet)
    interrupted = None
    try:
        result = audit(
            vehicle,
            max_failures=max_failures,
            jobs=jobs,
            solver=args.solver,
            relaxed=not args.no_relaxed,
            force_sets=not args.no_force_sets,
            progress=bar,
            marginal_below_pct=pct,
            requirements=requirements,
        )
    except AuditInterrupted as exc:  # Ctrl-C: print what finished, marked partial
        interrupted, result = exc, exc.partial
    finally:
        bar.close()
    closed = None
    if interrupted is None and (
        getattr(args, "closed_loop", False) or closed_loop_option_given(args) is not None
    ):
        from .sim_commands import closed_loop_for  # the simulator: imported only when asked

        closed = closed_loop_for(args, vehicle, jobs)
    print_audit(args, result, closed, effects=audit_assumptions(vehicle, result, args.solver))
    if interrupted is not None:
        print(
            f"hoverkit audit: interrupted: {len(result.cases)} of "
            f"{len(result.cases) + len(result.not_run)} cases finished (printed, marked partial)",
            file=sys.stderr,
        )
        return EXIT_SIGINT
    unanswered = result.unanswered
    if unanswered:
        first = unanswered[0]
        print(
            f"hoverkit audit: {len(unanswered)} of {len(result.cases)} cases could not be "
            f"answered (failed {failed_label(first.failed)}: {first.message}"
            + (", ..." if len(unanswered) > 1 else "")
            + ")",
            file=sys.stderr,
        )
        return EXIT_UNANSWERED
    if args.require_tolerance is not None and result.tolerates_failures < args.require_tolerance:
        missing = [
            (f, c) for f, c in result.missing_requirements() if len(f) <= args.require_tolerance
        ]
        why = ""
        if missing and result.static_tolerates_failures >= args.require_tolerance:
            f, c = missing[0]
            why = (
                f": every set hovers, but {len(missing)} miss the flight requirements"
                f"{_source(result)} (failed {failed_label(f)}: {c.grade.missed[0].phrase()})"
            )
        elif missing:
            f, c = missing[0]
            why = (
                f"; {len(missing)} more hover but miss the flight requirements{_source(result)}"
                f" (failed {failed_label(f)}: {c.grade.missed[0].phrase()})"
            )
        print(
            f"hoverkit audit: {result.vehicle} tolerates {result.tolerates_failures} failure(s),"
            f" fewer than the required {args.require_tolerance}{why}",
            file=sys.stderr,
        )
        return EXIT_REQUIREMENT
    return EXIT_OK


def run_degraded_audit(args: argparse.Namespace, vehicle, requirements, pct: float) -> int:
    """``audit --degraded-all F``: the intact vehicle, then each rotor in turn at ``F`` of its
    thrust (``model/degraded.py``), one row each; exit 3 when a case is unanswered."""
    from hoverkit.model.degraded import degraded

    f = args.degraded_all
    for flag, given in (
        ("--max-failures", args.max_failures is not None),
        ("--require-tolerance", args.require_tolerance is not None),
        ("--csv", args.csv),
        ("--closed-loop", getattr(args, "closed_loop", False)),
    ):
        if given:
            raise OptionError(f"{flag} applies to failure sets; drop it or --degraded-all")
    variants = [((), vehicle)]
    variants += [((r.id,), degraded(vehicle, {r.id: f})) for r in vehicle.rotors]
    intact = intact_authority(vehicle, solver=args.solver)
    cases = []
    for ids, v in variants:
        case = check_case(
            v,
            solver=args.solver,
            relaxed=not args.no_relaxed,
            intact=intact,
            marginal_below_pct=pct,
            requirements=requirements,
        )
        cases.append((ids, case))
    singles = [c for ids, c in cases if ids]
    hovering = [c for c in singles if c.hovers]
    unanswered = [(ids, c) for ids, c in cases if not c.complete]
    graded = [(ids, c) for ids, c in cases if ids and c.hovers and c.authority is not None]
    least = None
    if graded:  # the lowest rotor id among those tied to the solvers' accuracy with the least
        low = min(c.authority.moment_authority_nm for _, c in graded)
        least = next(
            (ids, c)
            for ids, c in graded
            if equal_to_round_off(c.authority.moment_authority_nm, low, WORST_TIE_RTOL)
        )
    if args.json:
        print_json(
            {
                "vehicle": vehicle.name,
                "degraded_all": f,
                "hovers_all": len(hovering) == len(singles),
                "hovering": len(hovering),
                "of": len(singles),
                "least_authority_rotor": None if least is None else least[0][0],
                "cases": [
                    {"degraded": {str(i): f for i in ids}, **c.to_dict()} for ids, c in cases
                ],
                "unanswered_cases": [
                    {"degraded": {str(i): f for i in ids}, "message": c.message}
                    for ids, c in unanswered
                ],
            }
        )
    else:
        rows = []
        for ids, c in cases:
            row = case_row(c)
            row[0] = "none" if not ids else f"{ids[0]} at {100 * f:g} %"
            rows.append(row)
        header = ["degraded", *HEADER[1:]]
        text = markdown_table(header, rows) if args.markdown else table(header, rows)
        print(
            f"{vehicle.name}: every single partial failure, each rotor at {100 * f:g} % of its "
            f"thrust ({len(singles)} cases and the intact vehicle)\n"
        )
        print(text)
        print(
            f"\n{len(hovering)} of {len(singles)} partial failures hover statically"
            + (
                ""
                if least is None
                else f"; the least moment authority with rotor {least[0][0]} at {100 * f:g} %: "
                f"{fmt(least[1].authority.moment_authority_nm, 4)} N m"
            )
        )
    if unanswered:
        ids, c = unanswered[0]
        print(
            f"hoverkit audit: {len(unanswered)} of {len(cases)} cases could not be answered "
            f"(rotor {ids[0] if ids else 'none'}: {c.message})",
            file=sys.stderr,
        )
        return EXIT_UNANSWERED
    return EXIT_OK


def audit_assumptions(vehicle, result: AuditResult, solver: str) -> list[dict]:
    """The import's defaults with their effect on the audit's worst case (the requirement worst
    case when graded): ``feasibility.assumption_effects``."""
    if not vehicle.assumptions:
        return []
    worst = result.requirement_worst_case or result.worst_case
    failed = worst.failed if worst is not None else ()
    grade = worst.grade if worst is not None else None
    return assumption_effects(vehicle, failed=failed, grade=grade, solver=solver)


def print_audit(args: argparse.Namespace, result: AuditResult, closed=None, *, effects=()) -> None:
    """The audit on stdout: JSON, CSV, or the table and its summary (Markdown: a table and a
    list), then the import's defaults and their effect (``effects``); an interrupted audit's
    output says it is partial."""
    if args.json:
        record = result.to_dict()
        if effects:
            record["assumptions"] = list(effects)
        if closed is not None:
            from .sim_commands import closed_loop_json

            record = closed_loop_json(record, closed)
        print_json(record)
        return
    if args.csv:
        text = csv_text(result)
        if closed is not None:
            from .sim_commands import closed_loop_csv

            text = closed_loop_csv(text, closed)
        write_whole(text)
        return
    rows = [case_row(c) for c in result.cases]
    header = HEADER
    if result.requirements is not None:  # graded: whether each hover meets them
        at = HEADER.index("reason")
        header = [*HEADER[:at], "requirements", *HEADER[at:]]
        rows = [
            [*row[:at], requirement_cell(c), *row[at:]]
            for row, c in zip(rows, result.cases, strict=True)
        ]
    text = markdown_table(header, rows) if args.markdown else table(header, rows)
    due = len(result.cases) + len(result.not_run)
    partial = "" if result.complete else f"; PARTIAL: interrupted, {len(result.cases)} of {due}"
    if result.requirements is not None:
        print(audit_headline(result) + ("" if result.complete else " (PARTIAL: interrupted)"))
    print(
        f"{result.vehicle}: static hover with every failure set of up to "
        f"{result.max_failures} rotor{'s' if result.max_failures != 1 else ''} "
        f"({due} cases{partial})\n"
    )
    print(text)
    notes = []
    if any(_class_cell(c).endswith(CLASS_WITHOUT_HOVER) for c in result.cases):
        notes.append(
            f"{CLASS_WITHOUT_HOVER} hover class (Hamandi et al.) within the thrust bounds U "
            "of a case that does not hover statically: the verdict needs the controlled rotors "
            "strictly inside H (see the reason)"
        )
    summary = audit_summary(result)
    summary = "\n".join([summary, *assumption_lines(list(effects))])
    if args.markdown:  # a list: one item per line of the summary, indented lines nested
        print()
        print(markdown_list([*notes, *summary.splitlines()]))
        if closed is not None:
            from .sim_commands import closed_loop_text

            print()
            print(closed_loop_text(closed, markdown=True))
        return
    for line in notes:
        print(line)
    print()
    print(summary)
    if closed is not None:
        from .sim_commands import closed_loop_text

        print()
        print(closed_loop_text(closed))


def markdown_list(lines: list[str]) -> str:
    """Summary lines as a Markdown list: a line indented by two spaces is an item of the
    line before it."""
    return "\n".join(
        f"  - {line.strip()}" if line.startswith("  ") else f"- {line}" for line in lines
    )


def _worst_text(case: AuditCase) -> str:
    """How a named case hovers: its moment authority first (then the bound margin), or why it
    does not."""
    authority = (
        f"moment authority {authority_summary(case.authority)}"
        if case.authority is not None
        else "moment authority unknown"
    )
    if case.through_tilt:
        if not case.hovers:
            return f"no static hover ({case.tiltable.reason})" + _relaxed_note(case)
        fs = case.force_sets
        odl = f", ODL {fmt(fs.odl_n)} N" if fs is not None else ""
        return f"hovers by tilting, {authority}{odl}"
    if case.static.feasible:
        return f"{authority}, bound margin {fmt(case.static.bound_margin_n)} N"
    return f"no static hover ({case.static.reason})" + _relaxed_note(case)


def _relaxed_note(case: AuditCase) -> str:
    if case.verdict == "relaxed":
        return ", a relaxed (spinning) hover only"
    return ", no relaxed hover either" if case.relaxed is not None else ""


def authority_text(result: AuditResult) -> list[str]:
    """The summary's lines on control authority: the least of the hovering failure cases and
    the marginal ones."""
    least = result.least_authority_case
    if least is None or least.authority is None:
        return []
    lines = []
    if least is not result.worst_case:
        lines.append(
            f"least moment authority of a hovering case: failed {failed_label(least.failed)}, "
            + authority_summary(least.authority)
        )
    hovering = [c for c in result.cases if c.failed and c.hovers]
    marginal = [c for c in hovering if c.marginal]
    intact = least.authority.intact_moment_authority_nm
    of = "" if intact is None else f" {fmt(intact)} N m"
    listed = ", ".join(failed_label(c.failed) for c in marginal[:12])
    more = ", ..." if len(marginal) > 12 else ""
    lines.append(
        f"marginal (moment authority below {fmt(result.marginal_below_pct, 3)} % of the intact "
        f"vehicle's{of}): {len(marginal)} of {len(hovering)} hovering failure cases"
        + (f": failed {listed}{more}" if marginal else "")
    )
    return lines


def _source(result: AuditResult) -> str:
    """`` (defaults)`` when the audit's requirements are the defaults, else nothing."""
    r = result.requirements
    return " (defaults)" if r is not None and r.source == "defaults" else ""


def audit_headline(result: AuditResult) -> str:
    """The first line of a graded audit: whether every failure set hovers and meets the
    flight requirements, else which ones do not and the binding requirement of the worst."""
    v, k = result.vehicle, result.checked_up_to
    src = _source(result)
    intact = next((c for c in result.cases if not c.failed), None)
    if intact is not None and intact.graded and not intact.flies:
        if not intact.hovers:
            return f"{v}: does NOT hover statically even without failures"
        return (
            f"{v}: misses the flight requirements{src} even without failures: "
            f"{intact.grade.missed[0].phrase()}"
        )
    sets = [f for c in result.cases if c.failed for f in c.answers_for]
    no_hover = [
        f for c in result.cases if c.failed and c.answered and not c.hovers for f in c.answers_for
    ]
    missing = [f for f, c in result.missing_requirements() if f]
    what = (
        "after every single failure" if k == 1 else (f"with every failure set of up to {k} rotors")
    )
    worst = result.requirement_worst_case
    named = ""
    if worst is not None and not worst.flies:
        rotors = f"rotor{'s' if len(worst.failed) > 1 else ''} {failed_label(worst.failed)}"
        named = f": {rotors} failed — {worst.grade.missed[0].phrase()}"
    unknown = (
        len(sets)
        - len(no_hover)
        - len(missing)
        - sum(len(c.answers_for) for c in result.cases if c.failed and c.flies and c.graded)
    )
    open_ = f"; {unknown} not answered" if unknown else ""
    if not no_hover and not missing:
        if not sets:
            return f"{v}: hovers and meets the flight requirements{src} (no failure audited)"
        return f"{v}: hovers and meets the flight requirements{src} {what}{open_}"
    if not no_hover:
        return (
            f"{v}: hovers {what} but misses the flight requirements{src}{named} "
            f"({len(missing)} of {len(sets)} failure sets miss them{open_})"
        )
    more = (
        f"; {len(missing)} more hover but miss the flight requirements{src}{named}"
        if missing
        else ""
    )
    return (
        f"{v}: does NOT hover statically with {len(no_hover)} of {len(sets)} failure sets"
        f"{more}{open_}"
    )


def requirement_text(result: AuditResult) -> list[str]:
    """The summary's lines on the flight requirements: what was required, how many cases
    meet them, the hovers that miss them with the binding requirement."""
    r = result.requirements
    if r is None:
        return []
    total = sum(len(c.answers_for) for c in result.cases)
    met = sum(len(c.answers_for) for c in result.cases if c.flies and c.graded)
    lines = [
        f"flight requirements ({r.source}): {r.describe()}; {met} of {total} cases hover and "
        "meet them (--no-requirements: static hover alone)"
    ]
    missing = result.missing_requirements()
    if missing:
        shown = "; ".join(
            f"failed {failed_label(f)}: {c.grade.missed[0].phrase()}" for f, c in missing[:6]
        )
        more = ", ..." if len(missing) > 6 else ""
        lines.append(f"  hover but miss them: {shown}{more}")
    return lines


def tolerance_text(result: AuditResult, *, graded: bool = True) -> str:
    """``"1"``, ``"≥ 2 (checked up to 2)"`` or ``"≥ 0 (2 cases of 2 failures not answered)"``
    (by static hover alone unless ``graded``)."""
    if graded:
        k, exact = result.tolerates_failures, result.tolerates_failures_exact
    else:
        k, exact = result.static_tolerates_failures, result.static_tolerates_failures_exact
    if exact:
        return f"{k}" + (" (does not hover even without failures)" if k < 0 else "")
    if k == result.checked_up_to:
        return f"≥ {k} (checked up to {k})"
    known = (lambda c: c.graded) if graded else (lambda c: c.answered)
    open_cases = [c for c in result.cases if len(c.failed) == k + 1 and not known(c)]
    size = "no failure" if k + 1 == 0 else f"{k + 1} failure{'s' if k + 1 != 1 else ''}"
    return (
        f"≥ {max(k, 0) if k >= 0 else k} ({len(open_cases)} case"
        f"{'s' if len(open_cases) != 1 else ''} of {size} not answered)"
    )


def best_hover_text(result: AuditResult) -> list[str]:
    """The best-hover line of an audit: how many graded cases have a hover that beats the
    largest-bound-margin one on the binding requirement margin, which, and by how much."""
    searched = [c for c in result.cases if c.best is not None and c.best.status == "ok"]
    if not searched:
        return []
    beaten = [c for c in searched if not c.best.coincides]
    uncertified = sum(not c.best.certified for c in searched)
    line = (
        f"best hover for the requirements: the largest-bound-margin hover in "
        f"{len(searched) - len(beaten)} of {len(searched)} cases searched"
        + (f" ({uncertified} not certified within 1 %)" if uncertified else "")
    )
    if beaten:
        parts = [
            f"failed {failed_label(c.failed)} {100 * c.best.margin:+.1f} % "
            f"(not {100 * c.best.witness_margin:+.1f} %"
            + (", meets them" if c.best.meets_requirements and not c.meets_requirements else "")
            + ")"
            for c in beaten
        ]
        line += (
            "; another hover does better: "
            + ", ".join(parts)
            + " (the requirements above are graded there; check --json: best_hover)"
        )
    return [line]


def audit_summary(result: AuditResult) -> str:
    """The lines after the audit table: robustness, verdict counts, tolerance, worst case and
    what could not be answered."""
    lines = requirement_text(result)
    graded = result.requirements is not None
    if result.robustness:
        singles = [c for c in result.cases if len(c.failed) == 1]
        ok = sum(len(c.answers_for) for c in singles if c.hovers)
        unknown = sum(len(c.answers_for) for c in singles if not c.answered)
        not_run = sum(len(f) == 1 for f in result.not_run)
        total = sum(len(c.answers_for) for c in singles) + not_run
        static = (
            f"({ok} of {total} single failures hover statically"
            + (f", {unknown} not answered" if unknown else "")
            + (f", {not_run} not run" if not_run else "")
            + ")"
        )
        if graded:
            flies = sum(len(c.answers_for) for c in singles if c.flies and c.graded)
            lines.append(
                f"robustness (Michieletto et al. Def. 2-5, a failure counted when it hovers "
                f"and meets the flight requirements): {result.robustness} ({flies} of {total} "
                f"single failures meet them); static hover alone: {result.static_robustness} "
                + static
            )
        else:
            lines.append(f"robustness (Michieletto et al. Def. 2-5): {result.robustness} " + static)
        reasons = {
            (c.tiltable.reason if c.tiltable is not None else c.static.reason)
            for c in singles
            if c.answered and not c.hovers
        }
        if reasons:
            lines.append(
                "  single failures that do not hover: "
                + "; ".join(f"{REASON_TEXT.get(r, r)} ({r})" for r in sorted(reasons))
            )
    counts = result.counts()
    lines.append(
        f"verdicts: {counts['static']} static hover, {counts['relaxed']} relaxed "
        f"(spinning) hover only, {counts['none']} none"
        + "".join(
            f", {counts[k]} {k.replace('_', ' ')}"
            for k in ("solver_error", "undetermined")
            if counts[k]
        )
        + (
            f" ({counts['incomplete']} of them with an analysis unanswered)"
            if counts["incomplete"]
            else ""
        )
    )
    relaxed = [c for c in result.cases if c.verdict == "relaxed"]
    if relaxed:
        powers = [c.relaxed.power_w for c in relaxed]
        lines.append(
            f"  the relaxed hovers need {fmt(min(powers), 3)} to {fmt(max(powers), 3)} W "
            "of mechanical power"
        )
    if graded:
        lines.append(
            "tolerates failures (static hover meeting the flight requirements): "
            f"{tolerance_text(result)}; static hover alone: "
            f"{tolerance_text(result, graded=False)}"
        )
    else:
        lines.append(f"tolerates failures (static hover): {tolerance_text(result)}")
    worst = result.worst_case
    if worst is None:
        lines.append("worst case: none answered")
    else:
        lines.append(
            f"worst {'' if result.worst_case_exact else 'answered '}case: failed "
            f"{failed_label(worst.failed)}, " + _worst_text(worst)
        )
    lines += authority_text(result)
    lines += best_hover_text(result)
    if result.not_run:
        lines.append(
            f"NOT RUN (interrupted): {len(result.not_run)} of "
            f"{len(result.cases) + len(result.not_run)} failure sets; the lines above count them "
            "as unanswered"
        )
    unanswered = result.unanswered
    if unanswered:
        lines.append(f"NOT ANSWERED: {len(unanswered)} of {len(result.cases)} cases")
        for case in unanswered:
            lines.append(f"  failed {failed_label(case.failed)}: {case.status}: {case.message}")
    return "\n".join(lines)
