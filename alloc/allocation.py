"""Saturated wrench allocation: rotor thrusts within their bounds for a wanted wrench.

``allocate(vehicle, wrench, method=...)`` returns an :class:`AllocationResult`; a wrench out of
reach is a result (status ``"saturated"`` or ``"unreachable"``), not an exception.  The methods:

``wls`` (default)
    Weighted least squares (Härkegård): ``min ||W (A u - w)||^2 + eps ||u - u_pref||^2`` subject
    to ``lower <= u <= upper``, with ``A = [F1; F2]`` (Michieletto et al. eq. 3-4).  The Hessian is
    positive definite, so the optimum is unique; it is solved by Clarabel at tight tolerance and
    then made exact on its face of the box (:func:`hoverkit.numerics.qp_exact.polish`, checked by
    the KKT residual carried in the result).  The regularization only selects among inputs; it
    never costs wrench beyond the tolerance: its pull to ``u_pref`` leaves a bias ``w - A u``
    of order ``eps`` x the thrust range (about 5e-6 N on ordinary vehicles, hundreds of N for
    rotors of 1e9 N), and when the part of it that the free rotors ``F`` can make exceeds the
    tolerance the answer is the ``eps -> 0`` limit instead: ``u_F += pinv(W A_F) W r`` on the
    same face (exactly the limit for that free set, since the regularized step lies in the row
    space of ``W A_F``) when it stays in the box and verifies, else the limit problem solved
    exactly (``min ||W (A u - w)||^2`` over the box, then ``min ||u - u_pref||^2`` holding it).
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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hoverkit.arguments import choice, fraction, positive_finite
from hoverkit.errors import OptionError, SolverError
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.qp_exact import kkt_residual, polish
from hoverkit.numerics.solvers.problems import QPProblem
from hoverkit.numerics.solvers.solve import solve_lp, solve_qp
from hoverkit.numerics.tolerances import (
    ALLOCATION_ROUND_OFF,
    KKT_ACCEPT_RTOL,
    QP_TOLERANCE,
    RANK_RTOL,
    ROUND_OFF_RTOL,
    WLS_REGULARIZATION,
    WRENCH_TOLERANCE,
)
from hoverkit.vocabulary import METHODS, QP_SOLVERS

from .allocation_data import (
    AXES,
    check_regularization,
    direct_lp,
    independent_rows,
    left_null_space,
    preferred_input,
    priority_groups,
    stage_problem,
    thrust_unit,
    tie_break_problem,
    tolerance_at_scale,
    wls_problem,
    wrench_reachable,
    wrench_vector,
    wrench_weights,
)
from .allocation_result import (
    AllocationResult,
    Unanswered,
    at_bound,
    make_result,
    unanswered_result,
)
from .tilt_allocation import allocate_tiltable

__all__ = [
    "METHODS",
    "allocate",
    "wrench_limits",
]

REFERENCE_TOLERANCE = QP_TOLERANCE["clarabel"]


@dataclass(frozen=True, kw_only=True)
class AllocationProblem:
    """One allocation, checked and built, in the solvers' units: thrusts and wrenches divided
    by ``unit``, the largest thrust bound [N].  Both terms of the wls objective scale by
    ``unit^2``, so the optimum is the same, but the solvers' absolute tolerances then mean the
    same thing for a 1 N and a 1e9 N vehicle.

    ``A`` (6 x n) maps thrusts to wrenches; ``lower``, ``upper``, ``wrench`` (``y = w / unit``)
    and ``preferred`` are scaled; ``wanted`` is ``w`` [N, N m]; ``tolerance`` [N, N m] is
    ``allocate``'s, raised to the round-off floor ``ALLOCATION_ROUND_OFF * unit * n``.
    """

    vehicle: Vehicle
    method: str
    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    wrench: np.ndarray
    wanted: np.ndarray
    weights: np.ndarray
    regularization: float
    preferred: np.ndarray
    unit: float
    tolerance: float
    rank_tolerance: float
    rank: int
    null: np.ndarray
    stage_rows: list[np.ndarray] | None
    solver: str
    lp_solver: str


@dataclass(kw_only=True)
class AllocationSolution:
    """What a method's solve gives: ``x`` (scaled thrusts), its iterations and backend(s), the
    KKT residual of its last QP (scaled; ``None`` for pinv), ``scale`` (direct's lambda), a
    message, and a status that the residual alone does not decide (else ``None``)."""

    x: np.ndarray
    iterations: int = 0
    solver: str = ""
    residual: float | None = None
    scale: float | None = None
    message: str = ""
    status: str | None = None


# --- building the problem ----------------------------------------------------------------------
def _check_options(method: str, groups, solver: str, tolerance, rank_tolerance) -> tuple:
    """``(tolerance, rank_tolerance)`` as floats; :class:`OptionError` for a bad option."""
    choice("allocation method", method, METHODS)
    if method != "priority" and groups is not None:
        raise OptionError("groups applies to method='priority' only; drop it or use priority")
    choice("QP solver", solver, QP_SOLVERS)
    if solver == "active-set" and method not in ("wls", "pinv"):
        raise OptionError(f"solver 'active-set' solves box QPs only (method wls); not {method!r}")
    tol = positive_finite("tolerance", tolerance, unit="N")
    rtol = fraction("rank_tolerance", rank_tolerance, open_ends=True)
    return tol, rtol


def build_problem(
    vehicle: Vehicle, w: np.ndarray, u_pref: np.ndarray, **options
) -> AllocationProblem:
    """The :class:`AllocationProblem` of a fixed-rotor vehicle (options checked by the caller)."""
    A = np.asarray(vehicle.wrench_matrix)
    rank, null = left_null_space(A, options["rank_tolerance"])
    unit = thrust_unit(vehicle.lower, vehicle.upper)
    tol = tolerance_at_scale(options.pop("tolerance"), unit, vehicle.n, ALLOCATION_ROUND_OFF)
    return AllocationProblem(
        vehicle=vehicle,
        A=A,
        lower=np.asarray(vehicle.lower) / unit,
        upper=np.asarray(vehicle.upper) / unit,
        wrench=w / unit,
        wanted=w,
        preferred=u_pref / unit,
        unit=unit,
        tolerance=tol,
        rank=rank,
        null=null,
        **options,
    )


def allocate(
    vehicle: Vehicle,
    wrench: Sequence[float] | np.ndarray,
    *,
    method: str = "wls",
    weights: Sequence[float] | None = None,
    regularization: float = WLS_REGULARIZATION,
    preferred: Sequence[float] | Mapping[int, float] | np.ndarray | None = None,
    groups: Sequence[Sequence[str | Sequence[float]]] | None = None,
    hover_direction: Sequence[float] = (0.0, 0.0, 1.0),
    solver: str = "clarabel",
    lp_solver: str = "highs",
    tolerance: float = WRENCH_TOLERANCE,
    rank_tolerance: float = RANK_RTOL,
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
        QP backend (:data:`~hoverkit.numerics.solvers.QP_SOLVERS`); ``lp_solver`` the LP
        backend of ``direct``.
    tolerance : float
        Largest ``|w - A u|`` entry [N or N m] still counted as produced (status ``ok``); at
        least ``ALLOCATION_ROUND_OFF`` x the largest thrust bound x the rotor count.
    rank_tolerance : float
        Relative singular-value cut for ``rank``/``unreachable`` and for ``pinv``.

    Returns
    -------
    AllocationResult
    """
    tol, rtol = _check_options(method, groups, solver, tolerance, rank_tolerance)
    w = wrench_vector(wrench)
    W = wrench_weights(weights)
    eps = check_regularization(regularization)
    u_pref = preferred_input(vehicle, preferred)
    check_preferred_in_bounds(vehicle, u_pref)
    check_wrench_magnitude(vehicle, w)
    stage_rows = priority_groups(groups, hover_direction) if method == "priority" else None
    options = dict(method=method, weights=W, regularization=eps, tolerance=tol)
    options |= dict(rank_tolerance=rtol, stage_rows=stage_rows)
    if vehicle.tiltable:
        return _allocate_tiltable(vehicle, w, u_pref, solver, **options)
    p = build_problem(vehicle, w, u_pref, solver=solver, lp_solver=lp_solver, **options)
    try:
        sol = SOLVE[method](p)
    except _NotAnswered as exc:
        return unanswered_result(
            vehicle, method, w, p.A, p.null, p.rank, exc.iterations, exc.solver, str(exc)
        )
    return report(p, sol)


def _allocate_tiltable(vehicle, w, u_pref, solver, **options) -> AllocationResult:
    """:func:`~hoverkit.alloc.tilt_allocation.allocate_tiltable` with the checked options."""
    if solver != "clarabel":
        raise OptionError(
            f"{vehicle.name} has tiltable units: its allocation is a second-order-cone QP "
            f"that clarabel solves; drop solver={solver!r}"
        )
    return allocate_tiltable(
        vehicle,
        w,
        method=options["method"],
        preferred=u_pref,
        weights=options["weights"],
        regularization=options["regularization"],
        groups=options["stage_rows"],
        tolerance=options["tolerance"],
        rank_tolerance=options["rank_tolerance"],
    )


def report(p: AllocationProblem, sol: AllocationSolution) -> AllocationResult:
    """The :class:`AllocationResult` of a solved problem, in N and N m."""
    u = np.clip(np.asarray(sol.x, dtype=float) * p.unit, p.vehicle.lower, p.vehicle.upper)
    return make_result(
        vehicle=p.vehicle,
        method=p.method,
        wanted=p.wanted,
        thrust=u,
        A=p.A,
        null=p.null,
        rank=p.rank,
        tolerance=p.tolerance,
        iterations=sol.iterations,
        solver=sol.solver,
        kkt_residual=None if sol.residual is None else sol.residual * p.unit,
        scale=sol.scale,
        message=sol.message,
        status=sol.status,
    )


# --- solving, one function per method -----------------------------------------------------------
class _NotAnswered(Exception):
    """An :class:`Unanswered` or :class:`SolverError` with the iterations and backend so far."""

    def __init__(self, exc: Exception, iterations: int, solver: str) -> None:
        super().__init__(str(exc))
        self.iterations, self.solver = iterations, solver


def _solve_exact(problem: QPProblem, solver: str) -> tuple[np.ndarray, int, str, float]:
    """Solve a QP and refine it on its face; returns ``(x, iterations, solver, kkt_residual)``.

    Raises :class:`Unanswered` unless the backend layer returns ``"optimal"``.
    """
    sol = solve_qp(problem, solver=solver, tolerance=QP_TOLERANCE.get(solver, KKT_ACCEPT_RTOL))
    if sol.status == "infeasible":
        raise Unanswered(
            f"an allocation QP was reported infeasible, which its bounds exclude ({sol.message})"
        )
    if not sol.optimal:
        raise Unanswered(f"an allocation QP was not solved: {sol.message}")
    x = np.clip(sol.x, problem.lower, problem.upper)
    refined = polish(problem, x) if solver != "active-set" else None
    if refined is not None:
        x, residual = refined
    else:
        residual = kkt_residual(problem, x)
    return x, sol.iterations, sol.solver, residual


def _lexicographic(
    p: AllocationProblem, stages: list[np.ndarray], solver: str
) -> AllocationSolution:
    """Stage ``k`` minimises ``||S_k W (A u - w)||^2`` over the box holding every earlier
    stage's optimum exactly, then ``||u - u_pref||^2`` picks one input among the optimal ones
    (Michieletto et al. eq. 9-11)."""
    A, lo, hi, y = p.A, p.lower, p.upper, p.wrench
    held, iterations, used = None, 0, solver
    try:
        for rows in stages:
            stage = stage_problem(A, lo, hi, y, rows, p.weights, held)
            x, its, used, _ = _solve_exact(stage, solver)
            iterations += its
            stacked = rows @ A if held is None else np.vstack([held[0], rows @ A])
            held = independent_rows(stacked, x)
        tie = tie_break_problem(lo, hi, p.preferred, held)
        x, its, used, residual = _solve_exact(tie, solver)
    except (Unanswered, SolverError) as exc:
        raise _NotAnswered(exc, iterations, used) from exc
    return AllocationSolution(x=x, iterations=iterations + its, solver=used, residual=residual)


def _solve_priority(p: AllocationProblem) -> AllocationSolution:
    return _lexicographic(p, p.stage_rows, p.solver)


def _solve_pinv(p: AllocationProblem) -> AllocationSolution:
    pinv = np.linalg.pinv(p.A, rcond=p.rank_tolerance)
    return AllocationSolution(x=np.clip(pinv @ p.wrench, p.lower, p.upper), solver="numpy")


def _solve_direct(p: AllocationProblem) -> AllocationSolution:
    """The largest ``lambda <= 1`` with ``A u = lambda w`` in the box (LP), then the input
    nearest ``u_pref`` holding that ``A u``."""
    lp = solve_lp(direct_lp(p.A, p.lower, p.upper, p.wrench), solver=p.lp_solver)
    if lp.status == "infeasible":
        return AllocationSolution(
            x=np.clip(p.preferred, p.lower, p.upper),
            iterations=lp.iterations,
            solver=lp.solver,
            message=f"direct allocation LP: {lp.message}",
            status="infeasible",
        )
    if not lp.optimal:
        exc = Unanswered(f"the direct allocation LP was not solved: {lp.message}")
        raise _NotAnswered(exc, lp.iterations, lp.solver)
    scale = float(min(max(lp.x[-1], 0.0), 1.0))
    x_lp = np.clip(lp.x[:-1], p.lower, p.upper)
    tie = tie_break_problem(p.lower, p.upper, p.preferred, independent_rows(p.A, x_lp))
    try:
        x, its, qp_solver, residual = _solve_exact(tie, p.solver)
    except (Unanswered, SolverError) as exc:  # the LP's vertex is an answer too
        return AllocationSolution(
            x=x_lp,
            iterations=lp.iterations,
            solver=lp.solver,
            scale=scale,
            message=f"kept the LP vertex (the tie-break QP failed: {exc})",
        )
    return AllocationSolution(
        x=x,
        iterations=lp.iterations + its,
        solver=f"{lp.solver}+{qp_solver}",
        residual=residual,
        scale=scale,
    )


def _solve_wls(p: AllocationProblem) -> AllocationSolution:
    """The wls optimum, without the regularization's bias beyond the tolerance.

    The regularization only selects among inputs; it never costs wrench beyond the tolerance.
    When the part of ``r = w - A u`` that the free rotors ``F`` can make exceeds the tolerance
    (the bias, order ``eps`` x the thrust range), the answer is the ``eps -> 0`` limit:
    ``u_F += pinv(W A_F) W r`` on the same face when it verifies (:func:`_limit_on_face`), else
    the limit problem solved exactly (:func:`_limit`).  When the bias is within the tolerance
    but the residual is not, an LP decides whether the bounds bind (:func:`_wls_reach`).
    """
    prob = wls_problem(
        p.A,
        p.lower,
        p.upper,
        p.wrench,
        weights=p.weights,
        regularization=p.regularization,
        preferred=p.preferred,
    )
    try:
        x, iterations, used, residual = _solve_exact(prob, p.solver)
    except (Unanswered, SolverError) as exc:
        raise _NotAnswered(exc, 0, p.solver) from exc
    sol = AllocationSolution(x=x, iterations=iterations, solver=used, residual=residual)
    u = np.clip(x * p.unit, p.vehicle.lower, p.vehicle.upper)
    r = p.wanted - p.A @ u
    if float(np.max(np.abs(r))) <= p.tolerance:
        return _wls_reach(p, sol, r)
    free = ~at_bound(u, p.vehicle.lower, p.vehicle.upper)
    step = np.zeros_like(x)
    step[free] = np.linalg.pinv(p.weights[:, None] * p.A[:, free], rcond=RANK_RTOL) @ (
        p.weights * (p.wrench - p.A @ x)
    )
    if float(np.max(np.abs(p.A @ step))) * p.unit <= p.tolerance:
        return _wls_reach(p, sol, r)
    limit = _limit_on_face(p, x + step)
    if limit is not None:
        sol.x, sol.residual = limit
        return sol
    exact = _limit(p)
    exact.iterations += iterations
    return exact


def _wls_reach(p: AllocationProblem, sol: AllocationSolution, r: np.ndarray) -> AllocationSolution:
    """The status of a wls optimum whose bias is within the tolerance.  A residual within the
    tolerance is ``ok`` (the vocabulary's meaning: the wrench is produced within the
    tolerance), as the real-time allocator and :func:`make_result` decide it, whether or not
    the bounds keep the last of it out of reach; beyond it an LP decides exactly whether the
    bounds bind (is ``w`` in ``A(box)``?): ``saturated`` when they do, and a reachable wrench
    that the optimum misses by more than the tolerance gets the exact limit."""
    outside = float(np.max(np.abs(p.null @ p.wanted), initial=0.0)) if len(p.null) else 0.0
    residual = float(np.max(np.abs(r)))
    if outside > p.tolerance or residual <= p.tolerance:
        return sol
    lo, hi = np.asarray(p.vehicle.lower), np.asarray(p.vehicle.upper)
    try:
        in_range = p.wanted - p.null.T @ (p.null @ p.wanted)
        reach = wrench_reachable(p.A, lo, hi, in_range, null=p.null)
    except SolverError as exc:
        sol.status = "solver_error"
        sol.message = (
            "the thrusts are the wls optimum, but whether the wanted wrench is reachable was "
            f"not decided: {exc}"
        )
        return sol
    if not reach:
        sol.status = "saturated"
        return sol
    exact = _limit(p)
    exact.iterations += sol.iterations
    return exact


def _limit_on_face(p: AllocationProblem, x: np.ndarray) -> tuple[np.ndarray, float] | None:
    """``(x, kkt_residual)`` when the face's limit candidate ``x`` lies in the box and is the
    limit solution: optimal for ``min ||W (A u - w)||^2`` over the box and, holding that ``A u``,
    for ``min ||u - u_pref||^2`` (both KKT residuals within ``KKT_ACCEPT_RTOL``); else None."""
    slack = ROUND_OFF_RTOL * (1.0 + p.upper - p.lower)
    if np.any(x < p.lower - slack) or np.any(x > p.upper + slack):
        return None
    x = np.clip(x, p.lower, p.upper)
    accept = KKT_ACCEPT_RTOL * (1.0 + float(np.max(np.abs(x))))
    stage = stage_problem(p.A, p.lower, p.upper, p.wrench, np.eye(6), p.weights, None)
    if kkt_residual(stage, x) > accept:
        return None
    tie = tie_break_problem(p.lower, p.upper, p.preferred, independent_rows(p.A, x))
    residual = kkt_residual(tie, x)
    return (x, residual) if residual <= accept else None


def _limit(p: AllocationProblem) -> AllocationSolution:
    """The ``eps -> 0`` limit of the wls problem, exactly: ``min ||W (A u - w)||^2`` over the
    box, then ``min ||u - u_pref||^2`` holding that optimum (one priority stage of all axes;
    the box-only active-set solver takes neither, so ``solver="active-set"`` uses clarabel)."""
    return _lexicographic(p, [np.eye(6)], "clarabel" if p.solver == "active-set" else p.solver)


SOLVE = {
    "wls": _solve_wls,
    "priority": _solve_priority,
    "direct": _solve_direct,
    "pinv": _solve_pinv,
}


#: A wanted wrench beyond this many times what the vehicle can produce at all is refused as bad
#: input: forces against the sum of the rotors' largest thrust magnitudes [N], moments against
#: that sum times the largest moment arm ``|p x z + s c z|`` [m] (N m).
WRENCH_LIMIT_FACTOR = 1e3
#: The smallest moment arm [m] of :func:`wrench_limits` (a vehicle whose rotors all sit on its
#: centre still takes moments of that size).
MIN_MOMENT_ARM = 1e-3


def wrench_limits(vehicle: Vehicle) -> tuple[float, float]:
    """``(force [N], moment [N m])`` beyond which :func:`allocate` refuses a wanted wrench."""
    return wrench_limits_of(vehicle.lower, vehicle.upper, vehicle.moment_matrix)


def wrench_limits_of(lower, upper, moment_matrix) -> tuple[float, float]:
    """:func:`wrench_limits` from the rotors' thrust bounds [N] and moment matrix (3 x n, m)."""
    thrust = float(np.sum(np.maximum(np.abs(lower), np.abs(upper))))
    arm = float(np.max(np.linalg.norm(moment_matrix, axis=0), initial=0.0))
    return WRENCH_LIMIT_FACTOR * thrust, WRENCH_LIMIT_FACTOR * thrust * max(arm, MIN_MOMENT_ARM)


def check_wrench_magnitude(vehicle: Vehicle, w: np.ndarray) -> None:
    """Raise :class:`OptionError` naming the axis for a wrench component [N, N m] beyond
    :func:`wrench_limits` (a typo such as ``1e300``, not a saturating request)."""
    force, moment = wrench_limits(vehicle)
    for k, (axis, value) in enumerate(zip(AXES, w, strict=True)):
        limit, unit = (force, "N") if k < 3 else (moment, "N m")
        if abs(value) > limit:
            raise OptionError(
                f"wrench {axis} = {value:g} {unit} is beyond {WRENCH_LIMIT_FACTOR:g} times what "
                f"{vehicle.name} can produce (limit {limit:.4g} {unit}); give a wrench in its "
                "units (N, N m) and of its size"
            )


def check_preferred_in_bounds(vehicle: Vehicle, u_pref: np.ndarray) -> None:
    """Raise :class:`OptionError` for a preferred input [N] outside a rotor's thrust bounds."""
    lo, hi = np.asarray(vehicle.lower), np.asarray(vehicle.upper)
    slack = ROUND_OFF_RTOL * (1.0 + np.abs(hi - lo))
    for rid, u, a, b, e in zip(vehicle.ids, u_pref, lo, hi, slack, strict=True):
        if not a - e <= u <= b + e:
            raise OptionError(
                f"preferred thrust {u:g} N of rotor {rid} lies outside its bounds [{a:g}, {b:g}] "
                "N; give a preferred input within the bounds"
            )
