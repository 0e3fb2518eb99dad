"""The HiGHS backend (LPs): the dual simplex through HiGHS's own API (``highspy``), with its
dual ray as the infeasibility certificate.

The LPs of this project are small (tens of variables and rows), so what costs is set-up, not
pivots: a solve reuses one HiGHS instance per thread (its model cleared, every option set
again), adds the rows in one call and runs without presolve.  On the LPs of a sweep's design
(six variables, up to ten rows) that takes a solve from about 450 to 180 us; presolve there
costs more than the simplex it would save, and without it an infeasible LP always ends in the
simplex, with the dual ray that is its certificate."""

from __future__ import annotations

import math
import os
import sys
import threading

import numpy as np

from hoverkit.numerics.solvers.answers import RawAnswer
from hoverkit.numerics.solvers.problems import Canonical, LPProblem
from hoverkit.numerics.tolerances import HIGHS_TOLERANCE_FLOOR

#: HiGHS's status strings for "solved" and "primal infeasible"
SOLVED = ("Optimal",)
INFEASIBLE = ("Infeasible",)

_BANNER_SHOWN = False
_BANNER_LOCK = threading.Lock()

#: the reused instance of each thread (:func:`solve_lp_highs`)
_REUSED = threading.local()


def quiet_highs():
    """A silent ``highspy.Highs``.  HiGHS prints a banner on stdout when the first instance of
    a process is made, which would break ``--json`` output: that first construction runs with
    file descriptor 1 pointed at ``/dev/null``."""
    global _BANNER_SHOWN
    import highspy

    if _BANNER_SHOWN:
        h = highspy.Highs()
    else:
        with _BANNER_LOCK:  # one thread redirects, the others wait: stdout is restored once
            if _BANNER_SHOWN:
                h = highspy.Highs()
            else:
                sys.stdout.flush()
                saved = os.dup(1)
                try:
                    with open(os.devnull, "w") as null:
                        os.dup2(null.fileno(), 1)
                        h = highspy.Highs()
                finally:
                    os.dup2(saved, 1)
                    os.close(saved)
                _BANNER_SHOWN = True
    h.setOptionValue("output_flag", False)
    return h


def solve_lp_highs(problem: LPProblem, tolerance: float, max_iterations: int | None) -> RawAnswer:
    """HiGHS through its own API (``highspy``) on this thread's reused instance: scipy's
    ``linprog`` costs about a millisecond of set-up per call, more than these small LPs take
    to solve."""
    h = getattr(_REUSED, "highs", None)
    _REUSED.highs = None  # until this solve returns: a backend that raised starts afresh
    if h is None:
        h = quiet_highs()
    else:
        h.clearModel()
    h, R = highs_model(problem, tolerance, max_iterations, instance=h)
    h.run()
    raw = highs_answer(h, problem.canonical, R)
    _REUSED.highs = h
    return raw


def highs_model(problem: LPProblem, tolerance: float, max_iterations: int | None, *, instance=None):
    """A silent HiGHS instance holding ``problem`` (``instance``, empty, when given, else a
    new one), and its rows ``R`` (``E`` then ``A_ub``).  Every option is set, so that a reused
    instance keeps nothing of its last problem."""
    import highspy

    n = problem.n
    inf = highspy.kHighsInf
    h = quiet_highs() if instance is None else instance
    h.setOptionValue("primal_feasibility_tolerance", max(tolerance, HIGHS_TOLERANCE_FLOOR))
    h.setOptionValue("dual_feasibility_tolerance", max(tolerance, HIGHS_TOLERANCE_FLOOR))
    limit = highspy.kHighsIInf if max_iterations is None else int(max_iterations)
    h.setOptionValue("simplex_iteration_limit", limit)
    h.setOptionValue("presolve", "off")
    lower = np.where(np.isfinite(problem.lower), problem.lower, -inf).astype(float)
    upper = np.where(np.isfinite(problem.upper), problem.upper, inf).astype(float)
    h.addVars(n, lower, upper)
    h.changeColsCost(n, np.arange(n, dtype=np.int32), np.asarray(problem.c, dtype=float))
    R, lo, hi = _highs_rows(problem)
    if len(R):
        nonzero = R != 0
        starts = np.concatenate([[0], np.cumsum(nonzero.sum(axis=1))[:-1]]).astype(np.int32)
        columns = np.nonzero(nonzero)[1].astype(np.int32)
        h.addRows(
            len(R),
            np.maximum(lo, -inf),
            np.minimum(hi, inf),
            len(columns),
            starts,
            columns,
            R[nonzero],
        )
    return h, R


