"""``hoverkit bench alloc-c [VEHICLE]``: the generated C allocator against DAQP's C solver.

One C harness (compiled here with ``-O2``) runs ``hk_allocate`` (``hoverkit export --c``) and,
when ``--daqp DIR`` gives DAQP's C sources (``DIR/src/*.c``, ``DIR/include``; a peer, not a
dependency), DAQP's dual active-set solver on the same ``wls`` QP
``min 1/2 u^T H u + (f0 - G w)^T u``, ``lower <= u <= upper`` (``H = A^T A + eps I``,
``G = A^T``, ``f0 = -eps u_pref``) and the same seeded wrenches, in the same order, for the intact
vehicle and with ``--failed`` rotors lost (DAQP solves the QP of the healthy rotors, set up
once per case; per call ``f = f0 - G w``, ``daqp_update_ldp(DAQP_UPDATE_v)``, ``daqp_solve``:
warm-started from its previous working set, as ``daqp.Model`` is).  Each call is timed with
``clock_gettime(CLOCK_MONOTONIC)`` after a warm-up pass; the median cost of the two clock
reads (measured back to back) is subtracted.  Reported per solver: median / p99 / max per call
[us], iterations (hk's observed maximum against its stated bound), and the largest input error
[N] against the exact reference (:func:`face_reference`: the optimum on a face solved exactly
and proven by the KKT conditions); and ``size`` of the compiled ``hk_alloc.o``.

``--ring N`` times an N-rotor ring of alternately tilted rotors (N = 3..32;
:func:`hoverkit.export.c_driver.ring_vehicle`) instead: the online strategy beyond the bundled
vehicles.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

import numpy as np

from hoverkit.alloc.allocation import allocate
from hoverkit.arguments import count
from hoverkit.bench.alloc import add_case_arguments, check_case_arguments
from hoverkit.bench.work_folder import work_folder
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.options import JSON_HELP, parse_ids
from hoverkit.cli.render import print_json, table
from hoverkit.errors import OptionError
from hoverkit.export.c_driver import (
    build_c_allocator,
    compile_c,
    ring_vehicle,
    saturating_wrenches,
)
from hoverkit.feasibility.audit import failed_label
from hoverkit.formats.loading import load_vehicle
from hoverkit.numerics.tolerances import SOLVED_RTOL, WLS_REGULARIZATION
from hoverkit.vocabulary import STRATEGIES

WARM_UP = 1  # untimed passes over the wrenches before the timed one

_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <stdint.h>
#include <time.h>
#include "hk_alloc.h"
#if WITH_DAQP
#include "api.h"
#include "utils.h"
#endif

static int64_t now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static int cmp64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void readn(FILE *f, void *p, size_t size, size_t n)
{
    if (fread(p, size, n, f) != n) { fprintf(stderr, "short input\n"); exit(2); }
}

int main(int argc, char **argv)
{
    FILE *in = fopen(argv[1], "rb"), *out = fopen(argv[2], "wb");
    int32_t head[4];
    int count, ncases, warm, c, k, pass, i;
    double *wr;
    int64_t *ns, overhead, *probe;
    hk_allocator a;
    (void)argc;
    readn(in, head, 4, 4);
    count = head[0]; ncases = head[1]; warm = head[2];
    wr = malloc(sizeof(double) * 6 * count);
    readn(in, wr, sizeof(double), 6 * (size_t)count);
    ns = malloc(sizeof(int64_t) * count);
    probe = malloc(sizeof(int64_t) * count);
    for (k = 0; k < count; k++) { int64_t t0 = now_ns(); probe[k] = now_ns() - t0; }
    qsort(probe, count, sizeof(int64_t), cmp64);
    overhead = probe[count / 2];
    fwrite(&overhead, 8, 1, out);
    hk_init(&a);
    for (c = 0; c < ncases; c++) {
        uint32_t mask;
        int32_t nr;
        double *u = malloc(sizeof(double) * HK_N * count);
        int32_t *it = malloc(sizeof(int32_t) * count), *st = malloc(sizeof(int32_t) * count);
        double *H, *f0, *G, *lo, *hi, *ud;
        readn(in, &mask, 4, 1);
        readn(in, &nr, 4, 1);
        H = malloc(sizeof(double) * nr * nr); f0 = malloc(sizeof(double) * nr);
        G = malloc(sizeof(double) * nr * 6); lo = malloc(sizeof(double) * nr);
        hi = malloc(sizeof(double) * nr); ud = malloc(sizeof(double) * nr * count);
        readn(in, H, 8, (size_t)nr * nr); readn(in, f0, 8, nr); readn(in, G, 8, (size_t)nr * 6);
        readn(in, lo, 8, nr); readn(in, hi, 8, nr);
        hk_set_failed(&a, mask);
        for (pass = 0; pass <= warm; pass++) {
            for (k = 0; k < count; k++) {
                hk_real w[6], x[HK_N];
                int64_t t0;
                for (i = 0; i < 6; i++) w[i] = (hk_real)wr[6 * k + i];
                t0 = now_ns();
                st[k] = hk_allocate(&a, w, x);
                ns[k] = now_ns() - t0 - overhead;
                for (i = 0; i < HK_N; i++) u[HK_N * k + i] = (double)x[i];
                it[k] = a.iterations;
            }
        }
        fwrite(ns, 8, count, out); fwrite(u, 8, (size_t)HK_N * count, out);
        fwrite(it, 4, count, out); fwrite(st, 4, count, out);
#if WITH_DAQP
        {
            DAQPProblem qp = {0};
            DAQPWorkspace work = {0};
            DAQPResult res = {0};
            double *f = malloc(sizeof(double) * nr), *lam = malloc(sizeof(double) * nr);
            double *x = malloc(sizeof(double) * nr);
            int *sense = calloc(nr, sizeof(int)), flag, j;
            qp.n = nr; qp.m = nr; qp.ms = nr; qp.H = H; qp.f = f; qp.A = NULL;
            qp.bupper = hi; qp.blower = lo; qp.sense = sense;
            memcpy(f, f0, sizeof(double) * nr);
            res.x = x; res.lam = lam;
            flag = setup_daqp(&qp, &work, NULL);
            if (flag < 0) { fprintf(stderr, "daqp setup failed: %d\n", flag); return 3; }
            for (pass = 0; pass <= warm; pass++) {
                for (k = 0; k < count; k++) {
                    const double *w = wr + 6 * k;
                    int64_t t0 = now_ns();
                    for (j = 0; j < nr; j++) {
                        const double *g = G + 6 * j;
                        f[j] = f0[j] - (g[0] * w[0] + g[1] * w[1] + g[2] * w[2] + g[3] * w[3] +
                                        g[4] * w[4] + g[5] * w[5]);
                    }
                    daqp_update_ldp(DAQP_UPDATE_v, &work, &qp);
                    daqp_solve(&res, &work);
                    ns[k] = now_ns() - t0 - overhead;
                    for (j = 0; j < nr; j++) ud[(size_t)nr * k + j] = x[j];
                    it[k] = res.iter;
                    st[k] = res.exitflag;
                }
            }
            fwrite(ns, 8, count, out); fwrite(ud, 8, (size_t)nr * count, out);
            fwrite(it, 4, count, out); fwrite(st, 4, count, out);
            free_daqp_workspace(&work);
            free_daqp_ldp(&work);
        }
#endif
    }
    fclose(out);
    return 0;
}
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``hoverkit bench alloc-c``."""
    add_case_arguments(parser)
    parser.add_argument(
        "--ring",
        type=int,
        metavar="N",
        help="time an N-rotor ring of alternately tilted rotors (3..32) instead of VEHICLE, "
        "for the online strategy beyond the bundled vehicles (default: off)",
    )
    parser.add_argument(
        "--daqp",
        metavar="DIR",
        help="DAQP's C sources (DIR/src/*.c and DIR/include): time DAQP's solver on the same "
        "QP and wrenches (default: hk_allocate only)",
    )
    parser.add_argument(
        "--tables",
        choices=STRATEGIES,
        default="auto",
        help="strategy of the generated allocator, as hoverkit export --tables: auto (tables "
        "up to 64 KB), all (free-set tables), none (online factorisation) (default auto)",
    )
    parser.add_argument(
        "--float32",
        action="store_true",
        help="time the float build of hk_allocate (default: double)",
    )
    parser.add_argument(
        "--keep",
        metavar="DIR",
        help="build in DIR and keep the harness, generated code and binaries there (default: a "
        "temporary folder, removed)",
    )
    parser.add_argument("--json", action="store_true", help=JSON_HELP)


