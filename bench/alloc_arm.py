"""``hoverkit bench alloc-arm [VEHICLE]``: the float32 allocator on a Cortex-M, in QEMU.

The generated allocator (``hoverkit export --c --float32``, built with ``-DHK_SINGLE_FPU=1``
and ``-Wdouble-promotion -Werror``) and, with ``--daqp DIR``, DAQP's C solver in single
precision (``-DDAQP_SINGLE_PRECISION``, built in the temporary folder from DIR's sources, the
same code-generation flags) run as bare-metal images on QEMU's MPS2 boards
(:mod:`hoverkit.export.arm_driver`): the Cortex-M4F (``mps2-an386``) and the Cortex-M7
(``mps2-an500``).  Both solve the ``wls`` QP of the healthy rotors on the same seeded wrenches
(:func:`~hoverkit.export.c_driver.saturating_wrenches`), intact and with each single rotor
failed (``--failed`` for one case); DAQP is set up once per case and, per call, gets
``f = f0 - G w`` (``daqp_update_ldp``) and ``daqp_solve``, warm-started, as in ``bench
alloc-c``.  Reported per solver and core: instructions per call (median, p99, worst), counted
by a TCG plugin -- every executed guest instruction between two ``bench_mark()`` calls, less
two marks back to back: deterministic, independent of the host's load (not cycles: QEMU
models no pipeline or memory wait states); ``.text`` and ``.rodata`` the linker keeps of the
solver's objects; the deepest stack of its entry points from ``-fstack-usage``; the largest
thrust difference against hoverkit's Python allocator (double) [N].
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np

from hoverkit.alloc.realtime import RealtimeAllocator
from hoverkit.bench.alloc import check_case_arguments
from hoverkit.bench.work_folder import work_folder
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.options import JSON_HELP, parse_ids
from hoverkit.cli.render import print_json, table
from hoverkit.errors import OptionError
from hoverkit.export import arm_driver
from hoverkit.export.c_driver import build_c_allocator, saturating_wrenches
from hoverkit.export.c_export import export_c
from hoverkit.formats.loading import load_vehicle
from hoverkit.numerics.tolerances import WLS_REGULARIZATION

#: the guests' output helpers: a word as 8 hex digits and a space, a float's bits
GUEST_HELPERS = r"""
static char *hex(char *p, uint32_t v)
{
    int i;
    for (i = 7; i >= 0; i--) *p++ = "0123456789abcdef"[(v >> (4 * i)) & 15u];
    *p++ = ' ';
    return p;
}

static uint32_t bits(float x)
{
    union { float f; uint32_t u; } c;
    c.f = x;
    return c.u;
}
""".lstrip("\n")

HK_GUEST = (
    r"""
#include <stdint.h>
#include "hk_alloc.h"
#include "bench_data.h"
void bench_mark(void);
void bench_puts(const char *s);

"""
    + GUEST_HELPERS
    + r"""
int main(void)
{
    static hk_allocator a; /* caller-owned state */
    static char line[16 + 9 * HK_N + 4];
    int c, k, i;
    hk_init(&a);
    bench_mark();
    bench_mark();
    for (c = 0; c < BENCH_CASES; c++) {
        bench_mark();
        hk_set_failed(&a, bench_mask[c]);
        bench_mark();
        for (k = 0; k < BENCH_COUNT; k++) {
            hk_real u[HK_N];
            char *p = line;
            int status;
            bench_mark();
            status = hk_allocate(&a, bench_w[k], u);
            bench_mark();
            p = hex(p, (uint32_t)status);
            for (i = 0; i < HK_N; i++) p = hex(p, bits(u[i]));
            *p++ = '\n';
            *p = 0;
            bench_puts(line);
        }
    }
    return 0;
}
"""
)

DAQP_GUEST = (
    r"""
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "api.h"
#include "bench_data.h"
void bench_mark(void);
void bench_puts(const char *s);

"""
    + GUEST_HELPERS
    + r"""
