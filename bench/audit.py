"""``hoverkit bench audit``: the failure audit of a 12-rotor tilted vehicle, hoverkit against a
straightforward cvxpy formulation, in the same run.

The vehicle: 12 rotors on a 0.5 m ring, alpha = +-30 deg alternating, beta = 10 deg, 8 N each,
4 kg (thrust-to-weight 2.4).  Every failure set of up to 3 rotors: 1 + 12 + 66 + 220 = 299 cases.

hoverkit: :func:`hoverkit.feasibility.audit.audit` (exact vertex method, constant-set search,
certificates; the force-set summary is left out, since the baseline computes no ODL either).
Baseline: for each case the margin with every rotor controlled (C empty) as a user would write
it with cvxpy: the LP ``max t s.t. F2 u = 0, F1 u = m g d, H bounds shrunk by
t`` over 64 hover directions ``d`` spread over the directions the zero-moment force can take,
plus seed directions that can hover, found from support points of the force set (cvxpy LPs
too: hovers in a small cap of directions are missed by sampling alone), then Nelder-Mead on the
best one (Clarabel, each problem built once with cvxpy Parameters).  The
baseline does less than hoverkit (no constant-set search, no certificates), so the ratio is
conservative.  Both C-empty margins are compared case by case.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
import warnings

import numpy as np

from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import EXIT_OK, EXIT_REQUIREMENT
from hoverkit.cli.options import JSON_HELP, add_jobs_argument, jobs_from_args
from hoverkit.cli.render import print_json, table
from hoverkit.feasibility.audit import audit, failure_sets
from hoverkit.feasibility.static.direction_search import force_subspace, hover_direction_seeds
from hoverkit.feasibility.static.hover_polytope import build_hover_problem, max_margin_hover
from hoverkit.feasibility.static.verdict import strict_margin
from hoverkit.formats.vehicle_file import parse_vehicle
from hoverkit.numerics.linalg import fibonacci_sphere
from hoverkit.numerics.tolerances import BENCH_MARGIN_ATOL, BENCH_SEARCH_FATOL, BENCH_SEARCH_XATOL

BENCH_VEHICLE = {
    "name": "tilted-dodecarotor",
    "mass": 4.0,
    "inertia": [0.12, 0.12, 0.22],
    "description": "benchmark vehicle: 12 rotors, alpha +-30 deg, beta 10 deg, 8 N each",
    "rotor_defaults": {"thrust": [0.0, 8.0], "hover_margin": 0.05, "drag_to_thrust": 0.016},
    "ring": {"count": 12, "radius": 0.5, "alpha": 30.0, "beta": 10.0},
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--max-failures",
        type=int,
        default=3,
        metavar="K",
        help="audit every failure set of up to K rotors (default 3: 299 sets of the 12-rotor "
        "vehicle)",
    )
    add_jobs_argument(parser)
    parser.add_argument(
        "--samples",
        type=int,
        default=64,
        metavar="N",
        help="hover directions the cvxpy baseline samples per case (default 64)",
    )
    parser.add_argument("--json", action="store_true", help=JSON_HELP)


class CvxpyMarginLP:
    """The baseline's directional margin LP, built once per case with a Parameter."""

    def __init__(self, problem):
        import cvxpy as cp

        self.cp = cp
        self.b = cp.Parameter(3)
        self.u = cp.Variable(problem.n)
        self.t = cp.Variable()
        cons = [
            problem.moment @ self.u == 0,
            problem.force @ self.u == self.b,
            self.u >= problem.lower + problem.slope * self.t,
            self.u <= problem.upper - problem.slope * self.t,
            self.t >= problem.t_min,
            self.t <= problem.t_max,
        ]
        self.problem = cp.Problem(cp.Maximize(self.t), cons)
        self.weight = problem.weight
        self.solves = 0

    def margin(self, d: np.ndarray) -> float:
        self.b.value = self.weight * d / np.linalg.norm(d)
        self.solves += 1
        try:
            with warnings.catch_warnings():  # an inaccurate answer is not counted (below)
                warnings.simplefilter("ignore")
                self.problem.solve(solver=self.cp.CLARABEL)
        except self.cp.SolverError:
            return -math.inf
        if self.problem.status != "optimal":  # "optimal_inaccurate" is no answer
            return -math.inf
        return float(self.t.value)


