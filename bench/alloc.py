"""``hoverkit bench alloc [VEHICLE]``: the real-time allocator against other QP solvers.

One run, one vehicle (default: the tilted hexarotor), two cases (intact, and ``--failed`` rotors
lost): ``--count`` seeded random wrenches around hover, scaled so that about
``--saturation`` of them drive a rotor to a bound.  Every peer solves the same ``wls`` QP
``min ||A u - w||^2 + eps ||u - u_pref||^2``, ``lower <= u <= upper`` per wrench; the table shows
per-call latency (median, p99, max; ``time.perf_counter_ns`` around each call, after a warm-up
pass, garbage collector off) and the largest input error [N] against the reference (Clarabel at
tolerance 1e-12, then refined exactly on its face of the box and checked by its KKT residual).

Peers: hoverkit's :class:`~hoverkit.alloc.realtime.RealtimeAllocator`; ``daqp.Model`` (set up
once; per call ``f = f0 - G w``, ``update(f=f)``, ``solve()``); ``quadprog.solve_qp``; OSQP's
native API (set up once, warm-started, ``eps = 1e-10``, polished); every ``qpsolvers`` backend
installed (``qpsolvers.solve_qp``, set up per call; qpsolvers is optional, and when it is not
importable the peer is skipped with a note on stderr); and ``pinv`` + clipping.  Missing peers
are skipped and named.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib.util
import math
import os
import sys
import time
import warnings

import numpy as np

from hoverkit.alloc.allocation_data import preferred_input, wls_problem
from hoverkit.alloc.wrench_sets import noisy_wrenches
from hoverkit.arguments import count, fraction
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.options import JSON_HELP, parse_ids
from hoverkit.cli.render import print_json, table
from hoverkit.errors import OptionError
from hoverkit.feasibility.audit import failed_label
from hoverkit.formats.loading import load_vehicle
from hoverkit.numerics.linalg import null_space
from hoverkit.numerics.qp_exact import kkt_residual, polish
from hoverkit.numerics.solvers.osqp import OSQP_POLISH, osqp_solve
from hoverkit.numerics.solvers.solve import solve_qp
from hoverkit.numerics.tolerances import (
    BENCH_OSQP_EPS,
    BENCH_TIGHT_TOL,
    RANK_RTOL,
    SOLVED_RTOL,
    WLS_REGULARIZATION,
)

DEFAULT_VEHICLE = "tilted-hexarotor"
WARM_UP = 200  # untimed calls before the timed pass
PEERS = ("hoverkit", "daqp", "quadprog", "osqp", "qpsolvers", "pinv")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``hoverkit bench alloc``."""
    add_case_arguments(parser)
    parser.add_argument(
        "--peers",
        default=",".join(PEERS),
        help=f"comma-separated peers to run (default all: {','.join(PEERS)})",
    )
    parser.add_argument(
        "--slow-count",
        type=int,
        default=None,
        metavar="N",
        help="time the set-up-per-call peers (quadprog, qpsolvers) on the first "
        "N wrenches only (default: all)",
    )
    parser.add_argument("--json", action="store_true", help=JSON_HELP)


def add_case_arguments(parser: argparse.ArgumentParser) -> None:
    """The vehicle, the cases and the wrench set of an allocator benchmark (``bench alloc``,
    ``bench alloc-c``): ``VEHICLE``, ``--failed``, ``--count``, ``--seed``, ``--saturation``."""
    parser.add_argument(
        "vehicle",
        metavar="VEHICLE",
        nargs="?",
        default=DEFAULT_VEHICLE,
        help=f"a fixed-rotor vehicle (default {DEFAULT_VEHICLE})",
    )
    parser.add_argument(
        "--failed",
        metavar="IDS",
        default="3",
        help="rotors lost in the second case (default 3; '' or none for intact only)",
    )
    parser.add_argument(
        "--count", type=int, default=2000, metavar="N", help="wrenches per case (default 2000)"
    )
    parser.add_argument(
        "--seed", type=int, default=1, metavar="N", help="random seed of the wrenches (default 1)"
    )
    parser.add_argument(
        "--saturation",
        type=float,
        default=0.3,
        metavar="F",
        help="fraction of wrenches whose optimum has a rotor at a bound, 0..1 (default 0.3)",
    )


def check_case_arguments(args: argparse.Namespace) -> None:
    """The one check of the numbers of :func:`add_case_arguments` (``bench alloc``,
    ``alloc-c`` and ``alloc-arm``): at least 10 wrenches, a saturated share strictly between 0
    and 1, a seed >= 0."""
    count("--count", args.count, low=10, fix="give at least 10 wrenches, e.g. --count 2000")
    fraction("--saturation", args.saturation, open_ends=True)
    count("--seed", args.seed, low=0, fix="give a seed >= 0, e.g. --seed 1")