int main(void)
{
    static char line[16 + 9 * 32 + 4];
    int c, k, j;
    bench_mark();
    bench_mark();
    for (c = 0; c < BENCH_CASES; c++) {
        const int nr = bench_rotors[c];
        const float *H = bench_H[c], *f0 = bench_f0[c], *G = bench_G[c];
        DAQPProblem qp = {0};
        DAQPWorkspace work = {0};
        DAQPResult res = {0};
        float *f = malloc(sizeof(float) * nr), *lam = malloc(sizeof(float) * nr);
        float *x = malloc(sizeof(float) * nr), *lo = malloc(sizeof(float) * nr);
        float *hi = malloc(sizeof(float) * nr), *Hc = malloc(sizeof(float) * nr * nr);
        int *sense = calloc(nr, sizeof(int)), flag;
        memcpy(lo, bench_lo[c], sizeof(float) * nr);
        memcpy(hi, bench_hi[c], sizeof(float) * nr);
        memcpy(Hc, H, sizeof(float) * nr * nr);
        memcpy(f, f0, sizeof(float) * nr);
        qp.n = nr; qp.m = nr; qp.ms = nr; qp.H = Hc; qp.f = f; qp.A = NULL;
        qp.bupper = hi; qp.blower = lo; qp.sense = sense;
        res.x = x; res.lam = lam;
        bench_mark();
        flag = setup_daqp(&qp, &work, NULL);
        bench_mark();
        if (flag < 0) { bench_puts("daqp setup failed\n"); return 3; }
        for (k = 0; k < BENCH_COUNT; k++) {
            const float *w = bench_w[k];
            char *p = line;
            bench_mark();
            for (j = 0; j < nr; j++) {
                const float *g = G + 6 * j;
                f[j] = f0[j] - (g[0] * w[0] + g[1] * w[1] + g[2] * w[2] + g[3] * w[3] +
                                g[4] * w[4] + g[5] * w[5]);
            }
            daqp_update_ldp(DAQP_UPDATE_v, &work, &qp);
            daqp_solve(&res, &work);
            bench_mark();
            p = hex(p, (uint32_t)(res.exitflag + 16));
            for (j = 0; j < nr; j++) p = hex(p, bits(x[j]));
            *p++ = '\n';
            *p = 0;
            bench_puts(line);
        }
        free_daqp_workspace(&work);
        free_daqp_ldp(&work);
        free(f); free(lam); free(x); free(lo); free(hi); free(Hc); free(sense);
    }
    return 0;
}
"""
)

#: the entry points whose deepest stack is reported
HK_ENTRIES = ("hk_init", "hk_set_failed", "hk_allocate")
DAQP_ENTRIES = ("setup_daqp", "daqp_update_ldp", "daqp_solve")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``hoverkit bench alloc-arm``."""
    parser.add_argument(
        "vehicle", nargs="?", default="tilted-hexarotor", help="bundled name or vehicle file"
    )
    parser.add_argument("--count", type=int, default=2000, help="wrenches per case (default 2000)")
    parser.add_argument("--seed", type=int, default=1, help="wrench seed (default 1)")
    parser.add_argument(
        "--saturation",
        type=float,
        default=0.3,
        help="share of the intact wrenches whose optimum holds a bound (default 0.3)",
    )
    parser.add_argument(
        "--failed",
        metavar="IDS",
        help="one case with these rotors failed besides the intact one (default: every single "
        "failure)",
    )
    parser.add_argument(
        "--core",
        choices=(*arm_driver.CORES, "all"),
        default="all",
        help="the core: cortex-m4f (mps2-an386), cortex-m7 (mps2-an500) or all (default all)",
    )
    parser.add_argument(
        "--daqp",
        metavar="DIR",
        help="DAQP's C sources (DIR/src/*.c, DIR/include): count DAQP in single precision too "
        "(default: hk_allocate only)",
    )
    parser.add_argument(
        "--keep", metavar="DIR", help="build in DIR and keep it (default: a temporary folder)"
    )
    parser.add_argument("--json", action="store_true", help=JSON_HELP)


