"""``hoverkit check`` (one failure set) and ``hoverkit audit`` (every failure set up to K): the
arguments, the runs and the audit table; one case's report is in :mod:`.hover_report`."""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time

from hoverkit.alloc import OptionError
from hoverkit.alloc.qp_backends import LP_SOLVERS
from hoverkit.feasibility.audit import AuditCase, AuditResult, audit, check_case
from hoverkit.feasibility.static_hover import StaticHoverResult

from .hover_report import REASON_TEXT, case_extras, check_record, check_report, failed_label
from .options import add_vehicle_arguments, vehicle_from_args
from .render import fmt, markdown_table, print_json, table


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``check`` and ``audit``."""
    p = sub.add_parser("check", help="one failure set: static hover verdict, witness, margins")
    add_vehicle_arguments(p)
    p.add_argument("--solver", choices=LP_SOLVERS, default="highs", help="LP backend")
    p.add_argument(
        "--no-relaxed",
        action="store_true",
        help="do not look for a relaxed (spinning) hover when static hover fails",
    )
    p.set_defaults(run=run_check)

    p = sub.add_parser("audit", help="every failure set up to K rotors, and the robustness class")
    add_vehicle_arguments(p, failed=False)
    p.add_argument(
        "--max-failures",
        type=int,
        default=1,
        metavar="K",
        help="audit every failure set of up to K rotors (default 1)",
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument("--csv", action="store_true", help="one CSV row per failure set")
    out.add_argument("--markdown", action="store_true", help="a Markdown table")
    p.add_argument(
        "--require-tolerance",
        type=int,
        metavar="K",
        help="exit 1 unless every failure set of up to K rotors hovers",
    )
    p.add_argument("--jobs", type=int, metavar="N", help="worker processes (default: all cores)")
    p.add_argument("--solver", choices=LP_SOLVERS, default="highs", help="LP backend")
    p.add_argument(
        "--no-relaxed",
        action="store_true",
        help="do not look for a relaxed (spinning) hover where static hover fails",
    )
    p.add_argument(
        "--no-force-sets",
        action="store_true",
        help="skip the ODL, hover class, moment margin and LHI of each case (faster)",
    )
    p.set_defaults(run=run_audit)


def run_check(args: argparse.Namespace) -> int:
    vehicle = vehicle_from_args(args)
    case = check_case(vehicle, solver=args.solver, relaxed=not args.no_relaxed)
    if args.json:
        print_json(check_record(case))
        return 0
    extra = case_extras(case)
    if case.tiltable is not None:  # the verdict is the tilting one; the fixed-servo one after
        print(extra)
        print("\nwith the servos fixed at their nominal angles:")
        print("\n".join("  " + line for line in check_report(case.static, vehicle).splitlines()))
        return 0
    print(check_report(case.static, vehicle))
    if extra:
        print("\n" + extra)
    return 0


class _Progress:
    """A progress bar on stderr, drawn only once the audit has run for a second (and only on a
    terminal)."""

    def __init__(self) -> None:
        self.start = time.monotonic()
        self.drawn = False
        self.enabled = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or time.monotonic() - self.start < 1.0:
            return
        width = 30
        filled = int(width * done / total)
        sys.stderr.write(f"\raudit [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        sys.stderr.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            sys.stderr.write("\n")


def case_row(case: AuditCase) -> list:
    s = case.static
    constant = ",".join(f"{i}" for i in s.constant_set) or "-"
    if case.tiltable is not None:  # tiltable units: the verdict is the one through A'
        t = case.tiltable
        tilt = None
        if t.direction is not None:
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(t.direction[2])))))
        return [
            failed_label(case.failed),
            case.verdict,
            None,
            None,
            None,
            "-",
            tilt,
            None if case.force_sets is None else case.force_sets.odl_n,
            "" if case.force_sets is None else case.force_sets.hover_class.hover_class,
            _relaxed_cell(case),
            "" if t.feasible else t.reason,
        ]
    return [
        failed_label(case.failed),
        case.verdict,
        s.margin_n,
        None if s.margin_fraction is None else 100 * s.margin_fraction,
        s.thrust_to_weight,
        constant,
        s.tilt_deg,
        None if case.force_sets is None else case.force_sets.odl_n,
        "" if case.force_sets is None else case.force_sets.hover_class.hover_class,
        _relaxed_cell(case),
        _reason_cell(s),
    ]


def _relaxed_cell(case: AuditCase) -> str:
    """``power W @ rate rad/s`` of the relaxed hover, ``no`` / ``n/a`` / ``-``."""
    r = case.relaxed
    if case.static.feasible or r is None:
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
                + ("" if abs(v[1] - v[0]) < 1e-9 else f"..{fmt(v[1])}")
                + " N"
                for i, v in forced.items()
            )
        )
    return s.reason


HEADER = [
    "failed",
    "verdict",
    "margin N",
    "margin %",
    "T/W",
    "C",
    "tilt deg",
    "ODL N",
    "class",
    "relaxed hover",
    "reason",
]


def audit_record(result: AuditResult) -> dict:
    worst = result.worst_case
    return {
        "vehicle": result.vehicle,
        "max_failures": result.max_failures,
        "cases": [check_record(c) for c in result.cases],
        "robustness": result.robustness,
        "tolerates_failures": result.tolerates_failures,
        "worst_case": {
            "failed": list(worst.failed),
            "feasible": worst.hovers,
            "margin_n": worst.static.margin_n,
            "reason": worst.static.reason,
        },
        "counts": result.counts(),
    }


def run_audit(args: argparse.Namespace) -> int:
    if args.max_failures < 0:
        raise OptionError(f"--max-failures {args.max_failures} must be >= 0")
    if args.jobs is not None and args.jobs < 1:
        raise OptionError(f"--jobs {args.jobs} must be >= 1")
    vehicle = vehicle_from_args(args, apply_failed=False)
    if args.max_failures >= vehicle.n:
        raise OptionError(
            f"--max-failures {args.max_failures}: {vehicle.name} has only "
            f"{vehicle.n} rotors; give at most {vehicle.n - 1}"
        )
    bar = _Progress()
    try:
        result = audit(
            vehicle,
            max_failures=args.max_failures,
            jobs=args.jobs,
            solver=args.solver,
            relaxed=not args.no_relaxed,
            force_sets=not args.no_force_sets,
            progress=bar,
        )
    finally:
        bar.close()
    if args.json:
        print_json(audit_record(result))
    elif args.csv:
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow([h.replace(" ", "_") for h in HEADER])
        for case in result.cases:
            writer.writerow(["" if v is None else v for v in case_row(case)])
        sys.stdout.write(buf.getvalue())
    else:
        rows = [case_row(c) for c in result.cases]
        text = markdown_table(HEADER, rows) if args.markdown else table(HEADER, rows)
        print(
            f"{result.vehicle}: static hover with every failure set of up to "
            f"{result.max_failures} rotor{'s' if result.max_failures != 1 else ''} "
            f"({len(result.cases)} cases)\n"
        )
        print(text)
        print()
        print(audit_summary(result))
    if args.require_tolerance is not None and result.tolerates_failures < args.require_tolerance:
        print(
            f"hoverkit audit: {result.vehicle} tolerates {result.tolerates_failures} failure(s),"
            f" fewer than the required {args.require_tolerance}",
            file=sys.stderr,
        )
        return 1
    return 0


def _worst_text(case: AuditCase) -> str:
    if case.tiltable is not None:
        fs = case.force_sets
        odl = f", ODL {fmt(fs.odl_n)} N" if fs is not None else ""
        return (
            ("hovers by tilting" + odl)
            if case.hovers
            else f"no static hover ({case.tiltable.reason})"
        )
    if case.static.feasible:
        return f"margin {fmt(case.static.margin_n)} N"
    return f"no static hover ({case.static.reason})"


def audit_summary(result: AuditResult) -> str:
    lines = []
    if result.robustness:
        singles = [c for c in result.cases if len(c.failed) == 1]
        ok = sum(c.hovers for c in singles)
        lines.append(
            f"robustness (Michieletto et al. Def. 2-5): {result.robustness} "
            f"({ok} of {len(singles)} single failures hover statically)"
        )
        reasons = {
            (c.tiltable.reason if c.tiltable is not None else c.static.reason)
            for c in singles
            if not c.hovers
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
    )
    relaxed = [c for c in result.cases if c.verdict == "relaxed"]
    if relaxed:
        powers = [c.relaxed.power_w for c in relaxed]
        lines.append(
            f"  the relaxed hovers need {fmt(min(powers), 3)} to {fmt(max(powers), 3)} W "
            "of mechanical power"
        )
    k = result.tolerates_failures
    lines.append(
        f"tolerates failures (static hover): {k}"
        + (" (does not hover even without failures)" if k < 0 else "")
    )
    worst = result.worst_case
    lines.append(f"worst case: failed {failed_label(worst.failed)}, " + _worst_text(worst))
    return "\n".join(lines)
