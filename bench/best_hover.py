"""``hoverkit bench best-hover``: the time to find the hover that best meets the flight
requirements for one failure case (:mod:`hoverkit.feasibility.authority.best_hover`).

The case is analysed once (static hover, control authority, grade: what ``check`` computes
anyway); then :func:`~hoverkit.feasibility.authority.best_hover.best_hover` is called
``--warmup`` times untimed (the compiled kernel loaded, caches warm) and ``--repeat`` times
timed with :func:`time.perf_counter_ns`.  Reported: median, p99 and max [ms] against the target
(50 ms for one hexarotor failure case), the cells of the branch and bound, the gap and whether
the best hover coincides with the largest-bound-margin one.  Timings are wall-clock: on a
loaded machine they include the waits for a core (the process CPU time is given beside them).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.options import JSON_HELP, parse_ids
from hoverkit.cli.render import print_json, table
from hoverkit.errors import OptionError
from hoverkit.feasibility.audit import case_best_hover, check_case
from hoverkit.formats.loading import load_vehicle
from hoverkit.model.requirements import DEFAULT_REQUIREMENTS

#: The benchmark's target for one hexarotor failure case [ms] (median).
TARGET_MS = 50.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "vehicle",
        nargs="?",
        default="tilted-hexarotor",
        help="a bundled vehicle or a vehicle file (default tilted-hexarotor)",
    )
    parser.add_argument(
        "--failed",
        default="3",
        metavar="ID,...",
        help="the failed rotors of the case (default 3; 'none' for the intact vehicle)",
    )
    parser.add_argument(
        "--repeat", type=int, default=100, metavar="N", help="timed runs (default 100)"
    )
    parser.add_argument(
        "--warmup", type=int, default=10, metavar="N", help="untimed runs first (default 10)"
    )
    parser.add_argument("--json", action="store_true", help=JSON_HELP)


def run(args: argparse.Namespace) -> int:
    in_range("--repeat", args.repeat, 1, 100_000, hint="e.g. --repeat 100")
    in_range("--warmup", args.warmup, 0, 100_000, hint="e.g. --warmup 10")
    failed = tuple(parse_ids(args.failed))
    healthy = load_vehicle(args.vehicle)
    vehicle = healthy.without(failed) if failed else healthy
    requirements = DEFAULT_REQUIREMENTS
    case = check_case(vehicle, relaxed=False, force_sets=False, requirements=requirements)
    if case.best is None or case.best.status != "ok":
        reason = "no graded static hover" if case.best is None else case.best.reason
        raise OptionError(f"{vehicle.name} with {args.failed} failed: {reason}; pick another case")
    for _ in range(args.warmup):
        case_best_hover(vehicle, case, requirements)
    wall, cpu = [], []
    for _ in range(args.repeat):
        c0, t0 = time.process_time_ns(), time.perf_counter_ns()
        found = case_best_hover(vehicle, case, requirements)
        t1, c1 = time.perf_counter_ns(), time.process_time_ns()
        wall.append((t1 - t0) / 1e6)
        cpu.append((c1 - c0) / 1e6)
    wall_a, cpu_a = np.array(wall), np.array(cpu)
    record = {
        "vehicle": vehicle.name,
        "failed": list(failed),
        "requirements": requirements.to_dict(),
        "repeat": args.repeat,
        "warmup": args.warmup,
        "wall_ms": {
            "median": float(np.median(wall_a)),
            "p99": float(np.percentile(wall_a, 99)),
            "max": float(wall_a.max()),
        },
        "cpu_ms": {"median": float(np.median(cpu_a)), "p99": float(np.percentile(cpu_a, 99))},
        "target_ms": TARGET_MS,
        "meets_target": bool(np.median(wall_a) <= TARGET_MS),
        "cells": found.cells,
        "gap": found.gap,
        "certified": found.certified,
        "coincides": found.coincides,
        "margin": found.margin,
        "witness_margin": found.witness_margin,
    }
    if args.json:
        print_json(record)
        return EXIT_OK
    label = f"{vehicle.name}" + (f", rotor(s) {args.failed} failed" if failed else ", intact")
    print(
        f"best hover of {label}: median {record['wall_ms']['median']:.1f} ms wall "
        f"(target {TARGET_MS:g} ms: {'met' if record['meets_target'] else 'MISSED'})"
    )
    rows = [
        ["wall", *(record["wall_ms"][k] for k in ("median", "p99", "max"))],
        ["cpu", record["cpu_ms"]["median"], record["cpu_ms"]["p99"], None],
    ]
    print(table(["time ms", "median", "p99", "max"], rows))
    certified = "certified" if found.certified else "NOT certified"
    print(
        f"{found.cells} cells, gap {found.gap:.2g} ({certified}), "
        f"{'coincides with' if found.coincides else 'beats'} the largest-bound-margin hover "
        f"(margin {100 * found.margin:+.2f} % against {100 * found.witness_margin:+.2f} %); "
        f"{args.repeat} timed runs after {args.warmup} untimed, perf_counter_ns"
    )
    return EXIT_OK