def bench_vehicle(args: argparse.Namespace):
    """``--ring N`` as :func:`ring_vehicle`, else ``VEHICLE`` through ``load_vehicle``."""
    if args.ring is not None:
        return ring_vehicle(count("--ring", args.ring, low=3, high=32, fix="e.g. --ring 16"))
    return load_vehicle(args.vehicle)


def _check(args: argparse.Namespace) -> None:
    check_case_arguments(args)
    if args.daqp is not None:
        root = Path(args.daqp)
        if not (root / "include" / "api.h").is_file() or not list(root.glob("src/*.c")):
            raise OptionError(
                f"--daqp {args.daqp}: no DAQP C sources there (want include/api.h and src/*.c); "
                "give the folder of DAQP's checkout"
            )


def _object_size(directory: Path) -> dict:
    """``size`` of ``hk_alloc.o`` (text, data, bss in bytes), compiled with -O2."""
    obj = directory / "hk_alloc_size.o"
    compile_c(
        [directory / "hk_alloc.c"],
        obj,
        flags=("-std=c99", "-O2", "-c"),
        include=[directory],
        libraries=(),
    )
    tool = shutil.which("size")
    if tool is None:
        return {"text": None, "data": None, "bss": None, "note": "no size tool on PATH"}
    lines = subprocess.run([tool, str(obj)], capture_output=True, text=True, check=True)
    text, data, bss = (int(x) for x in lines.stdout.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def _case_input(vehicle, failed: tuple, eps: float) -> bytes:
    """The mask and the healthy rotors' QP (H, f0, G, lower, upper) for the harness."""
    mask = sum(1 << vehicle.index(rid) for rid in failed)
    sub = vehicle.without(failed) if failed else vehicle
    A = np.asarray(sub.wrench_matrix)
    n = sub.n
    H = A.T @ A + eps * np.eye(n)
    f0 = -eps * 0.5 * (np.asarray(sub.lower) + np.asarray(sub.upper))
    parts = [np.array([mask], np.uint32).tobytes(), np.array([n], np.int32).tobytes()]
    for block in (H, f0, A.T, np.asarray(sub.lower, float), np.asarray(sub.upper, float)):
        parts.append(np.ascontiguousarray(block, dtype=float).tobytes())
    return b"".join(parts)


def face_reference(vehicle, wrenches: np.ndarray, guess: np.ndarray, eps: float):
    """The exact optimum of each wrench's QP: ``(u (count x n), largest KKT violation [N],
    wrenches that fell back to allocate)``.

    The face (which inputs sit at which bound) is read off ``guess``; on it the free inputs
    solve ``H_FF u_F = b_F - H_FB u_B`` (``b = A^T w + eps u_pref``), batched per face.  The
    KKT conditions (free inputs inside the bounds, each held bound's multiplier of the right
    sign, within ``SOLVED_RTOL`` of the gradient scale) then prove it the unique optimum of the
    strictly convex QP; a wrench whose face fails them gets ``allocate(..., method="wls")``.
    """
    A = np.asarray(vehicle.wrench_matrix)
    n = vehicle.n
    lo, hi = np.asarray(vehicle.lower, float), np.asarray(vehicle.upper, float)
    H = A.T @ A + eps * np.eye(n)
    b = wrenches @ A + eps * 0.5 * (lo + hi)
    at_lo, at_hi = guess <= lo, guess >= hi
    u = np.where(at_lo, lo, np.where(at_hi, hi, 0.0))
    faces, codes = np.unique(np.hstack([at_lo, at_hi]), axis=0, return_inverse=True)
    for code, face in enumerate(faces):
        rows = np.flatnonzero(codes.ravel() == code)
        free = ~(face[:n] | face[n:])
        F, B = np.flatnonzero(free), np.flatnonzero(~free)
        if len(F):
            rhs = b[np.ix_(rows, F)] - u[np.ix_(rows, B)] @ H[np.ix_(F, B)].T
            u[np.ix_(rows, F)] = np.linalg.solve(H[np.ix_(F, F)], rhs.T).T
    grad = u @ H - b  # the QP's gradient; held bounds need grad >= 0 at lower, <= 0 at upper
    scale = 1.0 + np.abs(b).max(axis=1, keepdims=True)
    tol = SOLVED_RTOL * scale
    free = ~(at_lo | at_hi)
    bad = (
        np.any(free & ((u < lo) | (u > hi)), axis=1)
        | np.any(at_lo & (grad < -tol), axis=1)
        | np.any(at_hi & (grad > tol), axis=1)
    )
    for k in np.flatnonzero(bad):
        u[k] = allocate(vehicle, wrenches[k], method="wls", regularization=eps).thrust
    violation = np.where(free, np.abs(grad), 0.0) / np.diag(H)
    return u, float(np.max(violation[~bad], initial=0.0)), int(np.sum(bad))


def _stats(ns: np.ndarray) -> dict:
    us = np.maximum(ns, 0) / 1e3
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(np.max(us)),
    }