def _hex(x: float) -> str:
    return float(np.float32(x)).hex() + "f"


def _floats(name: str, values, ctype: str = "float") -> str:
    flat = np.asarray(values, dtype=float).ravel()
    body = ",".join(_hex(v) for v in flat) or "0"
    return f"static const {ctype} {name}[{max(len(flat), 1)}] = {{{body}}};\n"


def bench_data(vehicle, wrenches: np.ndarray, cases, eps: float) -> str:
    """``bench_data.h``: the wrenches (float), each case's failure mask and its healthy
    rotors' QP for DAQP (H, f0, G = A^T, bounds)."""
    out = [
        f"#define BENCH_COUNT {len(wrenches)}\n#define BENCH_CASES {len(cases)}\n",
        "static const float bench_w[BENCH_COUNT][6] = {"
        + ",".join("{" + ",".join(_hex(v) for v in w) + "}" for w in wrenches)
        + "};\n",
        "static const uint32_t bench_mask[BENCH_CASES] = {"
        + ",".join(f"{sum(1 << vehicle.index(r) for r in c)}u" for c in cases)
        + "};\n",
    ]
    names = {"H": [], "f0": [], "G": [], "lo": [], "hi": []}
    rotors = []
    for k, case in enumerate(cases):
        sub = vehicle.without(case) if case else vehicle
        A = np.asarray(sub.wrench_matrix)
        lo, hi = np.asarray(sub.lower, float), np.asarray(sub.upper, float)
        blocks = {
            "H": A.T @ A + eps * np.eye(sub.n),
            "f0": -eps * 0.5 * (lo + hi),
            "G": A.T,
            "lo": lo,
            "hi": hi,
        }
        for key, values in blocks.items():
            out.append(_floats(f"bench_{key}{k}", values))
            names[key].append(f"bench_{key}{k}")
        rotors.append(sub.n)
    for key, items in names.items():
        out.append(f"static const float *const bench_{key}[BENCH_CASES] = {{{','.join(items)}}};\n")
    out.append(f"static const int bench_rotors[BENCH_CASES] = {{{','.join(map(str, rotors))}}};\n")
    return "".join(out)


_RESULT = re.compile(r"[0-9a-f]{8}( [0-9a-f]{8})+ ?")


def _parse(output: str, count: int, cases: int):
    """``(status (cases x count), u rows)`` of a guest's lines."""
    lines = [ln.split() for ln in output.splitlines() if _RESULT.fullmatch(ln)]
    if len(lines) != count * cases:
        raise OptionError(f"the guest printed {len(lines)} results, not {count * cases}")
    status = np.array([int(ln[0], 16) for ln in lines]).reshape(cases, count)
    rows = [
        np.array([int(x, 16) for x in ln[1:]], dtype=np.uint32).view(np.float32) for ln in lines
    ]
    return status, rows


def _counts(marks: list[int], cases: int, count: int):
    """Per-call instruction counts (cases x count) and the set-up counts per case."""
    base = marks[1] - marks[0]
    per_case = 2 + 2 * count
    expected = 2 + cases * per_case
    if len(marks) != expected:
        raise OptionError(f"{len(marks)} marks recorded, {expected} expected")
    calls = np.zeros((cases, count), dtype=np.int64)
    setup = np.zeros(cases, dtype=np.int64)
    for c in range(cases):
        m = marks[2 + c * per_case : 2 + (c + 1) * per_case]
        setup[c] = m[1] - m[0] - base
        calls[c] = np.array(m[3::2]) - np.array(m[2::2]) - base
    return calls, setup


def _stats(calls: np.ndarray) -> dict:
    flat = calls.ravel()
    return {
        "median": float(np.median(flat)),
        "p99": float(np.percentile(flat, 99)),
        "worst": int(flat.max()),
    }


