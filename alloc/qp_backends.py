"""hoverkit's QPs and LPs: one data type each, one thin layer over the backends.

:class:`QPProblem` holds ``min 1/2 x^T P x + q^T x  s.t.  E x = e,  lower <= x <= upper`` and
:class:`LPProblem` holds ``min c^T x  s.t.  E x = e,  A_ub x <= b_ub,  lower <= x <= upper``; the
allocation and feasibility modules build them, :func:`solve_qp` / :func:`solve_lp` solve them.
Every backend has the same signature ``backend(problem, tolerance, max_iterations) -> Solution``
and a backend's own failure is re-raised as :class:`~hoverkit.alloc.errors.SolverError` with the
original chained.

QP backends: ``"clarabel"`` (interior point, the reference; tolerances set from ``tolerance``),
``"osqp"`` (ADMM with solution polishing) and ``"active-set"`` (the exact dense primal active-set
method of :mod:`hoverkit.alloc.qp_exact`; box constraints only).  LP backends: ``"highs"`` (simplex
through its own API, ``highspy``) and ``"clarabel"``.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

import numpy as np

from .errors import OptionError, SolverError

QP_SOLVERS = ("clarabel", "osqp", "active-set")
LP_SOLVERS = ("highs", "clarabel")


@dataclass(frozen=True)
class QPProblem:
    """``min 1/2 x^T P x + q^T x`` subject to ``E x = e`` and ``lower <= x <= upper``.

    ``P`` is symmetric positive semidefinite (n x n); ``E`` (m x n) and ``e`` may be ``None``.
    Bounds may be infinite.
    """

    P: np.ndarray
    q: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    E: np.ndarray | None = None
    e: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of variables."""
        return len(self.q)

    @property
    def m(self) -> int:
        """Number of equality constraints."""
        return 0 if self.E is None else self.E.shape[0]

    def objective(self, x: np.ndarray) -> float:
        """``1/2 x^T P x + q^T x``."""
        return float(0.5 * x @ self.P @ x + self.q @ x)