def _read(buffer: memoryview, offset: int, dtype, count: int):
    values = np.frombuffer(buffer, dtype=dtype, count=count, offset=offset)
    return values, offset + values.nbytes


def run(args: argparse.Namespace) -> int:
    """Build the harness, run it, and print the table (or JSON)."""
    _check(args)
    vehicle = bench_vehicle(args)
    failed = tuple(parse_ids(args.failed)) if args.failed else ()
    for rid in failed:
        vehicle.index(rid)
    cases = [()] + ([failed] if failed else [])
    eps = WLS_REGULARIZATION
    with work_folder(args.keep, "hoverkit-bench-c-") as work:
        report = _bench(args, vehicle, cases, eps, work)
    if args.json:
        print_json(report)
    else:
        print_table(report)
    return EXIT_OK


def _bench(args, vehicle, cases, eps, work: Path) -> dict:
    c_alloc, summary = build_c_allocator(
        vehicle, work / "hk", tables=args.tables, float32=args.float32
    )
    wrenches, scale, fraction = saturating_wrenches(
        c_alloc, vehicle, args.count, args.seed, args.saturation
    )
    harness = work / "harness.c"
    harness.write_text(_HARNESS)
    sources = [harness, work / "hk" / "hk_alloc.c"]
    include = [work / "hk"]
    flags = ["-std=c99", "-O2", f"-DWITH_DAQP={1 if args.daqp else 0}"]
    if args.daqp:
        root = Path(args.daqp)
        sources += sorted(root.glob("src/*.c"))
        include.append(root / "include")
    exe = compile_c(sources, work / "harness", flags=flags, include=include)
    data = [np.array([args.count, len(cases), WARM_UP, 0], np.int32).tobytes()]
    data.append(np.ascontiguousarray(wrenches, dtype=float).tobytes())
    data += [_case_input(vehicle, c, eps) for c in cases]
    (work / "input.bin").write_bytes(b"".join(data))
    subprocess.run(
        [str(exe), str(work / "input.bin"), str(work / "output.bin")], check=True, timeout=600
    )
    buffer = memoryview((work / "output.bin").read_bytes())
    overhead, offset = _read(buffer, 0, np.int64, 1)
    results = []
    for case in cases:
        row, offset = _case_rows(args, vehicle, case, wrenches, eps, buffer, offset, summary)
        results.append(row)
    return {
        "vehicle": vehicle.name,
        "rotors": vehicle.n,
        "strategy": summary.strategy,
        "real": summary.real,
        "table_bytes": summary.table_bytes,
        "iteration_bound": summary.max_iterations,
        "worst_case_flops": summary.worst_case_flops,
        "object_size_bytes": _object_size(work / "hk"),
        "regularization": eps,
        "seed": args.seed,
        "wrenches": args.count,
        "noise_scale": scale,
        "saturated_fraction": fraction,
        "clock_overhead_ns": int(overhead[0]),
        "daqp": args.daqp,
        "cases": results,
    }


