"""Linear programs: one data type, one thin layer over the backends.

``LinearProgram`` holds ``min c^T x  s.t.  A_ub x <= b_ub, A_eq x = b_eq, lb <= x <= ub``; build it
with the functions of the calling module, solve it here with ``solve_lp(lp, solver=...)``.  Every
backend has the same signature and returns an :class:`LPSolution`; a backend that fails raises
:class:`~hoverkit.alloc.errors.SolverError` with the backend's error chained.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hoverkit.alloc.errors import OptionError, SolverError

LP_SOLVERS = ("highs", "clarabel")


@dataclass(frozen=True)
class LinearProgram:
    """``min c^T x`` subject to ``A_ub x <= b_ub``, ``A_eq x = b_eq``, ``lb <= x <= ub``."""

    c: np.ndarray
    A_ub: np.ndarray | None = None
    b_ub: np.ndarray | None = None
    A_eq: np.ndarray | None = None
    b_eq: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.c)


@dataclass(frozen=True)
class LPSolution:
    """``status`` is ``"optimal"``, ``"infeasible"``, ``"unbounded"`` or ``"error"``."""

    status: str
    x: np.ndarray | None = None
    objective: float | None = None
    solver: str = ""
    message: str = field(default="", compare=False)


def solve_lp(lp: LinearProgram, *, solver: str = "highs") -> LPSolution:
    """Solve ``lp`` with ``solver`` (one of :data:`LP_SOLVERS`)."""
    try:
        backend = _BACKENDS[solver]
    except KeyError:
        raise OptionError(
            f"unknown LP solver {solver!r}; choose one of {', '.join(LP_SOLVERS)}"
        ) from None
    try:
        return backend(lp)
    except SolverError:
        raise
    except Exception as exc:  # a backend's own failure, re-raised as ours
        raise SolverError(f"{solver} failed: {exc.__class__.__name__}: {exc}") from exc


def _highs(lp: LinearProgram) -> LPSolution:
    from scipy.optimize import linprog

    n = lp.n
    lb = np.full(n, -np.inf) if lp.lb is None else lp.lb
    ub = np.full(n, np.inf) if lp.ub is None else lp.ub
    res = linprog(
        lp.c,
        A_ub=lp.A_ub,
        b_ub=lp.b_ub,
        A_eq=lp.A_eq,
        b_eq=lp.b_eq,
        bounds=np.column_stack([lb, ub]),
        method="highs",
    )
    status = {0: "optimal", 2: "infeasible", 3: "unbounded"}.get(res.status, "error")
    if status == "optimal":
        return LPSolution(status, np.asarray(res.x), float(res.fun), "highs", res.message)
    return LPSolution(status, solver="highs", message=res.message)


def _clarabel(lp: LinearProgram) -> LPSolution:
    import clarabel
    from scipy import sparse

    n = lp.n
    blocks, rhs, cones = [], [], []
    if lp.A_eq is not None and len(lp.A_eq):
        blocks.append(np.asarray(lp.A_eq, float))
        rhs.append(np.asarray(lp.b_eq, float))
        cones.append(clarabel.ZeroConeT(len(lp.b_eq)))
    rows, vals = [], []
    if lp.A_ub is not None and len(lp.A_ub):
        rows.append(np.asarray(lp.A_ub, float))
        vals.append(np.asarray(lp.b_ub, float))
    eye = np.eye(n)
    if lp.ub is not None:
        keep = np.isfinite(lp.ub)
        rows.append(eye[keep])
        vals.append(np.asarray(lp.ub, float)[keep])
    if lp.lb is not None:
        keep = np.isfinite(lp.lb)
        rows.append(-eye[keep])
        vals.append(-np.asarray(lp.lb, float)[keep])
    if rows:
        A_in = np.vstack(rows)
        blocks.append(A_in)
        rhs.append(np.concatenate(vals))
        cones.append(clarabel.NonnegativeConeT(len(A_in)))
    A = sparse.csc_matrix(np.vstack(blocks)) if blocks else sparse.csc_matrix((0, n))
    b = np.concatenate(rhs) if rhs else np.zeros(0)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-10
    settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix((n, n)), np.asarray(lp.c, float), A, b, cones, settings
    )
    sol = solver.solve()
    name = str(sol.status)
    if name in ("Solved", "AlmostSolved"):
        x = np.array(sol.x)
        return LPSolution("optimal", x, float(np.dot(lp.c, x)), "clarabel", name)
    if "PrimalInfeasible" in name:
        return LPSolution("infeasible", solver="clarabel", message=name)
    if "DualInfeasible" in name:
        return LPSolution("unbounded", solver="clarabel", message=name)
    return LPSolution("error", solver="clarabel", message=name)


_BACKENDS = {"highs": _highs, "clarabel": _clarabel}
