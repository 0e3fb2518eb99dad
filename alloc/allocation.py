"""Saturated wrench allocation: rotor thrusts within their bounds for a wanted wrench.

``allocate(vehicle, wrench, method=...)`` returns an :class:`AllocationResult`; a wrench out of
reach is a result (status ``"saturated"`` or ``"unreachable"``), not an exception.  The methods:

``wls`` (default)
    Weighted least squares (Härkegård): ``min ||W (A u - w)||^2 + eps ||u - u_pref||^2`` subject
    to ``lower <= u <= upper``, with ``A = [F1; F2]`` (Michieletto et al. eq. 3-4).  The Hessian is
    positive definite, so the optimum is unique; it is solved by Clarabel at tight tolerance and
    then made exact on its face of the box (:func:`hoverkit.alloc.qp_exact.polish`, checked by
    the KKT residual carried in the result).
``priority``
    Strict lexicographic allocation, torque first as in Michieletto et al.'s wrench mapper
    (eq. 9-11): stage ``k`` minimises ``||S_k W (A u - w)||^2`` over the box while every earlier
    group keeps its optimum exactly (``S_j A u = S_j A u_j``), then ``||u - u_pref||^2`` picks
    one input among the optimal ones.
``direct``
    Direct allocation: the largest ``lambda <= 1`` with ``A u = lambda w`` inside the box (an LP),
    then the input nearest ``u_pref`` at that ``lambda``.
``pinv``
    ``clip(A^+ w)``, as flight stacks do; a baseline for comparisons.  Singular values below
    ``rank_tolerance * sigma_max`` are not inverted.

``u_pref`` defaults to the middle of each rotor's range, ``(lower + upper) / 2`` (this module does
not import the hover analysis; pass its max-margin hover input as ``preferred=`` to use it).  The
wrench directions that the vehicle's ``A`` cannot produce at all (its left null space, e.g.
``fx, fy`` for a flat vehicle or an axis lost with a failure set) are reported in
``unreachable`` and never inverted.  Vehicles with tiltable units go through the vector
allocation matrix A' (Hamandi et al. eq. 9; :mod:`hoverkit.alloc.tilt_allocation`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import OptionError, RotorIdError, SolverError
from .qp_backends import QP_SOLVERS, LPProblem, QPProblem, solve_lp, solve_qp
from .qp_exact import kkt_residual, polish
from .vehicle import Vehicle

METHODS = ("wls", "priority", "direct", "pinv")
AXES = ("fx", "fy", "fz", "mx", "my", "mz")
STATUSES = ("ok", "saturated", "unreachable", "infeasible", "solver_error")
DEFAULT_REGULARIZATION = 1e-6
DEFAULT_GROUPS = (("moment",), ("hover",), ("lateral",))
GROUP_TOKENS = ("moment", "force", "hover", "lateral") + AXES
REFERENCE_TOLERANCE = 1e-12  # Clarabel's gap and feasibility tolerances for the QPs


@dataclass(frozen=True)
class AllocationResult:
    """Rotor thrusts for a wanted wrench, and what they achieve.

    Attributes
    ----------
    method, status : str
        The method and one of :data:`STATUSES`: ``ok`` (the wanted wrench is produced within
        ``tolerance``), ``saturated`` (the bounds keep it out of reach: ``achieved`` is the best
        reachable by the method's criterion), ``unreachable`` (it has a component no input can
        produce, see ``unreachable``), ``infeasible`` (``direct`` only: not even ``lambda = 0``
        fits the bounds), ``solver_error``.
    vehicle : str
        The vehicle's name; ``failed`` its failed rotor ids.
    ids : tuple of int
        Rotor ids in the order of ``thrust``.
    thrust : (n,) array
        The input ``u`` [N] (see :attr:`u` for ``{id: N}``).
    wanted, achieved, unallocated : (6,) arrays
        ``w``, ``A u`` and ``w - A u``: force [N] then moment [N m], body frame.
    saturated, at_lower, at_upper : tuple of int
        Ids of the rotors at a bound (the union of the other two).
    iterations : int
        Solver iterations, summed over the stages.
    rank : int
        Rank of the effectiveness matrix ``A``.
    unreachable : tuple of 6-tuples
        An orthonormal basis of the wrench directions that ``A`` cannot produce.
    scale : float or None
        ``direct``: the achieved fraction ``lambda`` of the wanted wrench.
    solver : str
        The backend(s) used; ``kkt_residual`` the KKT residual [N] of the final QP at ``thrust``
        (``None`` for ``pinv``), the evidence that the input is the optimum.
    tilt : dict or None
        Tiltable vehicles: ``{id: (alpha, beta)}`` [rad] per unit; ``None`` otherwise.
    message : str
        Anything a reader should know (a fallback taken, a hull approximation).
    """

    method: str
    status: str
    vehicle: str
    failed: tuple[int, ...]
    ids: tuple[int, ...]
    thrust: np.ndarray
    wanted: np.ndarray
    achieved: np.ndarray
    unallocated: np.ndarray
    saturated: tuple[int, ...]
    at_lower: tuple[int, ...]
    at_upper: tuple[int, ...]
    iterations: int
    rank: int
    unreachable: tuple[tuple[float, ...], ...]
    scale: float | None
    solver: str
    kkt_residual: float | None
    tilt: dict[int, tuple[float, float]] | None = None
    message: str = ""

    @property
    def u(self) -> dict[int, float]:
        """``{id: thrust [N]}``."""
        return {rid: float(v) for rid, v in zip(self.ids, self.thrust, strict=True)}

    @property
    def ok(self) -> bool:
        """Whether the wanted wrench is produced."""
        return self.status == "ok"


# --- options ------------------------------------------------------------------------------------
def wrench_vector(wrench: Sequence[float] | np.ndarray, name: str = "wrench") -> np.ndarray:
    """``(fx, fy, fz, mx, my, mz)`` [N, N m] as a float array; OptionError unless 6 finite."""
    try:
        w = np.array(wrench, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(f"{name} {wrench!r} is not 6 numbers (fx, fy, fz, mx, my, mz)") from None
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise OptionError(
            f"{name} {np.asarray(wrench).tolist()!r} must be 6 finite numbers "
            "(fx, fy, fz [N], mx, my, mz [N m])"
        )
    return w


def wrench_weights(weights: Sequence[float] | None) -> np.ndarray:
    """The 6 wrench weights ``W`` (default all 1); each finite and > 0."""
    if weights is None:
        return np.ones(6)
    try:
        w = np.array(weights, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(f"weights {weights!r} is not 6 numbers") from None
    if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise OptionError(
            f"weights {np.asarray(weights).tolist()!r} must be 6 finite numbers > 0, one per "
            "wrench axis (fx, fy, fz, mx, my, mz)"
        )
    return w


def check_regularization(regularization: float) -> float:
    """``eps`` of the wls objective: finite and > 0 (it makes the optimum unique)."""
    try:
        eps = float(regularization)
    except (TypeError, ValueError):
        raise OptionError(f"regularization {regularization!r} is not a number") from None
    if not math.isfinite(eps) or eps <= 0:
        raise OptionError(
            f"regularization {regularization!r} must be finite and > 0 (e.g. 1e-6); it keeps "
            "the QP strictly convex"
        )
    return eps


def preferred_input(
    vehicle: Vehicle, preferred: Sequence[float] | Mapping[int, float] | np.ndarray | None
) -> np.ndarray:
    """``u_pref`` [N] in column order: the mid-range input by default.

    ``preferred`` may be an array (one value per healthy rotor, column order) or ``{id: N}``
    naming every healthy rotor (ids of failed rotors are ignored).
    """
    if preferred is None:
        return 0.5 * (vehicle.lower + vehicle.upper)
    if isinstance(preferred, Mapping):
        known = set(vehicle.ids) | set(vehicle.failed)
        unknown = sorted(k for k in preferred if k not in known)
        if unknown:
            raise RotorIdError(
                f"preferred names rotor(s) {unknown} that {vehicle.name} does not have "
                f"(ids: {','.join(map(str, vehicle.ids))})"
            )
        missing = [rid for rid in vehicle.ids if rid not in preferred]
        if missing:
            raise OptionError(f"preferred has no value for rotor(s) {missing}; give one per rotor")
        values = [preferred[rid] for rid in vehicle.ids]
    else:
        values = preferred
    try:
        u = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(f"preferred {preferred!r} is not a list of thrusts in N") from None
    if u.shape != (vehicle.n,) or not np.all(np.isfinite(u)):
        raise OptionError(
            f"preferred must give {vehicle.n} finite thrusts in N (one per rotor of "
            f"{vehicle.name}, ids {','.join(map(str, vehicle.ids))}); got {np.asarray(u).tolist()}"
        )
    return u


def priority_groups(
    groups: Sequence[Sequence[str | Sequence[float]]] | None,
    hover_direction: Sequence[float] = (0.0, 0.0, 1.0),
) -> list[np.ndarray]:
    """The priority groups as matrices ``S_k`` (rows: wrench directions), highest first.

    A group is a list of tokens: an axis name (``fx`` ... ``mz``), ``moment`` (mx, my, mz),
    ``force`` (fx, fy, fz), ``hover`` (the force along ``hover_direction``), ``lateral`` (the two
    force directions orthogonal to it) or a 6-vector.  Default :data:`DEFAULT_GROUPS`: the
    moment, then the force along the hover direction, then the rest of the force.
    """
    d = np.array(hover_direction, dtype=float).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-12:
        raise OptionError(
            f"hover_direction {list(np.atleast_1d(hover_direction))!r} must be a nonzero 3-vector"
        )
    d /= np.linalg.norm(d)
    # two unit vectors orthogonal to d
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    eye = np.eye(6)
    named = {axis: [eye[k]] for k, axis in enumerate(AXES)}
    named["moment"] = [eye[3], eye[4], eye[5]]
    named["force"] = [eye[0], eye[1], eye[2]]
    named["hover"] = [np.concatenate([d, np.zeros(3)])]
    named["lateral"] = [np.concatenate([e1, np.zeros(3)]), np.concatenate([e2, np.zeros(3)])]
    out = []
    for group in DEFAULT_GROUPS if groups is None else groups:
        if isinstance(group, str):
            group = (group,)
        rows = []
        for token in group:
            if isinstance(token, str):
                if token not in named:
                    raise OptionError(
                        f"priority group entry {token!r} is unknown; use one of "
                        f"{', '.join(GROUP_TOKENS)} or a 6-vector"
                    )
                rows += named[token]
            else:
                row = np.array(token, dtype=float).reshape(-1)
                if row.shape != (6,) or not np.all(np.isfinite(row)) or not row.any():
                    raise OptionError(f"priority group entry {token!r} is not a nonzero 6-vector")
                rows.append(row / np.linalg.norm(row))
        if not rows:
            raise OptionError("a priority group is empty; give at least one axis per group")
        out.append(np.array(rows))
    if not out:
        raise OptionError("groups is empty; give at least one priority group")
    return out


# --- problem data (no solver) -------------------------------------------------------------------
def wls_problem(
    A: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    wrench: np.ndarray,
    *,
    weights: np.ndarray,
    regularization: float,
    preferred: np.ndarray,
) -> QPProblem:
    """The wls QP ``min ||W (A u - w)||^2 + eps ||u - u_pref||^2``, ``lower <= u <= upper``.

    As ``1/2 u^T H u + f^T u`` with ``H = A^T W^2 A + eps I`` and
    ``f = -(A^T W^2 w + eps u_pref)`` (half the objective, same minimiser).
    """
    w2 = np.asarray(weights, dtype=float) ** 2
    n = A.shape[1]
    H = A.T @ (w2[:, None] * A) + regularization * np.eye(n)
    f = -(A.T @ (w2 * wrench) + regularization * preferred)
    return QPProblem(H, f, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float))


def stage_problem(
    A: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    wrench: np.ndarray,
    rows: np.ndarray,
    weights: np.ndarray,
    held: tuple[np.ndarray, np.ndarray] | None,
) -> QPProblem:
    """One priority stage: ``min ||S W (A u - w)||^2`` s.t. the box and ``E u = e`` (``held``).

    ``S = rows`` (k x 6); ``held = (E, e)`` keeps the earlier groups at their optima.
    """
    M = rows * np.asarray(weights, dtype=float)[None, :]
    MA = M @ A
    E, e = held if held is not None else (None, None)
    return QPProblem(MA.T @ MA, -(MA.T @ (M @ wrench)), lower, upper, E, e)


def tie_break_problem(
    lower: np.ndarray,
    upper: np.ndarray,
    preferred: np.ndarray,
    held: tuple[np.ndarray, np.ndarray] | None,
) -> QPProblem:
    """``min ||u - u_pref||^2`` s.t. the box and ``E u = e``: one input among the optimal ones."""
    n = len(preferred)
    E, e = held if held is not None else (None, None)
    return QPProblem(np.eye(n), -np.asarray(preferred, dtype=float), lower, upper, E, e)


def direct_lp(A: np.ndarray, lower: np.ndarray, upper: np.ndarray, wrench: np.ndarray) -> LPProblem:
    """Direct allocation's LP over ``(u, lambda)``: ``max lambda`` s.t. ``A u - lambda w = 0``,
    ``lower <= u <= upper``, ``0 <= lambda <= 1``."""
    n = A.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    E = np.hstack([A, -np.asarray(wrench, dtype=float).reshape(6, 1)])
    return LPProblem(c, np.append(lower, 0.0), np.append(upper, 1.0), E, np.zeros(6))


def independent_rows(E: np.ndarray, point: np.ndarray, tol: float = 1e-10) -> tuple:
    """``(E', E' point)`` with ``E'`` an orthonormal basis of the row space of ``E``.

    Keeps held equalities independent (redundant rows make interior-point KKT systems singular)
    and consistent (their right-hand side is that of a feasible ``point``).
    """
    if E.size == 0:
        return None
    _, s, vt = np.linalg.svd(E, full_matrices=False)
    keep = s > tol * max(float(s[0]), 1.0)
    if not keep.any():
        return None
    rows = vt[keep]
    return rows, rows @ point


def left_null_space(A: np.ndarray, rank_tolerance: float) -> tuple[int, np.ndarray]:
    """``(rank, N)``: ``N`` (k x 6) is an orthonormal basis of the wrenches ``A`` cannot produce.

    Singular values at or below ``rank_tolerance * sigma_max`` count as zero.
    """
    U, s, _ = np.linalg.svd(A, full_matrices=True)
    cut = rank_tolerance * (float(s[0]) if s.size else 0.0)
    rank = int(np.sum(s > cut))
    basis = U[:, rank:].T
    if not len(basis):
        return rank, basis.reshape(0, 6)
    # prefer coordinate axes (fx, fy of a flat vehicle) where the null space contains them
    axes = [np.eye(6)[k] for k in range(6) if np.linalg.norm(basis @ np.eye(6)[k]) > 1 - 1e-9]
    rest = basis
    if axes:
        C = np.array(axes)
        rest = basis - (basis @ C.T) @ C
        _, s2, vt = np.linalg.svd(rest, full_matrices=False)
        rest = vt[s2 > 1e-9]
    return rank, np.vstack(axes + [rest]).reshape(-1, 6) if axes else basis


def wrench_reachable(
    A: np.ndarray, lower: np.ndarray, upper: np.ndarray, wrench: np.ndarray, *, solver="highs"
) -> bool:
    """Whether ``A u = wrench`` has a solution with ``lower <= u <= upper`` (an LP)."""
    lp = LPProblem(np.zeros(A.shape[1]), lower, upper, A, np.asarray(wrench, dtype=float))
    return solve_lp(lp, solver=solver).status == "optimal"


# --- solving -----------------------------------------------------------------------------------
def _solve_exact(problem: QPProblem, solver: str) -> tuple[np.ndarray, int, str, float]:
    """Solve a QP and refine it on its face; returns ``(x, iterations, solver, kkt_residual)``."""
    sol = solve_qp(problem, solver=solver, tolerance=REFERENCE_TOLERANCE)
    if sol.status == "infeasible":
        raise _Infeasible(sol.message)
    if sol.x is None:
        raise SolverError(f"{sol.solver} could not solve an allocation QP ({sol.message})")
    x = np.clip(sol.x, problem.lower, problem.upper)
    refined = polish(problem, x) if solver != "active-set" else None
    if refined is not None:
        x, residual = refined
    else:
        residual = kkt_residual(problem, x)
    return x, sol.iterations, sol.solver, residual


class _Infeasible(Exception):
    pass


def allocate(
    vehicle: Vehicle,
    wrench: Sequence[float] | np.ndarray,
    *,
    method: str = "wls",
    weights: Sequence[float] | None = None,
    regularization: float = DEFAULT_REGULARIZATION,
    preferred: Sequence[float] | Mapping[int, float] | np.ndarray | None = None,
    groups: Sequence[Sequence[str | Sequence[float]]] | None = None,
    hover_direction: Sequence[float] = (0.0, 0.0, 1.0),
    solver: str = "clarabel",
    lp_solver: str = "highs",
    tolerance: float = 1e-4,
    rank_tolerance: float = 1e-6,
) -> AllocationResult:
    """Rotor thrusts for ``wrench`` on ``vehicle`` (with its failures), by ``method``.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle; failed rotors are already removed (``vehicle.without(ids)``).
    wrench : 6 numbers
        Wanted ``(fx, fy, fz [N], mx, my, mz [N m])`` in the body frame.
    method : str
        ``"wls"``, ``"priority"``, ``"direct"`` or ``"pinv"`` (module docstring).
    weights : 6 numbers, optional
        ``W``: weight of each wrench axis (wls; within a group for priority).  Default 1.
    regularization : float
        ``eps`` of the wls objective (default 1e-6).
    preferred : array or {id: N}, optional
        ``u_pref`` [N]; default mid-range.
    groups, hover_direction
        ``priority`` only: see :func:`priority_groups`.
    solver : str
        QP backend (:data:`~hoverkit.alloc.qp_backends.QP_SOLVERS`); ``lp_solver`` the LP
        backend of ``direct``.
    tolerance : float
        Largest ``|w - A u|`` entry [N or N m] still counted as produced (status ``ok``).
    rank_tolerance : float
        Relative singular-value cut for ``rank``/``unreachable`` and for ``pinv``.

    Returns
    -------
    AllocationResult
    """
    if method not in METHODS:
        raise OptionError(
            f"unknown allocation method {method!r}; choose one of {', '.join(METHODS)}"
        )
    if method != "priority" and groups is not None:
        raise OptionError("groups applies to method='priority' only; drop it or use priority")
    if solver not in QP_SOLVERS:
        raise OptionError(f"unknown QP solver {solver!r}; choose one of {', '.join(QP_SOLVERS)}")
    if solver == "active-set" and method not in ("wls", "pinv"):
        raise OptionError(f"solver 'active-set' solves box QPs only (method wls); not {method!r}")
    w = wrench_vector(wrench)
    W = wrench_weights(weights)
    eps = check_regularization(regularization)
    tol = float(tolerance)
    if not math.isfinite(tol) or tol <= 0:
        raise OptionError(f"tolerance {tolerance!r} must be finite and > 0 (N)")
    rtol = float(rank_tolerance)
    if not math.isfinite(rtol) or not 0 < rtol < 1:
        raise OptionError(f"rank_tolerance {rank_tolerance!r} must be in (0, 1)")
    u_pref = preferred_input(vehicle, preferred)
    stage_rows = priority_groups(groups, hover_direction) if method == "priority" else None
    if vehicle.tiltable:
        from .tilt_allocation import allocate_tiltable

        if solver != "clarabel":
            raise OptionError(
                f"{vehicle.name} has tiltable units: its allocation is a second-order-cone QP "
                f"that clarabel solves; drop solver={solver!r}"
            )
        return allocate_tiltable(
            vehicle,
            w,
            method=method,
            preferred=u_pref,
            weights=W,
            regularization=eps,
            groups=stage_rows,
            tolerance=tol,
            rank_tolerance=rtol,
        )

    A = np.asarray(vehicle.wrench_matrix)
    lo, hi = np.asarray(vehicle.lower), np.asarray(vehicle.upper)
    rank, null = left_null_space(A, rtol)
    scale = None
    message = ""
    residual: float | None = None
    used = solver
    iterations = 0
    status_override = None
    try:
        if method == "wls":
            prob = wls_problem(A, lo, hi, w, weights=W, regularization=eps, preferred=u_pref)
            u, iterations, used, residual = _solve_exact(prob, solver)
        elif method == "pinv":
            pinv = np.linalg.pinv(A, rcond=rtol)
            u = np.clip(pinv @ w, lo, hi)
            used = "numpy"
        elif method == "priority":
            held = None
            u = np.clip(u_pref, lo, hi)
            for rows in stage_rows:
                prob = stage_problem(A, lo, hi, w, rows, W, held)
                u, its, used, residual = _solve_exact(prob, solver)
                iterations += its
                stacked = rows @ A if held is None else np.vstack([held[0], rows @ A])
                held = independent_rows(stacked, u)
            u, its, used, residual = _solve_exact(tie_break_problem(lo, hi, u_pref, held), solver)
            iterations += its
        else:  # direct
            lp = solve_lp(direct_lp(A, lo, hi, w), solver=lp_solver)
            iterations += lp.iterations
            if lp.status != "optimal" or lp.x is None:
                status_override = "infeasible" if lp.status == "infeasible" else "solver_error"
                u = np.clip(u_pref, lo, hi)
                message = f"direct allocation LP: {lp.status} ({lp.message})"
            else:
                scale = float(min(max(lp.x[-1], 0.0), 1.0))
                u_lp = np.clip(lp.x[:-1], lo, hi)
                held = independent_rows(A, u_lp)
                try:
                    u, its, qp_solver, residual = _solve_exact(
                        tie_break_problem(lo, hi, u_pref, held), solver
                    )
                    iterations += its
                    used = f"{lp.solver}+{qp_solver}"
                except (_Infeasible, SolverError) as exc:
                    u, used = u_lp, lp.solver
                    message = f"kept the LP vertex (the tie-break QP failed: {exc})"
    except _Infeasible as exc:  # cannot happen for a box with lower <= upper; be explicit
        raise SolverError(f"an allocation QP was reported infeasible ({exc})") from exc
    return _result(
        vehicle,
        method,
        w,
        u,
        A,
        null,
        rank,
        tol,
        iterations,
        used,
        residual,
        scale,
        message,
        status_override,
    )


def _result(
    vehicle,
    method,
    w,
    u,
    A,
    null,
    rank,
    tol,
    iterations,
    solver,
    residual,
    scale,
    message,
    status_override=None,
    achieved=None,
    tilt=None,
) -> AllocationResult:
    lo, hi = np.asarray(vehicle.lower), np.asarray(vehicle.upper)
    u = np.asarray(u, dtype=float)
    achieved = A @ u if achieved is None else achieved
    unallocated = w - achieved
    gap = 1e-9 * (1.0 + np.abs(hi - lo))
    low = tuple(rid for rid, x, b, g in zip(vehicle.ids, u, lo, gap, strict=True) if x - b <= g)
    high = tuple(
        rid
        for rid, x, b, g in zip(vehicle.ids, u, hi, gap, strict=True)
        if b - x <= g and rid not in low
    )
    outside = float(np.max(np.abs(null @ w), initial=0.0)) if len(null) else 0.0
    if status_override is not None:
        status = status_override
    elif outside > tol:
        status = "unreachable"
    elif method == "wls" and float(np.max(np.abs(unallocated))) > 1e-9 * (1 + np.abs(w).max()):
        # the wls residual mixes the bounds' effect with the regularization's small bias
        # (~eps); whether the bounds bind is decided exactly: is w in A(box)?
        status = "ok" if wrench_reachable(A, lo, hi, w - null.T @ (null @ w)) else "saturated"
    elif float(np.max(np.abs(unallocated))) > tol:
        status = "saturated"
    else:
        status = "ok"
    for arr in (u, w, achieved, unallocated):
        arr.setflags(write=False)
    return AllocationResult(
        method=method,
        status=status,
        vehicle=vehicle.name,
        failed=tuple(sorted(vehicle.failed)),
        ids=vehicle.ids,
        thrust=u,
        wanted=w,
        achieved=achieved,
        unallocated=unallocated,
        saturated=tuple(sorted(low + high)),
        at_lower=low,
        at_upper=high,
        iterations=int(iterations),
        rank=rank,
        unreachable=tuple(tuple(float(v) for v in row) for row in null),
        scale=scale,
        solver=solver,
        kkt_residual=residual,
        tilt=tilt,
        message=message,
    )