def _case_rows(args, vehicle, case, wrenches, eps, buffer, offset, summary):
    count, n = args.count, vehicle.n
    sub = vehicle.without(case) if case else vehicle
    keep = [vehicle.index(rid) for rid in sub.ids]
    rows = []
    ns, offset = _read(buffer, offset, np.int64, count)
    u, offset = _read(buffer, offset, np.float64, count * n)
    it, offset = _read(buffer, offset, np.int32, count)
    _st, offset = _read(buffer, offset, np.int32, count)
    u = u.reshape(count, n)[:, keep]
    ref, worst_kkt, fallbacks = face_reference(sub, wrenches, u, eps)
    err = float(np.max(np.abs(u - ref)))
    rows.append(
        {"solver": "hk_allocate", **_stats(ns), "max_iterations": int(it.max()), "max_error_n": err}
    )
    if args.daqp:
        ns, offset = _read(buffer, offset, np.int64, count)
        u, offset = _read(buffer, offset, np.float64, count * sub.n)
        it, offset = _read(buffer, offset, np.int32, count)
        st, offset = _read(buffer, offset, np.int32, count)
        err = float(np.max(np.abs(u.reshape(count, sub.n) - ref)))
        rows.append(
            {
                "solver": "DAQP (C)",
                **_stats(ns),
                "max_iterations": int(it.max()),
                "max_error_n": err,
                "not_optimal": int(np.sum(st < 1)),
            }
        )
    hk = rows[0]
    ratio = {
        key: (rows[1][key] / hk[key]) if len(rows) > 1 and hk[key] > 0 else None
        for key in ("median_us", "p99_us", "max_us")
    }
    return {
        "failed": list(case),
        "rotors": sub.n,
        "reference_max_stationarity_n": worst_kkt,
        "reference_fallbacks": fallbacks,
        "rows": rows,
        "daqp_over_hk": ratio,
    }, offset