def run(args: argparse.Namespace) -> int:
    """Build, run in QEMU and print the table (or JSON)."""
    check_case_arguments(args)
    reason = arm_driver.missing_tools()
    if reason:
        raise OptionError(f"bench alloc-arm: {reason}")
    if args.daqp is not None and not (Path(args.daqp) / "include" / "api.h").is_file():
        raise OptionError(f"--daqp {args.daqp}: no DAQP C sources there (want include/api.h)")
    vehicle = load_vehicle(args.vehicle)
    if args.failed:
        failed = tuple(parse_ids(args.failed))
        for rid in failed:
            vehicle.index(rid)
        cases = [(), failed]
    else:
        cases = [()] + [(rid,) for rid in vehicle.ids]
    cores = list(arm_driver.CORES) if args.core == "all" else [args.core]
    with work_folder(args.keep, "hoverkit-bench-arm-") as work:
        report = bench(vehicle, cases, cores, args, work)
    if args.json:
        print_json(report)
    else:
        print_table(report)
    return EXIT_OK


def python_reference(vehicle, wrenches: np.ndarray, cases) -> list[np.ndarray]:
    """hoverkit's Python allocator (double) on each case: thrusts (count x n) [N]."""
    ra = RealtimeAllocator(vehicle)
    out = []
    for case in cases:
        ra.set_failed(case)
        out.append(np.array([ra.allocate(w).copy() for w in wrenches]))
    return out


def bench(vehicle, cases, cores, args, work: Path) -> dict:
    """Build and run every solver on every core; the report."""
    eps = WLS_REGULARIZATION
    host, _ = build_c_allocator(vehicle, work / "host", float32=True)
    wrenches, scale, fraction = saturating_wrenches(
        host, vehicle, args.count, args.seed, args.saturation
    )
    reference = python_reference(vehicle, wrenches, cases)
    summary = export_c(vehicle, work / "hk", float32=True)
    (work / "hk" / "bench_data.h").write_text(bench_data(vehicle, wrenches, cases, eps))
    (work / "hk" / "guest.c").write_text(HK_GUEST)
    (work / "startup.c").write_text(arm_driver.STARTUP)
    plugin = arm_driver.build_plugin(work / "plugin")
    report = {
        "vehicle": vehicle.name,
        "rotors": vehicle.n,
        "strategy": summary.strategy,
        "wrenches": args.count,
        "seed": args.seed,
        "noise_scale": scale,
        "saturated_fraction": fraction,
        "cases": [list(c) for c in cases],
        "method": "QEMU TCG plugin: executed guest instructions between bench_mark() calls, "
        "less two back-to-back marks",
        "cores": [],
    }
    for core in cores:
        entry = {"core": core, "machine": arm_driver.CORES[core]["machine"], "solvers": []}
        entry["solvers"].append(_run_hk(vehicle, cases, core, work, plugin, reference, args))
        if args.daqp:
            entry["solvers"].append(_run_daqp(vehicle, cases, core, work, plugin, reference, args))
        report["cores"].append(entry)
    return report


def _run_hk(vehicle, cases, core, work, plugin, reference, args) -> dict:
    folder = work / f"hk-{core}"
    folder.mkdir(exist_ok=True)
    hk = arm_driver.compile_objects(
        [work / "hk" / "hk_alloc.c"], folder, core, arm_driver.STRICT_FLAGS
    )
    rest = arm_driver.compile_objects(
        [work / "hk" / "guest.c", work / "startup.c"],
        folder,
        core,
        (*arm_driver.BUILD_FLAGS, "-DHK_SINGLE_FPU=1"),
        include=[work / "hk"],
    )
    elf = arm_driver.link_image(hk + rest, folder, core, "hk")
    output, marks = arm_driver.run_image(elf, core, plugin)
    calls, setup = _counts(marks, len(cases), args.count)
    status, rows = _parse(output, args.count, len(cases))
    errors = []
    for c, _case in enumerate(cases):
        u = np.array(rows[c * args.count : (c + 1) * args.count], dtype=float)
        errors.append(float(np.max(np.abs(u - reference[c]))))
    stack, chain = arm_driver.worst_stack(folder, HK_ENTRIES)
    return {
        "solver": "hk_allocate",
        **_stats(calls),
        "per_case": [_stats(calls[c]) for c in range(len(cases))],
        "setup_instructions": [int(s) for s in setup],
        "max_error_n": max(errors),
        "max_error_per_case_n": errors,
        **arm_driver.section_sizes(folder / "hk.map", hk),
        "stack_bytes": stack,
        "stack_chain": chain,
        "stack_measured_bytes": arm_driver.measured_stack(output),
    }