@dataclass(frozen=True)
class LPProblem:
    """``min c^T x`` subject to ``E x = e``, ``A_ub x <= b_ub`` and ``lower <= x <= upper``
    (bounds may be infinite; ``E``/``A_ub`` may be ``None``)."""

    c: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    E: np.ndarray | None = None
    e: np.ndarray | None = None
    A_ub: np.ndarray | None = None
    b_ub: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of variables."""
        return len(self.c)


@dataclass(frozen=True)
class Solution:
    """A backend's answer.

    ``status`` is ``"optimal"``, ``"infeasible"``, ``"iteration_limit"`` (``x`` is the last
    iterate) or ``"error"`` (``x`` is ``None``).
    """

    status: str
    x: np.ndarray | None
    iterations: int
    solver: str
    message: str = field(default="", compare=False)


def solve_qp(
    problem: QPProblem,
    *,
    solver: str = "clarabel",
    tolerance: float = 1e-10,
    max_iterations: int = 200,
) -> Solution:
    """Solve ``problem`` with ``solver`` (one of :data:`QP_SOLVERS`).

    ``tolerance`` sets the backend's feasibility and optimality tolerances (absolute and relative).
    """
    return _dispatch(_QP_BACKENDS, QP_SOLVERS, "QP", problem, solver, tolerance, max_iterations)


def solve_lp(
    problem: LPProblem,
    *,
    solver: str = "highs",
    tolerance: float = 1e-10,
    max_iterations: int = 10_000,
) -> Solution:
    """Solve ``problem`` with ``solver`` (one of :data:`LP_SOLVERS`)."""
    return _dispatch(_LP_BACKENDS, LP_SOLVERS, "LP", problem, solver, tolerance, max_iterations)


def _dispatch(backends, names, kind, problem, solver, tolerance, max_iterations) -> Solution:
    try:
        backend = backends[solver]
    except (KeyError, TypeError):
        raise OptionError(
            f"unknown {kind} solver {solver!r}; choose one of {', '.join(names)}"
        ) from None
    try:
        return backend(problem, float(tolerance), int(max_iterations))
    except (SolverError, OptionError):
        raise
    except ImportError as exc:
        raise SolverError(f"{kind} solver {solver!r} is not installed ({exc})") from exc
    except Exception as exc:  # the backend's own failure, re-raised as ours
        raise SolverError(f"{solver} failed: {exc.__class__.__name__}: {exc}") from exc


# --- QP backends ------------------------------------------------------------------------------
def _stacked_constraints(n, E, e, lower, upper, A_ub=None, b_ub=None):
    """``E x = e``, ``A_ub x <= b_ub`` and the finite bounds as rows of ``A x + s = b``
    (Clarabel's form)."""
    rows, rhs = [], []
    m_eq = 0
    if E is not None and len(E):
        rows.append(np.asarray(E, dtype=float))
        rhs.append(np.asarray(e, dtype=float))
        m_eq = len(E)
    m_ub = 0
    if A_ub is not None and len(A_ub):
        rows.append(np.asarray(A_ub, dtype=float))
        rhs.append(np.asarray(b_ub, dtype=float))
        m_ub = len(A_ub)
    eye = np.eye(n)
    up, lo = np.isfinite(upper), np.isfinite(lower)
    rows += [eye[up], -eye[lo]]
    rhs += [upper[up], -lower[lo]]
    return np.vstack(rows), np.concatenate(rhs), m_eq, m_ub + int(up.sum() + lo.sum())


def _clarabel_settings(tolerance: float, max_iterations: int):
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = max_iterations
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
        setattr(settings, name, tolerance)
    settings.tol_infeas_abs = settings.tol_infeas_rel = max(tolerance, 1e-12)
    for name in ("reduced_tol_gap_abs", "reduced_tol_gap_rel", "reduced_tol_feas"):
        setattr(settings, name, max(tolerance, 1e-12) * 100)
    return settings


def _clarabel_run(P, c, A, b, m_eq, m_ineq, tolerance, max_iterations) -> Solution:
    import clarabel
    from scipy import sparse

    cones = []
    if m_eq:
        cones.append(clarabel.ZeroConeT(m_eq))
    if m_ineq:
        cones.append(clarabel.NonnegativeConeT(m_ineq))
    settings = _clarabel_settings(tolerance, max_iterations)
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(np.triu(P)), c, sparse.csc_matrix(A), b, cones, settings
    )
    sol = solver.solve()
    status = str(sol.status)
    x = np.array(sol.x, dtype=float)
    if status in ("Solved", "AlmostSolved"):
        return Solution("optimal", x, int(sol.iterations), "clarabel", status)
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        return Solution("infeasible", None, int(sol.iterations), "clarabel", status)
    if status in ("MaxIterations", "MaxTime", "InsufficientProgress") and np.all(np.isfinite(x)):
        return Solution("iteration_limit", x, int(sol.iterations), "clarabel", status)
    return Solution("error", None, int(sol.iterations), "clarabel", status)


def _qp_clarabel(problem: QPProblem, tolerance: float, max_iterations: int) -> Solution:
    n = problem.n
    A, b, m_eq, m_ineq = _stacked_constraints(n, problem.E, problem.e, problem.lower, problem.upper)
    P = 0.5 * (problem.P + problem.P.T)
    return _clarabel_run(P, problem.q, A, b, m_eq, m_ineq, tolerance, max_iterations)


