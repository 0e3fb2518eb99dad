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

import numpy as np

from hoverkit.alloc.tolerances import ALLOCATION_ROUND_OFF, QP_TOLERANCE

from .allocation_data import (
    AXES,
    check_regularization,
    direct_lp,
    independent_rows,
    left_null_space,
    preferred_input,
    priority_groups,
    stage_problem,
    tie_break_problem,
    wls_problem,
    wrench_vector,
    wrench_weights,
)
from .allocation_result import (
    AllocationResult,
    Unanswered,
    build_result,
    unanswered_result,
)
from .errors import OptionError, SolverError
from .qp_backends import QP_SOLVERS, QPProblem, solve_lp, solve_qp
from .qp_exact import kkt_residual, polish
from .tilt_allocation import allocate_tiltable
from .vehicle import Vehicle

__all__ = [
    "DEFAULT_REGULARIZATION",
    "METHODS",
    "allocate",
]

METHODS = ("wls", "priority", "direct", "pinv")
DEFAULT_REGULARIZATION = 1e-6
REFERENCE_TOLERANCE = QP_TOLERANCE["clarabel"]


# --- solving -----------------------------------------------------------------------------------
def _solve_exact(problem: QPProblem, solver: str) -> tuple[np.ndarray, int, str, float]:
    """Solve a QP and refine it on its face; returns ``(x, iterations, solver, kkt_residual)``.

    Raises :class:`Unanswered` unless the backend layer returns ``"optimal"``.
    """
    sol = solve_qp(problem, solver=solver, tolerance=QP_TOLERANCE.get(solver, 1e-10))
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
    check_preferred_in_bounds(vehicle, u_pref)
    check_wrench_magnitude(vehicle, w)
    stage_rows = priority_groups(groups, hover_direction) if method == "priority" else None
    if vehicle.tiltable:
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
    rank, null = left_null_space(A, rtol)
    # The solvers see the problem in units of the largest thrust bound s [N]: u = s x, w = s y.
    # Both terms of the wls objective scale by s^2, so the optimum is the same, but the solvers'
    # tolerances (absolute) then mean the same thing for a 1 N and a 1e9 N vehicle.
    unit = float(max(np.max(np.abs(vehicle.lower)), np.max(np.abs(vehicle.upper)), 1e-300))
    lo, hi = np.asarray(vehicle.lower) / unit, np.asarray(vehicle.upper) / unit
    w_phys = w
    w, u_pref = w / unit, u_pref / unit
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
            used = lp.solver
            if lp.status == "infeasible":
                status_override = "infeasible"
                u = np.clip(u_pref, lo, hi)
                message = f"direct allocation LP: {lp.message}"
            elif not lp.optimal:
                raise Unanswered(f"the direct allocation LP was not solved: {lp.message}")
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
                except (Unanswered, SolverError) as exc:  # the LP's vertex is an answer too
                    u = u_lp
                    message = f"kept the LP vertex (the tie-break QP failed: {exc})"
    except (Unanswered, SolverError) as exc:
        return unanswered_result(vehicle, method, w_phys, A, null, rank, iterations, used, str(exc))
    u = np.clip(np.asarray(u, dtype=float) * unit, vehicle.lower, vehicle.upper)
    residual = None if residual is None else residual * unit
    # round-off of a solve at the vehicle's own scale is not a wrench left unallocated
    tol = max(tol, ALLOCATION_ROUND_OFF * unit * vehicle.n)
    return build_result(
        vehicle,
        method,
        w_phys,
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


#: A wanted wrench beyond this many times what the vehicle can produce at all is refused as bad
#: input: forces against the sum of the rotors' largest thrust magnitudes [N], moments against
#: that sum times the largest moment arm ``|p x z + s c z|`` [m] (N m).
WRENCH_LIMIT_FACTOR = 1e3


def wrench_limits(vehicle: Vehicle) -> tuple[float, float]:
    """``(force [N], moment [N m])`` beyond which :func:`allocate` refuses a wanted wrench."""
    thrust = float(np.sum(np.maximum(np.abs(vehicle.lower), np.abs(vehicle.upper))))
    arm = float(np.max(np.linalg.norm(vehicle.moment_matrix, axis=0), initial=0.0))
    return WRENCH_LIMIT_FACTOR * thrust, WRENCH_LIMIT_FACTOR * thrust * max(arm, 1e-3)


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
    slack = 1e-12 * (1.0 + np.abs(hi - lo))
    for rid, u, a, b, e in zip(vehicle.ids, u_pref, lo, hi, slack, strict=True):
        if not a - e <= u <= b + e:
            raise OptionError(
                f"preferred thrust {u:g} N of rotor {rid} lies outside its bounds [{a:g}, {b:g}] "
                "N; give a preferred input within the bounds"
            )