# --- the wrench set -----------------------------------------------------------------------------
def hover_center(vehicle) -> np.ndarray:
    """A hover wrench ``(m g d, 0)`` [N, N m]: ``d`` is the force direction of the input nearest
    mid-range with zero moment, ``u0 = B B^T u_mid`` (``B`` an orthonormal basis of ``ker F2`` by
    the one rank rule)."""
    mid = 0.5 * (vehicle.lower + vehicle.upper)
    F1, F2 = vehicle.force_matrix, vehicle.moment_matrix
    kernel = null_space(F2)
    u0 = kernel @ (kernel.T @ mid)
    force = F1 @ u0
    norm = float(np.linalg.norm(force))
    d = force / norm if norm > SOLVED_RTOL else np.array([0.0, 0.0, 1.0])
    return np.concatenate([vehicle.weight * d, np.zeros(3)])


def wrench_set(allocator, vehicle, count: int, seed: int, target: float):
    """``(wrenches (count x 6), scale, saturated fraction)``: the check's hover
    (:func:`hover_center`) plus scaled Gaussian noise
    (:func:`hoverkit.alloc.wrench_sets.noisy_wrenches`), the share of saturating optima
    from the Python ``allocator``."""

    def share(wrenches: np.ndarray) -> float:
        hits = 0
        for row in wrenches:
            allocator.allocate(np.ascontiguousarray(row))
            hits += bool(allocator.saturated)
        return hits / len(wrenches)

    return noisy_wrenches(share, vehicle, count, seed, target, center=hover_center(vehicle))


def reference(vehicle, wrenches: np.ndarray, eps: float):
    """Clarabel (tolerance 1e-12) refined on its face; ``(u (count x n), max KKT residual,
    number refined)``."""
    u_pref = preferred_input(vehicle, None)
    lo, hi = np.asarray(vehicle.lower), np.asarray(vehicle.upper)
    A = np.asarray(vehicle.wrench_matrix)
    out = np.zeros((len(wrenches), vehicle.n))
    worst, refined = 0.0, 0
    W = np.ones(6)
    for k, w in enumerate(wrenches):
        prob = wls_problem(A, lo, hi, w, weights=W, regularization=eps, preferred=u_pref)
        sol = solve_qp(prob, solver="clarabel", tolerance=BENCH_TIGHT_TOL)
        x = np.clip(sol.x, lo, hi)
        better = polish(prob, x)
        if better is not None:
            x, res = better
            refined += 1
        else:
            res = kkt_residual(prob, x)
        out[k] = x
        worst = max(worst, res)
    return out, worst, refined


# --- peers --------------------------------------------------------------------------------------
def _qp_data(vehicle, eps):
    A = np.asarray(vehicle.wrench_matrix)
    n = vehicle.n
    H = A.T @ A + eps * np.eye(n)
    G = A.T.copy()
    f0 = -eps * preferred_input(vehicle, None)
    return H, G, f0, np.asarray(vehicle.lower).copy(), np.asarray(vehicle.upper).copy()


def _osqp_call(H, G, f0, lo, hi):
    """OSQP set up once (warm-started, polished, ``eps = BENCH_OSQP_EPS``): ``call(w) -> u``."""
    import osqp
    from scipy import sparse

    n = len(lo)
    solver = osqp.OSQP()
    solver.setup(
        sparse.csc_matrix(np.triu(H)),
        f0.copy(),
        sparse.csc_matrix(np.eye(n)),
        lo,
        hi,
        eps_abs=BENCH_OSQP_EPS,
        eps_rel=BENCH_OSQP_EPS,
        warm_starting=True,
        verbose=False,
        max_iter=20000,
        **OSQP_POLISH,
    )

    def osqp_call(w, f0=f0, G=G, solver=solver):
        solver.update(q=f0 - G @ w)
        return osqp_solve(solver).x

    return osqp_call


