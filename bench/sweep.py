"""``hoverkit bench sweep``: what one design of a sweep costs, and how a sweep scales.

Three measurements, each in this run:

1. *Per design, in process*: ``--designs`` seeded Latin-hypercube designs of the tilted
   hexarotor (alpha 20..40 deg, beta 5..15 deg, max thrust 10..14 N), each built through the
   vehicle-file reader and audited (every set of <= 1 failed rotor, static hover and control
   authority, no force sets, no relaxed hover), after one warm-up design: median and p90 wall
   time of the whole design as a sweep computes it by default (the build and the row graded
   by the default flight requirements; per-axis accelerations are not rotation-invariant, so
   each image of an orbit gets its own control authority, at the image of the witness:
   :func:`hoverkit.study.row.graded_by_symmetry`), of its vehicle build and of its audit [ms];
   and, in the same
   run, the row by static hover alone (``requirements = false``: one failure set per orbit of
   the rotor symmetries, ``static_*``) and that row with every failure set analysed on its own
   (``every_set_*``).  The audits of a design rotate which goes first, each from no kept
   vertex bases or moment sets and with a vehicle built for it.
2. *Scheduler overhead per task* on a Dask ``LocalCluster`` (``--dask-workers``): the wall time
   of ``--overhead-tasks`` empty tasks over their number [ms].
3. *Scaling*, with ``--sweep-designs N > 0``: an N-design alpha x beta x thrust sweep on a
   LocalCluster of 1 worker, then of ``--dask-workers``, in the same run: wall times and the
   speedup.

From the per-task time ``t`` (designs per task x the median per design) and the overhead ``o``
it projects the speedup on ``W`` workers, ``S(W) = min(W t / (t + o), (t + o) / o)`` (each
worker loses ``o`` per task; a single scheduler hands out at most one task per ``o``), and the
task size that keeps the overhead under 5 % (``t >= 19 o``; and ``t >= W o`` so that the
scheduler keeps ``W`` workers busy).
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.options import require_extra
from hoverkit.cli.render import print_json, table
from hoverkit.feasibility.authority.moment_set import forget_moment_sets
from hoverkit.feasibility.static.hover_polytope import forget_vertex_bases
from hoverkit.model.requirements import DEFAULT_REQUIREMENTS
from hoverkit.study.design import base_document, build_design
from hoverkit.study.engines import batch_size, local_cluster
from hoverkit.study.row import design_row
from hoverkit.study.spec import parse_spec
from hoverkit.study.sweep import run_sweep
from hoverkit.study.vocabulary import TASK_TARGET_S

#: the designs of the in-process timing: (key, low, high)
RANGES = {
    "ring.alpha": [20.0, 40.0],
    "ring.beta": [5.0, 15.0],
    "rotor_defaults.thrust[1]": [10.0, 14.0],
}
PROJECTED_WORKERS = (16, 64, 256)
OVERHEAD_SHARE = 0.05


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hoverkit bench sweep``."""
    parser.add_argument(
        "--designs",
        type=int,
        default=100,
        metavar="N",
        help="designs timed one by one in this process (default 100)",
    )
    parser.add_argument(
        "--overhead-tasks",
        type=int,
        default=500,
        metavar="N",
        help="empty Dask tasks timed for the per-task overhead; 0 skips Dask (default 500)",
    )
    parser.add_argument(
        "--dask-workers",
        type=int,
        default=2,
        metavar="W",
        help="LocalCluster workers of the overhead and scaling runs (default 2)",
    )
    parser.add_argument(
        "--sweep-designs",
        type=int,
        default=0,
        metavar="N",
        help="an N-design sweep on 1 and on W Dask workers; 0 skips it (default 0)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _ms(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return 1e3 * ordered[min(len(ordered) - 1, int(q * len(ordered)))]


#: the rows timed per design: name -> (by symmetry, graded by the default requirements)
ROWS = {"graded": (True, True), "static": (True, False), "every_set": (False, False)}


def _row_time(build, by_symmetry: bool, graded: bool) -> tuple[float, float]:
    """Wall times [s] of one design's vehicle build (``build()``) and of its row, from no kept
    vertex bases or moment sets and a vehicle of its own (nothing carried from another row)."""
    forget_vertex_bases()
    forget_moment_sets()
    start = time.perf_counter()
    vehicle = build()
    built = time.perf_counter()
    design_row(
        lambda: vehicle,
        max_failures=1,
        force_sets=False,
        relaxed=False,
        by_symmetry=by_symmetry,
        requirements=DEFAULT_REQUIREMENTS if graded else None,
    )
    return built - start, time.perf_counter() - built


def per_design_times(count: int) -> dict[str, float]:
    """Median and p90 [ms] of a whole design, its vehicle build and its audit, by symmetry and
    with every failure set, and the ratio of the two audits' medians."""
    spec = parse_spec(
        {
            "base": "tilted-hexarotor",
            "sample": {"method": "lhs", "n": count + 1, "seed": 1, "ranges": RANGES},
        }
    )
    base, path = base_document("tilted-hexarotor")
    builds: dict[str, list[float]] = {name: [] for name in ROWS}
    times: dict[str, list[float]] = {name: [] for name in ROWS}
    names = list(ROWS)
    for k, overrides in enumerate(spec.designs()):
        order = names[k % len(names) :] + names[: k % len(names)]  # which goes first rotates
        taken = {
            name: _row_time(lambda o=overrides: build_design(base, o, str(path)), *ROWS[name])
            for name in order
        }
        if k:  # the first design loads the compiled kernels
            for name in names:
                builds[name].append(taken[name][0])
                times[name].append(taken[name][1])
    whole = {n: [b + a for b, a in zip(builds[n], times[n], strict=True)] for n in names}
    return {
        "designs": count,
        "design_median_ms": 1e3 * statistics.median(whole["graded"]),
        "design_p90_ms": _ms(whole["graded"], 0.9),
        "build_median_ms": 1e3 * statistics.median(builds["graded"]),
        "audit_median_ms": 1e3 * statistics.median(times["graded"]),
        "static_design_median_ms": 1e3 * statistics.median(whole["static"]),
        "static_design_p90_ms": _ms(whole["static"], 0.9),
        "static_audit_median_ms": 1e3 * statistics.median(times["static"]),
        "every_set_design_median_ms": 1e3 * statistics.median(whole["every_set"]),
        "every_set_design_p90_ms": _ms(whole["every_set"], 0.9),
        "every_set_audit_median_ms": 1e3 * statistics.median(times["every_set"]),
        "symmetry_speedup": statistics.median(times["every_set"])
        / statistics.median(times["static"]),
        "requirements_cost_ratio": statistics.median(times["graded"])
        / statistics.median(times["static"]),
    }


def _noop(x: int) -> int:
    return x


def dask_overhead(tasks: int, workers: int) -> dict[str, float]:
    """Wall time of ``tasks`` empty tasks on a LocalCluster of ``workers``, per task [ms]."""
    from distributed import wait

    with local_cluster(workers) as client:
        warm = client.map(_noop, range(50), pure=False)  # warm the connections
        wait(warm)
        start = time.perf_counter()
        futures = client.map(_noop, range(tasks), pure=False)
        wait(futures)
        wall = time.perf_counter() - start
        client.cancel([*warm, *futures])  # released before the client closes
    return {"overhead_tasks": tasks, "overhead_per_task_ms": 1e3 * wall / tasks}


def grid_sides(designs: int) -> tuple[int, int, int]:
    """Three axis lengths whose product is ``designs`` when it has such a factorisation near
    its cube root (10 000 = 25 x 20 x 20), else the cube of its rounded cube root."""
    root = max(2, round(designs ** (1 / 3)))
    best = None
    for a in range(2, 2 * root + 1):  # a longer side is refused below anyway
        if designs % a:
            continue
        rest = designs // a
        for b in range(2, int(math.isqrt(rest)) + 1):
            if rest % b == 0:
                sides = tuple(sorted((a, b, rest // b), reverse=True))
                if best is None or max(sides) - min(sides) < max(best) - min(best):
                    best = sides
    if best is None or max(best) > 2 * root:
        return root, root, root
    return best


def scaling_run(designs: int, workers: int) -> dict[str, float]:
    """An alpha x beta x thrust grid of ``designs`` designs (:func:`grid_sides`) on 1 and
    ``workers`` Dask workers: wall times [s], the speedup and the cost per design on one
    worker [ms] (designs that differ only in thrust share their geometry's bases)."""
    sides = grid_sides(designs)
    spec = parse_spec(
        {
            "base": "tilted-hexarotor",
            "axes": {
                key: {"start": lo, "stop": hi, "num": side}
                for side, (key, (lo, hi)) in zip(sides, RANGES.items(), strict=True)
            },
        }
    )
    out: dict[str, float] = {"sweep_designs": spec.size}
    for count in (1, workers):
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            result = run_sweep(spec, Path(folder) / "s", engine="dask", workers=count)
            out[f"sweep_{count}_workers_s"] = time.perf_counter() - start
            out["sweep_batch"] = result.batch_size
    out["speedup"] = out["sweep_1_workers_s"] / out[f"sweep_{workers}_workers_s"]
    out["sweep_ms_per_design_1_worker"] = 1e3 * out["sweep_1_workers_s"] / spec.size
    return out


def projection(task_s: float, overhead_s: float) -> dict[str, float]:
    """Speedups at :data:`PROJECTED_WORKERS` and the least task time for 5 % overhead [s]."""
    out = {}
    for w in PROJECTED_WORKERS:
        out[f"speedup_{w}"] = min(
            w * task_s / (task_s + overhead_s), (task_s + overhead_s) / overhead_s
        )
        out[f"min_task_s_{w}"] = max(
            overhead_s * (1 - OVERHEAD_SHARE) / OVERHEAD_SHARE, w * overhead_s
        )
    return out


def run(args: argparse.Namespace) -> int:
    """``hoverkit bench sweep``: always exit 0 (a benchmark answers with figures)."""
    in_range("--designs", args.designs, 2, 100_000, hint="e.g. --designs 100")
    in_range("--overhead-tasks", args.overhead_tasks, 0, 10**6, hint="e.g. 500")
    in_range("--dask-workers", args.dask_workers, 1, 256, hint="e.g. 2")
    in_range("--sweep-designs", args.sweep_designs, 0, 10**7, hint="e.g. 10000")
    if args.overhead_tasks or args.sweep_designs:  # before the per-design timing
        why = "its Dask runs (--overhead-tasks 0 --sweep-designs 0 leave them out)"
        require_extra("cluster", "distributed", why=why)
    if args.sweep_designs:
        require_extra("cluster", "pyarrow", why="--sweep-designs (the sweep's store)")
    record: dict[str, float] = per_design_times(args.designs)
    per_design = record["design_median_ms"] / 1e3
    record["task_designs"] = batch_size(per_design, 10**9, 1)
    record["task_s"] = record["task_designs"] * per_design
    if args.overhead_tasks:
        record |= dask_overhead(args.overhead_tasks, args.dask_workers)
        record |= projection(record["task_s"], record["overhead_per_task_ms"] / 1e3)
    if args.sweep_designs:
        record |= scaling_run(args.sweep_designs, args.dask_workers)
    if args.json:
        print_json(record)
        return EXIT_OK
    rows = [[k, v] for k, v in record.items()]
    print(f"hoverkit bench sweep (tasks aim at {TASK_TARGET_S:g} s of work)")
    print(table(["quantity", "value"], rows))
    return EXIT_OK
