"""What a backend's answer is worth: :class:`Solution`, the layer's :class:`Residuals`, the
infeasibility certificates and the rule that classifies an answer (:func:`classify`;
:mod:`hoverkit.numerics.solvers` states it)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from hoverkit.errors import SolverError
from hoverkit.numerics.solvers.faults import Fault
from hoverkit.numerics.solvers.problems import Canonical, ConeRows, largest_magnitude
from hoverkit.numerics.tolerances import ACCEPT_FLOOR, NORM_FLOOR

#: The statuses of a :class:`Solution`.
STATUSES = ("optimal", "infeasible", "solver_error")

#: An answer passes when each residual is at most ``accept_tolerance(tolerance)`` times its
#: scale: ``ACCEPT_FACTOR`` times the backend's tolerance, and never tighter than
#: ``ACCEPT_FLOOR`` (a double-precision answer is not checked below that; HiGHS applies its
#: tolerances to its scaled model, and the unscaled residuals of its "Optimal" answers reach
#: about 1e-7 relative: seen primal 9e-8 N and gap 1.2e-7 against scales of 1-8).  Garbage,
#: e.g. a KKT residual of 12 N after one iteration, is far above this.
ACCEPT_FACTOR = 100.0


def accept_tolerance(tolerance: float) -> float:
    """The relative tolerance the residuals of an answer must pass, for a backend run at
    ``tolerance``: ``max(ACCEPT_FACTOR * tolerance, ACCEPT_FLOOR)``."""
    return max(ACCEPT_FACTOR * float(tolerance), ACCEPT_FLOOR)


@dataclass(frozen=True, kw_only=True)
class Solution:
    """The layer's answer to one problem.

    Attributes
    ----------
    status : str
        ``"optimal"``, ``"infeasible"`` or ``"solver_error"`` (module docstring).
    x : (n,) array or None
        The optimum; ``None`` unless ``status == "optimal"``.
    iterations : int
        The backend's iterations.
    solver : str
        The backend.
    message : str
        The backend, its status, its iterations and the residuals, in words.
    backend_status : str
        The backend's own status string (e.g. ``"Solved"``, ``"MaxIterations"``,
        ``"Optimal"``, ``"solved inaccurate"``).
    z : (m,) array or None
        The multipliers of the canonical rows
        (:class:`~hoverkit.numerics.solvers.problems.Canonical`) the residual check used, when the
        backend gave them (``None`` otherwise).
    certificate : (m,) array or None
        For ``infeasible``: the checked certificate ``z`` (``z in K*``, ``b^T z < 0``,
        ``A^T z = 0`` to the tolerance), scaled to ``|z|_inf = 1`` where the backend gave one.
    primal_residual, dual_residual, gap : float
        The layer's residuals of the backend's point (module docstring), in the units of the
        constraint rows, of the cost gradient and of the cost; NaN when the backend returned no
        finite point.
    """

    status: str
    x: np.ndarray | None
    iterations: int
    solver: str
    message: str = field(default="", compare=False)
    backend_status: str = field(default="", compare=False)
    primal_residual: float = field(default=math.nan, compare=False)
    dual_residual: float = field(default=math.nan, compare=False)
    gap: float = field(default=math.nan, compare=False)
    z: np.ndarray | None = field(default=None, compare=False, repr=False)
    certificate: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def optimal(self) -> bool:
        """Whether ``x`` is an answer."""
        return self.status == "optimal"

    def error(self, what: str) -> SolverError:
        """A :class:`SolverError` saying that ``what`` could not be solved, and why."""
        return SolverError(f"{what}: {self.message}", solution=self)

    def answer(self, what: str) -> np.ndarray | None:
        """``x`` when ``optimal``, ``None`` when ``infeasible`` (certified); otherwise raises the
        :class:`SolverError` of :meth:`error` (a solver error is never read as a verdict)."""
        if self.status == "infeasible":
            return None
        if not self.optimal:
            raise self.error(what)
        return self.x


@dataclass(frozen=True, kw_only=True)
class Residuals:
    """The layer's check of a point ``x`` with duals ``z`` (module docstring).

    ``primal``, ``dual`` and ``gap`` are absolute; each ``*_scale`` is what its tolerance is
    relative to.
    """

    primal: float
    dual: float
    gap: float
    primal_scale: float
    dual_scale: float
    gap_scale: float

    @staticmethod
    def of(primal, dual, gap, primal_scale, dual_scale, gap_scale) -> Residuals:  # noqa: PLR0913
        """The six numbers in this order (as the compiled check returns them)."""
        return Residuals(
            primal=primal,
            dual=dual,
            gap=gap,
            primal_scale=primal_scale,
            dual_scale=dual_scale,
            gap_scale=gap_scale,
        )

    def passes(self, accept: float) -> bool:
        """Whether every residual is at most ``accept`` times its scale."""
        return (
            self.primal <= accept * self.primal_scale
            and self.dual <= accept * self.dual_scale
            and self.gap <= accept * self.gap_scale
        )

    def failing(self, accept: float) -> list[str]:
        """The residuals over their limit, as ``"name value > limit"``."""
        parts = []
        for name, value, scale in (
            ("primal", self.primal, self.primal_scale),
            ("dual", self.dual, self.dual_scale),
            ("gap", self.gap, self.gap_scale),
        ):
            if not value <= accept * scale:
                parts.append(f"{name} {value:.1e} > {accept * scale:.1e}")
        return parts


@dataclass(kw_only=True)
class RawAnswer:
    """What a backend returned: its status string, its point, its duals in the canonical row
    order (``None`` if it gives none) and candidate infeasibility certificates."""

    status: str
    x: np.ndarray | None
    z: np.ndarray | None
    iterations: int
    certificates: tuple = ()


def cone_blocks(cones) -> Iterator[tuple[str, slice]]:
    start = 0
    for kind, k in cones:
        yield kind, slice(start, start + k)
        start += k


def _project_soc(V: np.ndarray) -> np.ndarray:
    """Each row ``(t, u)`` of ``V`` projected onto ``{|u| <= t}``."""
    t, U = V[:, 0], V[:, 1:]
    norm = np.sqrt(np.einsum("ij,ij->i", U, U))
    a = np.where(norm <= t, t, np.where(norm <= -t, 0.0, 0.5 * (t + norm)))
    ratio = np.where(norm <= t, 1.0, a / np.where(norm > 0, norm, 1.0))
    return np.column_stack([a, U * ratio[:, None]])


def _project(v: np.ndarray, rows: ConeRows, dual: bool) -> np.ndarray:
    out = np.array(v, dtype=float)
    if not dual:
        out[rows.zero] = 0.0
    out[rows.nonneg] = np.maximum(out[rows.nonneg], 0.0)
    for index in rows.soc_groups:
        out[index] = _project_soc(out[index])
    return out


def project(v: np.ndarray, cones, *, dual: bool = False) -> np.ndarray:
    """The projection of ``v`` onto ``K`` (``dual=True``: onto ``K*``; the zero cone's dual is
    every vector, the nonnegative and second-order cones are self-dual)."""
    v = np.asarray(v, dtype=float)
    return _project(v, ConeRows.of(np.zeros((len(v), 0)), cones), dual)


def _fitted_duals(c: Canonical, x: np.ndarray, slack: np.ndarray, accept: float) -> np.ndarray:
    """Multipliers for a backend that gives none: the least-squares fit of ``P x + q + A^T z =
    0`` with ``z >= 0`` on the nonnegative rows within ``accept`` of active, 0 on the others
    (and on second-order blocks)."""
    from scipy.optimize import lsq_linear

    rows = c.rows
    A = rows.A
    g = c.q + (c.P @ x if c.P is not None else 0.0)
    z = np.zeros(len(c.b))
    lower = np.full(len(c.b), -np.inf)
    used = np.zeros(len(c.b), dtype=bool)
    row_scale = 1.0 + np.abs(c.b) + np.abs(A @ x)
    used[rows.zero] = True
    used[rows.nonneg] = slack[rows.nonneg] <= accept * row_scale[rows.nonneg]
    lower[rows.nonneg] = 0.0
    if not used.any():
        return z
    fit = lsq_linear(A[used].T, -g, bounds=(lower[used], np.inf), method="bvls")
    z[used] = fit.x
    return z


def canonical_residuals(c: Canonical, x: np.ndarray, z: np.ndarray | None) -> Residuals:
    """The residuals of the module docstring: compiled (:mod:`._residual_kernel`, one pass
    over the data, a few microseconds), or :func:`numpy_residuals` where numba is missing."""
    kernel = _kernel()
    if kernel is None:
        return numpy_residuals(c, x, z)
    rows = c.rows
    x = np.ascontiguousarray(x, dtype=float)
    if z is None:
        r = c.b - rows.A @ x
        z = _fitted_duals(c, x, _project(r, rows, dual=False), ACCEPT_FLOOR)
    z = np.ascontiguousarray(z, dtype=float)
    P = _NO_P if c.P is None else c.P
    return Residuals.of(
        *kernel(rows.A, c.b, c.q, P, x, z, rows.zero, rows.nonneg, rows.soc_start, rows.soc_size)
    )


_NO_P = np.zeros((0, 0))
_KERNEL: list = []


def _kernel():
    """The compiled residual check, loaded on first use (``None`` without numba)."""
    if not _KERNEL:
        try:
            from hoverkit.numerics._residual_kernel import conic_residuals
        except ImportError:  # numba missing: the numpy form computes the same numbers
            conic_residuals = None
        _KERNEL.append(conic_residuals)
    return _KERNEL[0]


def numpy_residuals(c: Canonical, x: np.ndarray, z: np.ndarray | None) -> Residuals:
    """The residuals of the module docstring, in closed form per cone block: the same numbers
    as projecting ``r = b - A x`` onto ``K`` and ``z`` onto ``K*``, in a few vector operations.

    For a second-order block ``(t, u)`` with ``n = |u|_2``: the max-norm distance to the cone
    is ``max((n - t) / 2, -t, 0)`` (0 inside; ``-t`` in the polar cone, whose projection is 0;
    else the projection moves ``t`` by ``(n - t) / 2`` and ``u`` by no more), and the projection
    of ``r`` is ``(s_t, beta u)`` with ``s_t = max(t, (t + n) / 2, 0)``, ``beta = min(1, s_t / n)``.
    """
    rows = c.rows
    x = np.asarray(x, dtype=float)
    Ax = rows.A @ x
    r = c.b - Ax
    zero, nonneg = rows.zero, rows.nonneg
    if z is None:
        z = _fitted_duals(c, x, _project(r, rows, dual=False), ACCEPT_FLOOR)
    z = np.asarray(z, dtype=float)
    primal = cone_dual = gap = 0.0
    if zero.size:
        primal = float(np.abs(r[zero]).max())
    if nonneg.size:
        r_nn, z_nn = r[nonneg], z[nonneg]
        primal = max(primal, -float(r_nn.min()))
        cone_dual = -float(z_nn.min())
        gap = float(np.maximum(r_nn, 0.0) @ np.abs(z_nn))
    if rows.soc_groups:
        rz = np.concatenate((r, z))
        for index in rows.soc_pairs:  # (2, blocks, k): the slack blocks, then the dual blocks
            V = rz[index]
            t, U = V[..., 0], V[..., 1:]
            norm = np.sqrt(np.einsum("abi,abi->ab", U, U))
            far = np.maximum(0.5 * (norm - t), -t).max(axis=1)
            primal, cone_dual = max(primal, float(far[0])), max(cone_dual, float(far[1]))
            t_r, n_r = t[0], norm[0]
            s_t = np.maximum(np.maximum(t_r, 0.5 * (t_r + n_r)), 0.0)
            beta = np.minimum(s_t / np.maximum(n_r, NORM_FLOOR), 1.0)
            uz = np.einsum("ij,ij->i", U[0], U[1])
            gap += float(np.abs(s_t * t[1] + beta * uz).sum())
    Atz = rows.AT @ z
    if not len(x):
        return Residuals.of(max(primal, 0.0), max(cone_dual, 0.0), gap, 1.0, 1.0, 1.0)
    if c.P is not None:
        Px = c.P @ x
        # |P x + q + A^T z|, |q|, |A^T z|, |P x| in one reduction
        top = np.abs(np.concatenate((Px + c.q + Atz, c.q, Atz, Px))).reshape(4, -1).max(axis=1)
        xPx = abs(float(x @ Px))
    else:
        top = np.abs(np.concatenate((c.q + Atz, c.q, Atz))).reshape(3, -1).max(axis=1)
        xPx = 0.0
    top = top.tolist()
    return Residuals.of(
        max(primal, 0.0),
        max(top[0], cone_dual, 0.0),
        gap,
        1.0 + max(c.b_max, float(np.abs(Ax).max()) if len(Ax) else 0.0),
        1.0 + max(top[1:]),
        1.0 + max(xPx, abs(float(c.q @ x)), abs(float(c.b @ z))),
    )


def residuals(problem, x: np.ndarray, z: np.ndarray | None = None) -> Residuals:
    """The layer's residuals of ``x`` for ``problem`` (a :class:`QPProblem`, :class:`LPProblem`
    or :class:`ConicProblem`), with duals ``z`` of its conic rows (:class:`Canonical`), or,
    when ``z`` is ``None``, multipliers fitted to ``x`` (zero and nonnegative rows only)."""
    return canonical_residuals(problem.canonical, x, z)


def certifies_infeasible(problem_or_canonical, z: np.ndarray | None, accept: float) -> bool:
    """Whether ``z`` proves that no ``x`` has ``b - A x in K``: ``z in K*``, ``b^T z < 0`` and
    ``|A^T z|_inf <= accept |b^T z|`` once scaled to ``|z|_inf = 1`` (then ``z^T s < 0`` for
    every ``s = b - A x``, which ``s in K, z in K*`` forbids)."""
    c = getattr(problem_or_canonical, "canonical", problem_or_canonical)
    if z is None:
        return False
    z = np.asarray(z, dtype=float)
    norm = largest_magnitude(z)
    if not np.all(np.isfinite(z)) or norm == 0.0:
        return False
    z = z / norm
    bz = float(c.b @ z)
    if not bz < 0.0:
        return False
    cone_gap = largest_magnitude(z - _project(z, c.rows, dual=True))
    return largest_magnitude(c.rows.A.T @ z) <= accept * -bz and cone_gap <= accept * -bz


def classify(  # noqa: PLR0913
    c: Canonical,
    raw: RawAnswer,
    solver: str,
    tolerance: float,
    fault: Fault | None,
    words: tuple[tuple[str, ...], tuple[str, ...]],
) -> Solution:
    """Apply the layer's rule (:mod:`hoverkit.numerics.solvers`) to a backend's raw answer to
    ``c``; ``words`` are the backend's own strings for "solved" and "primal infeasible"."""
    solved, infeasible = words
    if fault is not None:
        fault.solves += 1
        if fault.status is not None:
            raw.status = fault.status
        if fault.perturb is not None and raw.x is not None:
            raw.x = np.asarray(raw.x, dtype=float) + fault.perturb
        if fault.perturb is not None:  # an infeasible answer's point is its certificate
            raw.certificates = tuple(np.asarray(z, float) + fault.perturb for z in raw.certificates)
    accept = accept_tolerance(tolerance)
    x = None if raw.x is None else np.asarray(raw.x, dtype=float)
    finite = x is not None and x.shape == (len(c.q),) and bool(np.isfinite(x).all())
    z = raw.z if raw.z is not None and np.isfinite(raw.z).all() else None
    res = canonical_residuals(c, x, z) if finite else None
    said = f"{solver} status {raw.status!r} after {raw.iterations} iterations"
    numbers = residual_text(res)
    common = {
        "iterations": int(raw.iterations),
        "solver": solver,
        "backend_status": raw.status,
        "primal_residual": res.primal if res else math.nan,
        "dual_residual": res.dual if res else math.nan,
        "gap": res.gap if res else math.nan,
    }
    if raw.status in solved and res is not None:
        if res.passes(accept):
            return Solution(status="optimal", x=x, z=z, message=f"{said}; {numbers}", **common)
        failing = ", ".join(res.failing(accept))
        return Solution(
            status="solver_error",
            x=None,
            message=f"{said}, but the answer fails the residual check ({failing}); {numbers}",
            **common,
        )
    if raw.status in infeasible:
        trusted = solver == "cvxpy" and not raw.certificates
        checked = [cert for cert in raw.certificates if certifies_infeasible(c, cert, accept)]
        if trusted or checked:
            return Solution(
                status="infeasible",
                x=None,
                certificate=checked[0] if checked else None,
                message=f"{said}; certificate checked",
                **common,
            )
        return Solution(
            status="solver_error",
            x=None,
            message=f"{said}, but its infeasibility certificate does not check; {numbers}",
            **common,
        )
    return Solution(status="solver_error", x=None, message=f"{said}; {numbers}", **common)


def residual_text(res: Residuals | None) -> str:
    if res is None:
        return "no finite point to check"
    return f"residuals: primal {res.primal:.1e}, dual {res.dual:.1e}, gap {res.gap:.1e}"