def _run_daqp(vehicle, cases, core, work, plugin, reference, args) -> dict:
    folder = work / f"daqp-{core}"
    folder.mkdir(exist_ok=True)
    root = Path(args.daqp)
    (folder / "guest.c").write_text(DAQP_GUEST)
    flags = (*arm_driver.BUILD_FLAGS, "-DDAQP_SINGLE_PRECISION")
    daqp = arm_driver.compile_objects(
        sorted(root.glob("src/*.c")), folder, core, flags, include=[root / "include"]
    )
    rest = arm_driver.compile_objects(
        [folder / "guest.c", work / "startup.c"],
        folder,
        core,
        flags,
        include=[root / "include", work / "hk"],
    )
    elf = arm_driver.link_image(daqp + rest, folder, core, "daqp")
    output, marks = arm_driver.run_image(elf, core, plugin)
    calls, setup = _counts(marks, len(cases), args.count)
    status, rows = _parse(output, args.count, len(cases))
    errors = []
    for c, case in enumerate(cases):
        keep = [vehicle.index(r) for r in vehicle.ids if r not in case]
        u = np.array(rows[c * args.count : (c + 1) * args.count], dtype=float)
        errors.append(float(np.max(np.abs(u - reference[c][:, keep]))))
    stack, chain = arm_driver.worst_stack(folder, DAQP_ENTRIES)
    return {
        "solver": "DAQP (C, single)",
        **_stats(calls),
        "per_case": [_stats(calls[c]) for c in range(len(cases))],
        "setup_instructions": [int(s) for s in setup],
        "max_error_n": max(errors),
        "max_error_per_case_n": errors,
        "not_optimal": int(np.sum(status - 16 < 1)),
        **arm_driver.section_sizes(folder / "daqp.map", daqp),
        "stack_bytes": stack,
        "stack_chain": chain,
        "stack_measured_bytes": arm_driver.measured_stack(output),
    }


def print_table(report: dict) -> None:
    """The readable form of ``report`` (what ``--json`` prints)."""
    print(
        f"hoverkit bench alloc-arm: {report['vehicle']} ({report['rotors']} rotors, "
        f"{report['strategy']} strategy, float), {report['wrenches']} wrenches per case "
        f"({100 * report['saturated_fraction']:.1f} % of the intact ones saturate), "
        f"{len(report['cases'])} cases (intact and each failure), seed {report['seed']}; "
        f"instructions per call by {report['method']}"
    )
    for core in report["cores"]:
        print(f"\n{core['core']} ({core['machine']})")
        body = [
            (
                s["solver"],
                f"{s['median']:.0f}",
                f"{s['p99']:.0f}",
                s["worst"],
                s["text"],
                s["rodata"],
                "-" if s["stack_bytes"] is None else s["stack_bytes"],
                s["stack_measured_bytes"],
                f"{s['max_error_n']:.1e}",
            )
            for s in core["solvers"]
        ]
        print(
            table(
                [
                    "solver",
                    "median",
                    "p99",
                    "worst",
                    "text B",
                    "rodata B",
                    "stack B",
                    "run stack B",
                    "vs Py N",
                ],
                body,
            )
        )
        if len(core["solvers"]) > 1:
            hk, dq = core["solvers"][0], core["solvers"][1]
            print(
                f"hk_allocate: {dq['median'] / hk['median']:.1f}x fewer instructions than DAQP "
                f"at the median, {dq['worst'] / hk['worst']:.1f}x at the worst"
            )