def print_table(report: dict) -> None:
    """The readable form of ``report`` (what ``--json`` prints)."""
    size = report["object_size_bytes"]
    print(
        f"hoverkit bench alloc-c: {report['vehicle']} ({report['rotors']} rotors), "
        f"{report['strategy']} strategy in {report['real']}, {report['wrenches']} wrenches per "
        f"case ({100 * report['saturated_fraction']:.1f} % saturate a bound), seed "
        f"{report['seed']}; per call in us (clock overhead {report['clock_overhead_ns']} ns "
        "subtracted)"
    )
    print(
        f"hk_alloc.o: text {size['text']} B, data {size['data']} B, bss {size['bss']} B; "
        f"constant data {report['table_bytes']} B; iteration bound {report['iteration_bound']}, "
        f"worst case {report['worst_case_flops']} flops"
    )
    for case in report["cases"]:
        label = f"rotor(s) {failed_label(case['failed'])} failed" if case["failed"] else "intact"
        print(f"\n{label}: {case['rotors']} rotors")
        body = [
            (
                r["solver"],
                f"{r['median_us']:.3f}",
                f"{r['p99_us']:.3f}",
                f"{r['max_us']:.2f}",
                r["max_iterations"],
                f"{r['max_error_n']:.1e}",
            )
            for r in case["rows"]
        ]
        print(table(["solver", "median", "p99", "max", "iterations", "max error N"], body))
        ratio = case["daqp_over_hk"]
        if ratio["median_us"]:
            print(
                f"hk_allocate faster than DAQP by {ratio['median_us']:.1f}x (median), "
                f"{ratio['p99_us']:.1f}x (p99), {ratio['max_us']:.1f}x (max)"
            )
