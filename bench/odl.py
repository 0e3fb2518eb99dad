"""``hoverkit bench odl``: hoverkit's ODL against a straightforward per-direction cvxpy sampling.

The peer solves the support problem ``h(d) = max d . f`` (zero moment, input bounds) with cvxpy
(one parametrised problem, clarabel underneath) at ``--directions`` Fibonacci directions and
takes the smallest value: an upper estimate of the ODL without a bound on its error.  hoverkit
computes the exact polytope (fixed rotors) or the certified inner/outer bound (tiltable units).
Both run in this process, after a warm-up; the table gives median and p99 wall times and the
ratio peer / hoverkit.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hoverkit.arguments import in_range
from hoverkit.bench.audit import peer_available
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.render import print_json, table
from hoverkit.errors import OptionError
from hoverkit.feasibility.force_sets.zero_moment import force_set
from hoverkit.feasibility.tiltable.force_set import tiltable_force_set
from hoverkit.formats.loading import load_vehicle
from hoverkit.model.tilting import vector_allocation
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import fibonacci_sphere

CASES = (
    ("omnicopter", "fixed, 8 reversible rotors"),
    ("octorotor-x", "fixed, 8 rotors, flat (ODL 0)"),
    ("dual-tilt-trirotor", "3 dual-tilt units"),
    ("radial-tilt-trirotor", "3 radial-tilt units"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hoverkit bench odl``."""
    parser.add_argument(
        "--repeat",
        type=int,
        default=7,
        metavar="N",
        help="timed runs of each method per vehicle (default 7)",
    )
    parser.add_argument(
        "--directions",
        type=int,
        default=200,
        metavar="K",
        help="directions sampled by the cvxpy peer (default 200)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def cvxpy_sampler(vehicle: Vehicle):
    """``run(directions) -> min_k h(d_k)``: the peer, one cvxpy problem with ``d`` a parameter."""
    import cvxpy as cp

    d = cp.Parameter(3)
    cons = []
    if vehicle.tiltable:
        alloc = vector_allocation(vehicle)
        x = cp.Variable(alloc.m)
        for unit, sl in zip(alloc.units, alloc.slices, strict=True):
            lo, hi = unit.thrust
            if unit.set_kind == "segment":
                cons += [x[sl] >= lo, x[sl] <= hi]
            elif unit.set_kind in ("disk", "ball"):
                cons.append(cp.norm(x[sl]) <= hi)
            else:
                raise OptionError(f"the cvxpy peer has no formulation for unit {unit.id}")
        force, moment = alloc.force_rows @ x, alloc.moment_rows @ x
    else:
        u = cp.Variable(vehicle.n)
        cons += [u >= vehicle.lower, u <= vehicle.upper]
        force, moment = vehicle.force_matrix @ u, vehicle.moment_matrix @ u
    cons.append(moment == 0)
    problem = cp.Problem(cp.Maximize(d @ force), cons)

    def run(directions: np.ndarray) -> float:
        best = np.inf
        for dk in directions:
            d.value = dk
            problem.solve(solver=cp.CLARABEL)
            best = min(best, float(problem.value))
        return max(0.0, best)

    return run


def _time(fn, repeat: int) -> tuple[float, list[int]]:
    value = fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        value = fn()
        times.append(time.perf_counter_ns() - t0)
    return value, times


def run(args: argparse.Namespace) -> int:
    in_range("--repeat", args.repeat, 1, None, hint="e.g. --repeat 3")
    in_range("--directions", args.directions, 4, None, hint="e.g. --directions 64")
    rows, records = [], []
    dirs = fibonacci_sphere(args.directions)
    with_peer = peer_available("cvxpy", "the cvxpy sampling peer")
    for name, what in CASES:
        v = load_vehicle(name)
        u_max = max(max(abs(a), abs(b)) for a, b in (r.thrust for r in v.rotors))
        if v.tiltable:

            def ours(v=v, u_max=u_max):
                return tiltable_force_set(v, tol=1e-3 * u_max)
        else:

            def ours(v=v):
                return force_set(v)

        res, t_ours = _time(ours, args.repeat)
        gap = getattr(res, "gap_n", 0.0)
        med_o, p99_o = float(np.median(t_ours)) / 1e6, float(np.percentile(t_ours, 99)) / 1e6
        peer_value = med_p = p99_p = ratio = None
        if with_peer:
            peer = cvxpy_sampler(v)
            peer_value, t_peer = _time(lambda peer=peer: peer(dirs), max(1, min(args.repeat, 3)))
            med_p, p99_p = float(np.median(t_peer)) / 1e6, float(np.percentile(t_peer, 99)) / 1e6
            ratio = med_p / med_o
        rows.append((name, what, res.odl_n, gap, med_o, p99_o, peer_value, med_p, p99_p, ratio))
        records.append(
            {
                "vehicle": name,
                "what": what,
                "hoverkit_odl_n": res.odl_n,
                "hoverkit_gap_n": gap,
                "hoverkit_median_ms": med_o,
                "hoverkit_p99_ms": p99_o,
                "cvxpy_odl_n": peer_value,
                "cvxpy_directions": args.directions,
                "cvxpy_median_ms": med_p,
                "cvxpy_p99_ms": p99_p,
                "ratio": ratio,
            }
        )
    if args.json:
        print_json({"benchmark": "odl", "repeat": args.repeat, "cases": records})
        return EXIT_OK
    print(
        f"ODL: hoverkit (exact polytope / certified SOCP bound, gap <= 1e-3 u_max) vs cvxpy "
        f"sampling {args.directions} directions (no error bound); times in ms, "
        f"{args.repeat} runs after a warm-up\n"
    )
    print(
        table(
            [
                "vehicle",
                "kind",
                "hoverkit ODL N",
                "gap N",
                "median",
                "p99",
                "cvxpy ODL N",
                "median",
                "p99",
                "cvxpy/hoverkit",
            ],
            rows,
        )
    )
    return EXIT_OK
