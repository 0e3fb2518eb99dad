"""Linear programs: one data type, one thin layer over the backends.

``LinearProgram`` holds ``min c^T x  s.t.  A_ub x <= b_ub, A_eq x = b_eq, lb <= x <= ub``; build it
with the functions of the calling module, solve it here with ``solve_lp(lp, solver=...)``.  Every
backend has the same signature and returns an :class:`LPSolution`; a backend that fails raises
:class:`~hoverkit.alloc.errors.SolverError` with the backend's error chained.
"""

from __future__ import annotations

import os
import sys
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


_BANNER_SHOWN = False


def new_highs():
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


def _highs(lp: LinearProgram) -> LPSolution:
    """HiGHS through its own Python API (``highspy``): no per-call set-up beyond the model."""
    import highspy

    n = lp.n
    inf = highspy.kHighsInf
    h = new_highs()
    lb = np.full(n, -inf) if lp.lb is None else np.where(np.isfinite(lp.lb), lp.lb, -inf)
    ub = np.full(n, inf) if lp.ub is None else np.where(np.isfinite(lp.ub), lp.ub, inf)
    h.addVars(n, np.asarray(lb, float), np.asarray(ub, float))
    h.changeColsCost(n, np.arange(n, dtype=np.int32), np.asarray(lp.c, float))
    blocks = []
    if lp.A_eq is not None and len(lp.A_eq):
        blocks.append(
            (np.asarray(lp.A_eq, float), np.asarray(lp.b_eq, float), np.asarray(lp.b_eq, float))
        )
    if lp.A_ub is not None and len(lp.A_ub):
        blocks.append(
            (np.asarray(lp.A_ub, float), np.full(len(lp.b_ub), -inf), np.asarray(lp.b_ub, float))
        )
    for a, lo, hi in blocks:
        for row, l_, u_ in zip(a, lo, hi, strict=True):
            idx = np.nonzero(row)[0].astype(np.int32)
            h.addRow(float(l_), float(u_), len(idx), idx, row[idx])
    h.run()
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kOptimal:
        x = np.array(h.getSolution().col_value)
        return LPSolution("optimal", x, float(np.dot(lp.c, x)), "highs")
    name = h.modelStatusToString(status)
    if status == highspy.HighsModelStatus.kInfeasible:
        return LPSolution("infeasible", solver="highs", message=name)
    if status in (
        highspy.HighsModelStatus.kUnbounded,
        highspy.HighsModelStatus.kUnboundedOrInfeasible,
    ):
        return LPSolution("unbounded", solver="highs", message=name)
    return LPSolution("error", solver="highs", message=name)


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