def highs_answer(h, c: Canonical, R: np.ndarray) -> RawAnswer:
    """What HiGHS returned for the problem ``c`` (rows ``R``) after ``h.run()``."""
    import highspy

    n = R.shape[1]
    status = h.getModelStatus()
    name = h.modelStatusToString(status)
    iterations = int(h.getInfo().simplex_iteration_count)
    if status == highspy.HighsModelStatus.kInfeasible:
        has_ray, ray = _highs_dual_ray(h)
        certs = ()
        if has_ray:
            certs = tuple(_highs_duals(c, R, sign * ray, None) for sign in (1.0, -1.0))
        return RawAnswer(status=name, x=None, z=None, iterations=iterations, certificates=certs)
    sol = h.getSolution()
    x = np.array(sol.col_value, dtype=float) if len(sol.col_value) == n else None
    z = None
    if x is not None and sol.dual_valid:
        z = _highs_duals(c, R, -np.array(sol.row_dual, dtype=float), np.array(sol.col_dual))
    return RawAnswer(status=name, x=x, z=z, iterations=iterations)


def _highs_rows(problem: LPProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The LP's rows ``R`` (rows, n) and their bounds ``lower <= R x <= upper``: ``E``
    (``e <= E x <= e``), then ``A_ub`` (``-inf <= A_ub x <= b_ub``)."""
    n = problem.n
    rows, lower, upper = [np.zeros((0, n))], [np.zeros(0)], [np.zeros(0)]
    if problem.E is not None and len(problem.E):
        e = np.asarray(problem.e, float)
        rows.append(np.asarray(problem.E, float).reshape(-1, n))
        lower.append(e)
        upper.append(e)
    if problem.A_ub is not None and len(problem.A_ub):
        b_ub = np.asarray(problem.b_ub, float)
        rows.append(np.asarray(problem.A_ub, float).reshape(-1, n))
        lower.append(np.full(len(b_ub), -math.inf))
        upper.append(b_ub)
    return np.vstack(rows), np.concatenate(lower), np.concatenate(upper)


def _highs_dual_ray(h) -> tuple[bool, np.ndarray]:
    out = h.getDualRay()
    has_ray, ray = (out[1], out[2]) if len(out) == 3 else (out[0], out[1])
    return bool(has_ray), np.asarray(ray, dtype=float)


def _highs_duals(
    c: Canonical, R: np.ndarray, z_rows: np.ndarray, col_dual: np.ndarray | None
) -> np.ndarray:
    """Canonical multipliers from HiGHS: the row multipliers ``z_rows`` (``-row_dual`` at an
    optimum, +-the dual ray for a certificate), then the bound multipliers, in canonical order.

    Canonical stationarity is ``cost + R^T z_rows + z_upper - z_lower = 0``.  At an optimum the
    reduced costs are ``d = cost + R^T z_rows`` (HiGHS's ``col_dual``); a certificate needs
    ``R^T z_rows + z_upper - z_lower = 0``.  Either way ``z_upper - z_lower = -v`` with ``v`` that
    vector, split by sign (the bound of an infinite side has no row: what remains there is a
    residual).
    """
    v = R.T @ z_rows if col_dual is None else np.asarray(col_dual, dtype=float)
    z_up, z_lo = np.maximum(-v, 0.0), np.maximum(v, 0.0)
    return np.concatenate([z_rows, z_up[c.upper_rows], z_lo[c.lower_rows]])