def _qp_osqp(problem: QPProblem, tolerance: float, max_iterations: int) -> Solution:
    import osqp
    from scipy import sparse

    n = problem.n
    rows, lo, hi = [np.eye(n)], [problem.lower], [problem.upper]
    if problem.m:
        rows.append(problem.E)
        lo.append(problem.e)
        hi.append(problem.e)
    A = np.vstack(rows)
    solver = osqp.OSQP()
    solver.setup(
        sparse.csc_matrix(np.triu(0.5 * (problem.P + problem.P.T))),
        np.asarray(problem.q, dtype=float),
        sparse.csc_matrix(A),
        np.concatenate(lo),
        np.concatenate(hi),
        eps_abs=tolerance,
        eps_rel=tolerance,
        max_iter=max(max_iterations, 4000),
        verbose=False,
        **OSQP_POLISH,
    )
    res = osqp_solve(solver)
    status = str(res.info.status).lower()
    iterations = int(res.info.iter)
    if "solved" in status and "inaccurate" not in status:
        return Solution("optimal", np.array(res.x, dtype=float), iterations, "osqp", status)
    if "infeasible" in status:
        return Solution("infeasible", None, iterations, "osqp", status)
    if res.x is not None and np.all(np.isfinite(res.x)):
        return Solution("iteration_limit", np.array(res.x, dtype=float), iterations, "osqp", status)
    return Solution("error", None, iterations, "osqp", status)


def _osqp_major() -> int:
    try:
        from importlib.metadata import version

        return int(version("osqp").split(".")[0])
    except Exception:  # not installed or unreadable: the old keyword
        return 0


OSQP_POLISH = {"polishing": True} if _osqp_major() >= 1 else {"polish": True}


def osqp_solve(solver):
    """``solver.solve()`` without OSQP 1.x's pending-deprecation warning."""
    try:
        return solver.solve(raise_error=False)
    except TypeError:  # OSQP < 1.0
        return solver.solve()


def _qp_active_set(problem: QPProblem, tolerance: float, max_iterations: int) -> Solution:
    from .qp_exact import box_qp_active_set

    if problem.m:
        raise OptionError(
            "the 'active-set' QP solver takes box constraints only; use solver='clarabel' "
            "for a problem with equality constraints"
        )
    x, status, iterations = box_qp_active_set(
        problem.P, problem.q, problem.lower, problem.upper, max_iterations=max_iterations
    )
    return Solution(status, x, iterations, "active-set")


# --- LP backends ------------------------------------------------------------------------------
_BANNER_SHOWN = False


def quiet_highs():
    """A silent ``highspy.Highs``.  HiGHS prints a banner on stdout when the first instance of
    a process is made, which would break ``--json`` output: that first construction runs with
    file descriptor 1 pointed at ``/dev/null``."""
    global _BANNER_SHOWN
    import highspy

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


def _lp_highs(problem: LPProblem, tolerance: float, max_iterations: int) -> Solution:
    """HiGHS through its own API (``highspy``): scipy's ``linprog`` costs about a millisecond of
    set-up per call, more than these small LPs take to solve."""
    import highspy

    n = problem.n
    inf = highspy.kHighsInf
    h = quiet_highs()
    h.setOptionValue("primal_feasibility_tolerance", max(tolerance, 1e-10))
    h.setOptionValue("dual_feasibility_tolerance", max(tolerance, 1e-10))
    h.setOptionValue("simplex_iteration_limit", int(max_iterations))
    lower = np.where(np.isfinite(problem.lower), problem.lower, -inf).astype(float)
    upper = np.where(np.isfinite(problem.upper), problem.upper, inf).astype(float)
    h.addVars(n, lower, upper)
    h.changeColsCost(n, np.arange(n, dtype=np.int32), np.asarray(problem.c, dtype=float))
    blocks = []
    if problem.E is not None and len(problem.E):
        e = np.asarray(problem.e, dtype=float)
        blocks.append((np.asarray(problem.E, dtype=float), e, e))
    if problem.A_ub is not None and len(problem.A_ub):
        b = np.asarray(problem.b_ub, dtype=float)
        blocks.append((np.asarray(problem.A_ub, dtype=float), np.full(len(b), -inf), b))
    for rows, row_lo, row_hi in blocks:
        for row, lo, hi in zip(rows, row_lo, row_hi, strict=True):
            idx = np.nonzero(row)[0].astype(np.int32)
            h.addRow(float(lo), float(hi), len(idx), idx, row[idx])
    h.run()
    status = h.getModelStatus()
    iterations = int(h.getInfo().simplex_iteration_count)
    name = h.modelStatusToString(status)
    if status == highspy.HighsModelStatus.kOptimal:
        return Solution("optimal", np.array(h.getSolution().col_value), iterations, "highs", name)
    if status == highspy.HighsModelStatus.kInfeasible:
        return Solution("infeasible", None, iterations, "highs", name)
    if status == highspy.HighsModelStatus.kIterationLimit:
        return Solution(
            "iteration_limit", np.array(h.getSolution().col_value), iterations, "highs", name
        )
    return Solution("error", None, iterations, "highs", name)