class CvxpySupportLP:
    """``argmax d^T F1 u`` over zero-moment inputs within bounds at ``t_min``, with cvxpy."""

    def __init__(self, problem):
        import cvxpy as cp

        self.cp = cp
        self.c = cp.Parameter(3)
        self.u = cp.Variable(problem.n)
        lo, hi = problem.bounds_at(problem.t_min)
        self.force = problem.force
        self.problem = cp.Problem(
            cp.Maximize(self.c @ (problem.force @ self.u)),
            [problem.moment @ self.u == 0, self.u >= lo, self.u <= hi],
        )

    def point(self, d: np.ndarray) -> np.ndarray | None:
        self.c.value = np.asarray(d, dtype=float)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.problem.solve(solver=self.cp.CLARABEL)
        except self.cp.SolverError:
            return None
        if self.problem.status != "optimal" or self.u.value is None:
            return None
        return self.force @ self.u.value


def baseline_margin(vehicle, samples: int) -> tuple[float, int]:
    """C-empty max margin by the cvxpy direction search (see the module docstring) and the
    number of LPs it solved."""
    from scipy.optimize import minimize

    problem = build_hover_problem(vehicle)
    lp = CvxpyMarginLP(problem)
    basis = force_subspace(problem)
    dim = basis.shape[1]
    if dim == 0:
        return -math.inf, 0
    if dim == 1:
        return max(lp.margin(basis[:, 0]), lp.margin(-basis[:, 0])), lp.solves
    if dim == 2:
        a = np.arange(samples) * 2 * math.pi / samples
        local = np.column_stack([np.cos(a), np.sin(a)])
    else:
        local = fibonacci_sphere(samples)
    dirs = local @ basis.T
    seeds = hover_direction_seeds(
        problem, dirs[:: max(1, samples // 16)], iterations=30, support=CvxpySupportLP(problem)
    )
    if seeds:
        dirs = np.vstack([dirs, seeds])
    values = np.array([lp.margin(d) for d in dirs])
    k = int(np.argmax(values))
    if not np.isfinite(values[k]):
        return -math.inf, lp.solves
    e = np.linalg.svd(dirs[k][None, :])[2][1:]  # two directions orthogonal to d_k

    def objective(x):
        v = lp.margin(dirs[k] + x @ e[: max(dim - 1, 1)])
        return -v if np.isfinite(v) else 1e6

    x0 = np.zeros(max(dim - 1, 1))
    res = minimize(
        objective,
        x0,
        method="Nelder-Mead",
        options={
            "xatol": BENCH_SEARCH_XATOL,
            "fatol": BENCH_SEARCH_FATOL,
            "maxiter": 120,
            "initial_simplex": np.vstack([x0, x0 + 0.01 * np.eye(len(x0))]),
        },
    )
    return max(values[k], -res.fun), lp.solves


def peer_available(module: str, peer: str) -> bool:
    """Whether the optional ``module`` a peer needs imports; if not, a one-line note on stderr
    says that ``peer`` is skipped (cvxpy comes with the ``bench`` extra)."""
    try:
        importlib.import_module(module)
    except ImportError:
        print(
            f"note: {module} is not installed: {peer} skipped (install the bench extra)",
            file=sys.stderr,
        )
        return False
    return True


def _check_options(args: argparse.Namespace) -> None:
    in_range("--max-failures", args.max_failures, 0, 11, hint="the bench vehicle has 12 rotors")
    in_range("--samples", args.samples, 1, None, hint="e.g. --samples 64")
    args.jobs = jobs_from_args(args, "bench audit")  # checked and capped at the cores


def _empty_margin(vehicle, case) -> float:
    """hoverkit's exact margin [N] of one case with every rotor controlled (C empty): the
    audit's when it reports it, else solved here (a hover with C not empty leaves C empty's
    margin at "at most the strict margin"; the comparison needs the number)."""
    s = case.static
    if s.constant_set == {} and s.bound_margin_n is not None:
        return s.bound_margin_n
    for attempt in s.attempts:
        if attempt["constant_set"] == [] and "bound_margin_at_most_n" not in attempt:
            return -math.inf if attempt["bound_margin_n"] is None else attempt["bound_margin_n"]
    if not s.attempts:  # a rank verdict: no margin at all
        return -math.inf
    return max_margin_hover(build_hover_problem(vehicle.without(case.failed))).margin


def _hoverkit_record(vehicle, sets, args: argparse.Namespace) -> tuple[dict, object]:
    """Time hoverkit's audit (all cores, then one process); its figures and the audit."""
    audit(vehicle.without(sets[-1]), max_failures=0, jobs=1, force_sets=False)  # warm-up
    t0 = time.perf_counter()
    ours = audit(vehicle, max_failures=args.max_failures, jobs=args.jobs, force_sets=False)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    ours_serial = audit(vehicle, max_failures=args.max_failures, jobs=1, force_sets=False)
    t_serial = time.perf_counter() - t0
    answered = sum(c.static.status in ("feasible", "infeasible") for c in ours.cases)
    constant_sizes: dict[int, int] = {}
    for c in ours.cases:
        if c.static.feasible:
            size = len(c.static.constant_set)
            constant_sizes[size] = constant_sizes.get(size, 0) + 1
    serial_same = all(
        a.static.bound_margin_n == b.static.bound_margin_n
        for a, b in zip(ours.cases, ours_serial.cases, strict=True)
    )
    record = {
        "vehicle": vehicle.name,
        "cases": len(sets),
        "max_failures": args.max_failures,
        "hoverkit_s": t_ours,
        "hoverkit_serial_s": t_serial,
        "serial_same": serial_same,
        "tolerates_failures": ours.tolerates_failures,
        "hoverkit_hover_cases": int(sum(c.static.feasible for c in ours.cases)),
        "hoverkit_exact_verdicts": int(answered),
        "hoverkit_constant_set_sizes": {str(k): v for k, v in sorted(constant_sizes.items())},
    }
    return record, ours


def _baseline_record(vehicle, sets, ours, samples: int) -> dict:
    """Time the cvxpy direction search over every case and compare its C-empty margins with
    hoverkit's (exact): they agree when every verdict is the same and the search never finds a
    better hover (it may stop short of the optimum)."""
    t0 = time.perf_counter()
    runs = [baseline_margin(vehicle.without(f), samples) for f in sets]
    t_base = time.perf_counter() - t0
    mine = np.array([_empty_margin(vehicle, c) for c in ours.cases])
    base = np.array([m for m, _ in runs])
    eps = np.array([strict_margin(vehicle.without(f)) for f in sets])
    both = np.isfinite(mine) & np.isfinite(base)
    same_inf = ~np.isfinite(mine) & ~np.isfinite(base)
    diff = np.abs(mine[both] - base[both])
    above = float(np.max(base[both] - mine[both], initial=0.0))  # search beat the exact value?
    verdicts = int(np.sum((mine > eps) == (base > eps)))  # strictly inside H (C empty)
    agree = bool(np.all(both | same_inf) and above <= BENCH_MARGIN_ATOL and verdicts == len(sets))
    return {
        "baseline_cvxpy_s": t_base,
        "verdicts_agree": verdicts,
        "baseline_lps": sum(n for _, n in runs),
        "max_margin_difference_n": float(diff.max(initial=0.0)),
        "baseline_above_hoverkit_n": above,
        "cases_within_1e-6_n": int(np.sum(diff <= BENCH_MARGIN_ATOL)) + int(same_inf.sum()),
        "baseline_agrees": agree,
    }


def _print_report(record: dict) -> None:
    n, t_ours, t_serial = record["cases"], record["hoverkit_s"], record["hoverkit_serial_s"]
    print(
        f"audit of {record['vehicle']} ({BENCH_VEHICLE['ring']['count']} rotors), every "
        f"failure set of up to {record['max_failures']}: {n} cases\n"
    )
    rows = [
        ("hoverkit audit (all cores)", t_ours, 1.0),
        ("hoverkit audit (1 process)", t_serial, t_serial / t_ours),
    ]
    t_base = record.get("baseline_cvxpy_s")
    if t_base is not None:
        rows.append(("cvxpy direction search (C empty only)", t_base, t_base / t_ours))
    print(table(["method", "wall s", "x hoverkit"], rows))
    if t_base is not None:
        diff, above = record["max_margin_difference_n"], record["baseline_above_hoverkit_n"]
        print(
            f"\nbaseline / hoverkit: {t_base / t_ours:.1f}x (all cores), "
            f"{t_base / t_serial:.1f}x (1 process)"
        )
        print(
            f"C-empty verdicts agree in {record['verdicts_agree']}/{n} cases; margins within "
            f"1e-6 N in {record['cases_within_1e-6_n']}; the search stops short by up to "
            f"{diff:.2e} N and is never above hoverkit by more than {max(above, 0.0):.1e} N"
            f" -> {'AGREE' if record['agree'] else 'DISAGREE'}"
        )
    sizes = ", ".join(f"|C| = {k}: {v}" for k, v in record["hoverkit_constant_set_sizes"].items())
    print(
        f"hoverkit: {record['hoverkit_exact_verdicts']} of {n} verdicts exact (no undetermined "
        f"case, no solver error); {record['hoverkit_hover_cases']} cases hover statically "
        f"({sizes}); tolerates {record['tolerates_failures']} failures"
    )


#: JSON keys in the order the record has always printed them.
_RECORD_ORDER = (
    "vehicle",
    "cases",
    "max_failures",
    "hoverkit_s",
    "hoverkit_serial_s",
    "baseline_cvxpy_s",
    "ratio",
    "ratio_serial",
    "verdicts_agree",
    "baseline_lps",
    "max_margin_difference_n",
    "baseline_above_hoverkit_n",
    "cases_within_1e-6_n",
    "agree",
    "tolerates_failures",
    "hoverkit_hover_cases",
    "hoverkit_exact_verdicts",
    "hoverkit_constant_set_sizes",
)


def run(args: argparse.Namespace) -> int:
    """Time hoverkit's audit and, when cvxpy is installed, the cvxpy peer; exit 1 when they
    disagree (or hoverkit left a case unanswered, or its serial run differs)."""
    _check_options(args)
    vehicle = parse_vehicle(BENCH_VEHICLE)
    sets = list(failure_sets(vehicle, args.max_failures))
    record, ours = _hoverkit_record(vehicle, sets, args)
    agree = record.pop("serial_same") and record["hoverkit_exact_verdicts"] == len(sets)
    if peer_available("cvxpy", "the cvxpy direction-search baseline"):
        base = _baseline_record(vehicle, sets, ours, args.samples)
        agree = agree and base.pop("baseline_agrees")
        record.update(base)
        record["ratio"] = base["baseline_cvxpy_s"] / record["hoverkit_s"]
        record["ratio_serial"] = base["baseline_cvxpy_s"] / record["hoverkit_serial_s"]
    record["agree"] = bool(agree)
    record = {k: record[k] for k in _RECORD_ORDER if k in record}
    if args.json:
        print_json(record)
    else:
        _print_report(record)
    return EXIT_OK if record["agree"] else EXIT_REQUIREMENT