def make_peers(names, full_vehicle, vehicle, failed, eps):
    """``[(name, call(w) -> u, slow, note)]`` for the case ``vehicle`` (= full minus failed)."""
    H, G, f0, lo, hi = _qp_data(vehicle, eps)
    n = vehicle.n
    peers, skipped = [], []
    keep = [full_vehicle.index(rid) for rid in vehicle.ids]
    if "hoverkit" in names:
        from hoverkit.alloc.realtime import RealtimeAllocator

        ra = RealtimeAllocator(full_vehicle, regularization=eps)
        ra.set_failed(failed)
        peers.append(("hoverkit RealtimeAllocator", ra.allocate, False, keep))
    if "daqp" in names:
        if importlib.util.find_spec("daqp") is None:
            skipped.append("daqp")
        else:
            import daqp

            tight = {"primal_tol": BENCH_TIGHT_TOL}
            for label, settings in (("", None), (f", primal_tol {BENCH_TIGHT_TOL:g}", tight)):
                model = daqp.Model()
                model.setup(H, f0.copy(), np.zeros((0, n)), hi, lo, np.zeros(n, dtype=np.int32))
                if settings:
                    model.settings = settings
                update, solve = model.update, model.solve

                def daqp_call(w, f0=f0, G=G, update=update, solve=solve):
                    update(f=f0 - G @ w)
                    return solve()[0]

                peers.append((f"daqp.Model (update+solve{label})", daqp_call, False, None))
    if "quadprog" in names:
        if importlib.util.find_spec("quadprog") is None:
            skipped.append("quadprog")
        else:
            import quadprog

            C = np.hstack([np.eye(n), -np.eye(n)])
            b = np.concatenate([lo, -hi])
            qp = quadprog.solve_qp

            def quadprog_call(w, f0=f0, G=G, H=H, C=C, b=b, qp=qp):
                return qp(H, G @ w - f0, C, b, 0)[0]

            peers.append(("quadprog.solve_qp", quadprog_call, True, None))
    if "osqp" in names:
        peers.append(("osqp (native, warm)", _osqp_call(H, G, f0, lo, hi), False, None))
    if "qpsolvers" in names:
        import qpsolvers  # importable: run() drops the peer otherwise

        for backend in qpsolvers.available_solvers:

            def qps_call(w, backend=backend, f0=f0, G=G, H=H, lo=lo, hi=hi):
                x = qpsolvers.solve_qp(H, f0 - G @ w, lb=lo, ub=hi, solver=backend)
                return np.full(len(lo), np.nan) if x is None else x

            peers.append((f"qpsolvers:{backend}", qps_call, True, None))
    if "daqp" in names or "osqp" in names or "qpsolvers" in names:

        def linear_term(w, f0=f0, G=G):
            return f0 - G @ w

        # not a solver: the part of each Python peer's call above that forms f = f0 - G w
        peers.append(("(numpy f0 - G w alone)", linear_term, False, False))
    if "pinv" in names:
        P = np.linalg.pinv(np.asarray(vehicle.wrench_matrix), rcond=RANK_RTOL)

        def pinv_call(w, P=P, lo=lo, hi=hi):
            return np.clip(P @ w, lo, hi)

        peers.append(("pinv + clip", pinv_call, False, None))
    return peers, skipped


def time_peer(call, wrenches, keep, n):
    """``(times ns, outputs)``: ``WARM_UP`` untimed calls, then one timed call per wrench."""
    outputs = np.zeros((len(wrenches), n))
    rows = [np.ascontiguousarray(w) for w in wrenches]
    for w in rows[:WARM_UP]:  # warm-up
        call(w)
    times = np.zeros(len(rows), dtype=np.int64)
    clock = time.perf_counter_ns
    enabled = gc.isenabled()
    gc.disable()
    try:
        for k, w in enumerate(rows):
            t0 = clock()
            u = call(w)
            t1 = clock()
            times[k] = t1 - t0
            if keep is not False:
                outputs[k] = u if keep is None else u[keep]
    finally:
        if enabled:
            gc.enable()
    return times, outputs


def timer_floor(count: int) -> float:
    """Median cost [ns] of ``perf_counter_ns`` around an empty call."""

    def nothing(w):
        return None

    clock = time.perf_counter_ns
    samples = []
    for _ in range(count):
        t0 = clock()
        nothing(None)
        samples.append(clock() - t0)
    return float(np.median(samples))