def _lp_clarabel(problem: LPProblem, tolerance: float, max_iterations: int) -> Solution:
    n = problem.n
    A, b, m_eq, m_ineq = _stacked_constraints(
        n, problem.E, problem.e, problem.lower, problem.upper, problem.A_ub, problem.b_ub
    )
    return _clarabel_run(np.zeros((n, n)), problem.c, A, b, m_eq, m_ineq, tolerance, max_iterations)


# --- conic QPs (tiltable units: second-order cones) ----------------------------------------
CONIC_SOLVERS = ("clarabel",)


@dataclass(frozen=True)
class ConicProblem:
    """``min 1/2 x^T P x + q^T x`` subject to ``b - A x in K``, ``K`` a product of cones.

    ``cones`` lists ``(kind, dim)`` in row order: ``"zero"`` (``A x = b``), ``"nonneg"``
    (``A x <= b``) and ``"soc"`` (``(s_0, s_1..) `` with ``||s_1..|| <= s_0``).
    """

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    b: np.ndarray
    cones: tuple[tuple[str, int], ...]

    @property
    def n(self) -> int:
        """Number of variables."""
        return len(self.q)


def solve_conic(
    problem: ConicProblem,
    *,
    solver: str = "clarabel",
    tolerance: float = 1e-10,
    max_iterations: int = 200,
) -> Solution:
    """Solve ``problem`` with ``solver`` (one of :data:`CONIC_SOLVERS`)."""
    return _dispatch(
        _CONIC_BACKENDS, CONIC_SOLVERS, "conic", problem, solver, tolerance, max_iterations
    )


def _conic_clarabel(problem: ConicProblem, tolerance: float, max_iterations: int) -> Solution:
    import clarabel
    from scipy import sparse

    make = {
        "zero": clarabel.ZeroConeT,
        "nonneg": clarabel.NonnegativeConeT,
        "soc": clarabel.SecondOrderConeT,
    }
    cones = [make[kind](dim) for kind, dim in problem.cones if dim]
    settings = _clarabel_settings(tolerance, max_iterations)
    P = 0.5 * (problem.P + problem.P.T)
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix(np.triu(P)),
        np.asarray(problem.q, dtype=float),
        sparse.csc_matrix(problem.A),
        np.asarray(problem.b, dtype=float),
        cones,
        settings,
    )
    sol = solver.solve()
    status = str(sol.status)
    x = np.array(sol.x, dtype=float)
    if status in ("Solved", "AlmostSolved"):
        return Solution("optimal", x, int(sol.iterations), "clarabel", status)
    if status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        return Solution("infeasible", None, int(sol.iterations), "clarabel", status)
    if np.all(np.isfinite(x)) and status in ("MaxIterations", "MaxTime", "InsufficientProgress"):
        return Solution("iteration_limit", x, int(sol.iterations), "clarabel", status)
    return Solution("error", None, int(sol.iterations), "clarabel", status)


_CONIC_BACKENDS = {"clarabel": _conic_clarabel}
_QP_BACKENDS = {"clarabel": _qp_clarabel, "osqp": _qp_osqp, "active-set": _qp_active_set}
_LP_BACKENDS = {"highs": _lp_highs, "clarabel": _lp_clarabel}
