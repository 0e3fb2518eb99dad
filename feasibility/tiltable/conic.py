"""The SOCP over the unit sets of A': clarabel's standard form and its solver backends.

With the vector allocation matrix ``A'`` (:func:`hoverkit.alloc.tilting.vector_allocation`) the
wrench is linear in the stacked unit coordinates ``x`` (``V'``, thrust components [N]), each in a
set ``C_i``: a segment, a disk or wedge, a ball, or a sampled hull (Hamandi et al.).
:func:`build_conic` writes ``E x = e``, ``x_i in C_i`` as ``A z + s = b``, ``s`` in zero,
nonnegative and second-order cones (a sampled hull through convex weights ``lambda``), optionally
with ``tau >= |x_i|`` to minimise the largest unit thrust (the hover witness of eq. 15-17).
:func:`conic_backend` solves it for any cost ``q`` through the one solver layer
(:class:`hoverkit.alloc.qp_backends.ConicSolver`, whose status and residual rules decide what
counts as an answer): with Clarabel, one factorisation pattern reused for every cost
(``"clarabel"``), or through cvxpy (``"cvxpy"``, slower, for cross-checks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from hoverkit.alloc.errors import OptionError
from hoverkit.alloc.numerics import row_reduce
from hoverkit.alloc.qp_backends import CONIC_SOLVERS, ConicProblem, ConicSolver
from hoverkit.alloc.tilting import VectorAllocation
from hoverkit.alloc.tolerances import CONIC_TOLERANCE

# --- the conic data: build, then solve ---------------------------------------------------------


@dataclass(frozen=True)
class ConicData:
    """``min q . z  s.t.  A z + s = b, s in cones`` over ``z = [x; lambdas; (tau)]`` (clarabel's
    standard form), built from ``E x = e``, ``x_i in C_i``.

    ``cones`` lists ``("zero", k)``, ``("nonneg", k)`` and ``("soc", k)`` row blocks in order.
    ``n_x`` is the length of ``x``; ``tau`` the index of the min-max variable (or None).
    """

    A: sp.csc_matrix
    b: np.ndarray
    cones: tuple[tuple[str, int], ...]
    n_var: int
    n_x: int
    tau: int | None


def build_conic(
    alloc: VectorAllocation, E: np.ndarray, e: np.ndarray, *, minmax: bool = False
) -> ConicData | None:
    """Constraints ``E x = e``, ``x_i in C_i`` in clarabel's form; None if ``E x = e`` is
    inconsistent.  With ``minmax`` a variable ``tau >= ||x_i||`` (``|x_i|`` for fixed units) is
    appended, to minimise the largest unit thrust."""
    reduced = row_reduce(E, e)
    if reduced is None:
        return None
    Er, er = reduced
    m = alloc.m
    n_lam = sum(len(u.points) for u in alloc.units if u.points is not None)
    n_var = m + n_lam + (1 if minmax else 0)
    tau = m + n_lam if minmax else None
    zero_rows, zero_b, nn_rows, nn_b, soc_blocks = [], [], [], [], []

    def row(cols: dict[int, float]) -> np.ndarray:
        r = np.zeros(n_var)
        for k, v in cols.items():
            r[k] += v
        return r

    for k in range(Er.shape[0]):
        zero_rows.append(np.concatenate([Er[k], np.zeros(n_var - m)]))
        zero_b.append(er[k])
    lam = m
    for unit, sl in zip(alloc.units, alloc.slices, strict=True):
        idx = list(range(sl.start, sl.stop))
        G, h = unit.inequalities
        for gi, hi in zip(G, h, strict=True):
            nn_rows.append(row(dict(zip(idx, gi, strict=True))))
            nn_b.append(hi)
        if unit.points is not None:
            P = unit.points
            lam_idx = list(range(lam, lam + len(P)))
            lam += len(P)
            for c in range(unit.width):  # x_i - P^T lambda = 0
                cols = {idx[c]: 1.0}
                cols.update({j: -P[q, c] for q, j in enumerate(lam_idx)})
                zero_rows.append(row(cols))
                zero_b.append(0.0)
            zero_rows.append(row({j: 1.0 for j in lam_idx}))
            zero_b.append(1.0)
            for j in lam_idx:
                nn_rows.append(row({j: -1.0}))
                nn_b.append(0.0)
        if unit.norm_bound is not None:
            block = [row({}), *[row({i: -1.0}) for i in idx]]
            soc_blocks.append((block, [unit.norm_bound] + [0.0] * len(idx)))
        if minmax:
            if unit.kind == "fixed":
                nn_rows += [row({idx[0]: 1.0, tau: -1.0}), row({idx[0]: -1.0, tau: -1.0})]
                nn_b += [0.0, 0.0]
            else:
                block = [row({tau: -1.0}), *[row({i: -1.0}) for i in idx]]
                soc_blocks.append((block, [0.0] * (len(idx) + 1)))
    rows = zero_rows + nn_rows + [r for blk, _ in soc_blocks for r in blk]
    rhs = zero_b + nn_b + [v for _, bb in soc_blocks for v in bb]
    cones = []
    if zero_rows:
        cones.append(("zero", len(zero_rows)))
    if nn_rows:
        cones.append(("nonneg", len(nn_rows)))
    cones += [("soc", len(blk)) for blk, _ in soc_blocks]
    A = sp.csc_matrix(np.array(rows).reshape(len(rows), n_var))
    return ConicData(A, np.array(rhs, dtype=float), tuple(cones), n_var, m, tau)


def with_norm_epigraph(data: ConicData, G: np.ndarray) -> ConicData:
    """``data`` with one more variable ``t >= |G x|`` (a second-order cone appended last): the
    cost ``q = e_t`` then gives the point of ``{G x}`` nearest the origin [N] (its norm is
    ``t``).  The new variable is the last one; ``tau`` keeps its index."""
    G = np.asarray(G, dtype=float)
    n_var = data.n_var + 1
    A = sp.hstack([data.A, sp.csc_matrix((data.A.shape[0], 1))])
    block = np.zeros((1 + G.shape[0], n_var))
    block[0, -1] = -1.0  # s = (t, G x) in the second-order cone
    block[1:, : data.n_x] = -G
    A = sp.vstack([A, sp.csc_matrix(block)]).tocsc()
    b = np.concatenate([data.b, np.zeros(1 + G.shape[0])])
    cones = (*data.cones, ("soc", 1 + G.shape[0]))
    return ConicData(A, b, cones, n_var, data.n_x, data.tau)


class ConicBackend:
    """One backend instance per problem (:class:`hoverkit.alloc.qp_backends.ConicSolver`);
    ``solve(q)`` replaces the cost and re-solves.

    ``solve`` returns ``("optimal", z)`` or ``("infeasible", None)`` -- the latter only when the
    backend layer certifies it -- and raises :class:`~hoverkit.alloc.errors.SolverError` for
    anything else (the layer's ``solver_error``: never read as an empty set).
    """

    def __init__(self, data: ConicData, solver: str = "clarabel"):
        problem = ConicProblem(q=np.zeros(data.n_var), A=data.A, b=data.b, cones=data.cones)
        self._solver = ConicSolver(problem, solver=solver, tolerance=CONIC_TOLERANCE)

    def solve(self, q: np.ndarray) -> tuple[str, np.ndarray | None]:
        sol = self._solver.solve(np.asarray(q, dtype=float))
        if sol.status == "infeasible":
            return "infeasible", None
        if not sol.optimal:
            raise sol.error("a tiltable-unit SOCP")
        return "optimal", sol.x


def conic_backend(data: ConicData, solver: str):
    """The backend object for ``solver`` (``"clarabel"`` or ``"cvxpy"``)."""
    if solver not in CONIC_SOLVERS:
        raise OptionError(f"solver {solver!r} is unknown; use one of {', '.join(CONIC_SOLVERS)}")
    return ConicBackend(data, solver)