@contextlib.contextmanager
def quiet_stdout():
    """Send file descriptor 1 to /dev/null (OSQP prints "Polishing not needed" from C)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def run_case(full, failed, names, count, seed, target, slow_count, eps):
    from hoverkit.alloc.realtime import RealtimeAllocator

    vehicle = full.without(failed) if failed else full
    tuner = RealtimeAllocator(vehicle, regularization=eps)
    wrenches, scale, frac = wrench_set(tuner, vehicle, count, seed, target)
    ref, ref_residual, refined = reference(vehicle, wrenches, eps)
    peers, skipped = make_peers(names, full, vehicle, failed, eps)
    rows = []
    for name, call, slow, keep in peers:
        m = len(wrenches) if not slow or slow_count is None else min(slow_count, len(wrenches))
        with quiet_stdout(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # qpsolvers' conversion notes, OSQP's deprecations
            times, outputs = time_peer(call, wrenches[:m], keep, vehicle.n)
        err = np.abs(outputs - ref[:m])
        err = np.where(np.isnan(err), np.inf, err) if keep is not False else None
        rows.append(
            {
                "peer": name,
                "calls": int(m),
                "median_us": float(np.median(times)) / 1e3,
                "p99_us": float(np.percentile(times, 99)) / 1e3,
                "max_us": float(np.max(times)) / 1e3,
                "max_error_n": None if err is None else float(np.max(err)),
            }
        )
    by_name = {r["peer"]: r for r in rows}
    hk = by_name.get("hoverkit RealtimeAllocator")
    dq = by_name.get("daqp.Model (update+solve)")
    for r in rows:
        r["speedup_of_hoverkit"] = (r["median_us"] / hk["median_us"]) if hk else None
    return {
        "failed": sorted(failed),
        "rotors": vehicle.n,
        "wrenches": int(len(wrenches)),
        "noise_scale": scale,
        "saturated_fraction": frac,
        "reference_max_kkt_residual_n": ref_residual,
        "reference_refined": refined,
        "rows": rows,
        "skipped": skipped,
        "hoverkit_vs_daqp_median": (dq["median_us"] / hk["median_us"]) if hk and dq else None,
        "hoverkit_vs_daqp_p99": (dq["p99_us"] / hk["p99_us"]) if hk and dq else None,
    }


def run(args: argparse.Namespace) -> int:
    """Run the benchmark and print the table (or JSON)."""
    check_case_arguments(args)
    if args.slow_count is not None:
        count("--slow-count", args.slow_count, low=1, fix="give a positive number of calls")
    names = {s.strip() for s in args.peers.split(",") if s.strip()}
    unknown = sorted(names - set(PEERS))
    if unknown:
        raise OptionError(f"--peers: unknown peer(s) {unknown}; choose from {', '.join(PEERS)}")
    if "qpsolvers" in names and not _importable("qpsolvers"):
        print(
            "hoverkit bench alloc: peer qpsolvers skipped (not importable; it comes with the "
            "bench extra: pip install 'hoverkit[bench]')",
            file=sys.stderr,
        )
        names.discard("qpsolvers")
    full = load_vehicle(args.vehicle)
    if full.tiltable:
        raise OptionError(
            f"{full.name} has tiltable units; the real-time allocator (and this "
            "benchmark) is for fixed-rotor vehicles"
        )
    failed = parse_ids(args.failed) if args.failed else []
    for rid in failed:
        full.index(rid)
    eps = WLS_REGULARIZATION
    cases = [()] + ([tuple(failed)] if failed else [])
    floor = timer_floor(20000)
    results = [
        run_case(full, set(c), names, args.count, args.seed, args.saturation, args.slow_count, eps)
        for c in cases
    ]
    report = {
        "vehicle": full.name,
        "regularization": eps,
        "seed": args.seed,
        "timer_floor_ns": floor,
        "cases": results,
    }
    if args.json:
        print_json(report)
        return EXIT_OK
    print_table(report)
    return EXIT_OK


def print_table(report: dict) -> None:
    """The readable form of ``report`` (what ``--json`` prints)."""
    print(
        f"hoverkit bench alloc: {report['vehicle']}, wls QP (eps = {report['regularization']:g}), "
        f"seed {report['seed']}; per-call latency in us (timer floor "
        f"{report['timer_floor_ns']:.0f} ns included)"
    )
    for case in report["cases"]:
        label = f"rotor(s) {failed_label(case['failed'])} failed" if case["failed"] else "intact"
        print(
            f"\n{label}: {case['rotors']} rotors, {case['wrenches']} wrenches, "
            f"{100 * case['saturated_fraction']:.1f} % saturate a bound; reference max KKT "
            f"residual {case['reference_max_kkt_residual_n']:.1e} N "
            f"({case['reference_refined']} refined)"
        )
        body = [
            (
                r["peer"],
                r["calls"],
                f"{r['median_us']:.2f}",
                f"{r['p99_us']:.2f}",
                f"{r['max_us']:.1f}",
                _err(r["max_error_n"]),
                f"{r['speedup_of_hoverkit']:.1f}x" if r["speedup_of_hoverkit"] else "-",
            )
            for r in case["rows"]
        ]
        header = ["peer", "calls", "median", "p99", "max", "max error N", "hoverkit faster by"]
        print(table(header, body))
        if case["hoverkit_vs_daqp_median"]:
            print(
                f"hoverkit vs daqp.Model: {case['hoverkit_vs_daqp_median']:.2f}x (median), "
                f"{case['hoverkit_vs_daqp_p99']:.2f}x (p99)"
            )
        if case["skipped"]:
            print(f"skipped (not installed): {', '.join(case['skipped'])}")


def _importable(module: str) -> bool:
    """Whether ``import module`` works (installed and loadable, not only found)."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def _err(x: float | None) -> str:
    if x is None:
        return "-"
    return "inf" if not math.isfinite(x) else f"{x:.1e}"
