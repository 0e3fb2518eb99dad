"""``hoverkit check`` (one failure set) and ``hoverkit audit`` (every failure set up to K)."""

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

from .options import add_vehicle_arguments, vehicle_from_args
from .render import fmt, markdown_table, print_json, table

REASON_TEXT = {
    "too_few_rotors": "fewer than 4 rotors can take part in control",
    "moment_rank": "the rotors cannot produce every moment (rank F2 < 3)",
    "no_zero_moment_thrust": "no zero-moment input produces any thrust",
    "thrust_bounds": "no hover fits within the thrust/hover bounds",
    "witness_check_failed": "the solver's witness failed its check",
}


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


def failed_label(failed) -> str:
    return ",".join(map(str, failed)) if failed else "none"


def check_record(case: AuditCase) -> dict:
    """The JSON object of one check (DESIGN.md contract).

    ``static_hover`` is the verdict: for a vehicle with tiltable units, the hover through A'
    (its fixed-servo analysis is kept as ``static_hover.fixed_servos``).
    """
    r = case.static
    static = r.to_dict()
    if case.tiltable is not None:
        t = case.tiltable.to_dict()
        static = {
            "feasible": case.tiltable.feasible,
            "status": t["status"],
            "reason": t["reason"] or None,
            "u": t["thrust_n"],
            "alpha_deg": t["alpha_deg"],
            "beta_deg": t["beta_deg"],
            "direction_body": t["direction"],
            "roll_deg": t["roll_deg"],
            "pitch_deg": t["pitch_deg"],
            "margin_n": None,
            "margin_fraction": None,
            "constant_set": {},
            "through": "vector allocation matrix A'",
            "check": {
                "residual_force_n": t["residual_force_n"],
                "residual_moment_nm": t["residual_moment_nm"],
            },
            "fixed_servos": static,
        }
    record = {
        "vehicle": r.vehicle,
        "failed": list(r.failed),
        "static_hover": static,
        "ranks": {"moment": r.moment_rank, "wrench": r.wrench_rank},
        "thrust_to_weight": r.thrust_to_weight,
        "preferential_direction": r.preferential_direction,
        "weight_n": r.weight_n,
        "verdict": case.verdict,
        "relaxed_hover": case.relaxed.summary() if case.relaxed is not None else None,
    }
    if case.force_sets is not None:
        record |= case.force_sets.to_dict()
    return record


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


def case_extras(case: AuditCase) -> str:
    """The report lines on tilting, force sets and relaxed hover."""
    lines = []
    t = case.tiltable
    if t is not None:
        r = case.static
        plural = "s" if len(r.failed) > 1 else ""
        failed = f", rotor{plural} {failed_label(r.failed)} failed" if r.failed else ""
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
        else:
            lines.append(
                f"{r.vehicle}{failed}: does NOT hover statically, even tilting its units"
                f" ({t.reason})"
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
        lines.append(
            f"moment margin at hover {fmt(d['moment_margin_nm'])} N m"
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
    return "\n".join(lines)


def check_report(r: StaticHoverResult, vehicle) -> str:
    """The readable report of one check."""
    failed = (
        f", rotor{'s' if len(r.failed) > 1 else ''} {failed_label(r.failed)} failed"
        if r.failed
        else ""
    )
    lines = []
    if r.feasible:
        lines.append(f"{r.vehicle}{failed}: hovers statically")
        held = ", ".join(f"rotor {i} held at {fmt(v)} N" for i, v in r.constant_set.items())
        lines.append(
            f"  margin {fmt(r.margin_n)} N ({fmt(100 * r.margin_fraction, 3)} % of the "
            "narrowest hover range)"
            + (f"; {held} (constant set C)" if held else "; every rotor takes part in control")
        )
        d = r.direction_body
        lines.append(
            f"  hover force direction (body) [{d[0]:+.3f}, {d[1]:+.3f}, {d[2]:+.3f}], "
            f"{fmt(r.tilt_deg, 3)} deg from body z"
        )
    elif r.status == "solver_error":
        lines.append(f"{r.vehicle}{failed}: SOLVER ERROR - the witness failed its check")
    else:
        lines.append(
            f"{r.vehicle}{failed}: does NOT hover statically: "
            f"{REASON_TEXT.get(r.reason, r.reason)} ({r.reason})"
        )
        ev = r.evidence
        if "farkas_certificate" in ev:
            lines.append(
                "  evidence: no zero-moment input lies within the hover bounds H "
                f"(Farkas certificate y = {[round(x, 4) for x in ev['farkas_certificate']['y']]})"
            )
        for rid, (lo, hi) in ev.get("forced_rotors", {}).items():
            span = f"{fmt(lo)} N" if abs(hi - lo) < 1e-9 else f"{fmt(lo)}..{fmt(hi)} N"
            lines.append(
                f"  rotor {rid} is forced to {span} by zero moment, outside its hover "
                f"bounds {fmt(vehicle.rotor(rid).hover[0])}..{fmt(vehicle.rotor(rid).hover[1])} N"
            )
        if "outside_hover_bounds_n" in ev:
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
            why = {}
            for a in tried:
                why.setdefault(a["reason"], []).append(
                    "{" + ",".join(map(str, a["constant_set"])) + "}"
                )
            lines.append(
                "  holding rotors constant does not help: "
                + "; ".join(
                    f"C = {' '.join(v[:6])}{' ...' if len(v) > 6 else ''}: {k}"
                    for k, v in why.items()
                )
            )
    lines.append(
        f"  thrust-to-weight (every rotor within H): {fmt(r.thrust_to_weight, 3)}; "
        f"ranks: moment {r.moment_rank}, wrench {r.wrench_rank}"
    )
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
    return "\n".join(lines)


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
