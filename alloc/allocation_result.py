"""The result of a wrench allocation (:func:`hoverkit.alloc.allocation.allocate` and the
tiltable allocation): the thrusts, what they achieve, and the status that says whether the
wanted wrench was produced (docs/design.md §7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .allocation_data import wrench_reachable
from .errors import SolverError
from .vehicle import Vehicle

STATUSES = ("ok", "saturated", "unreachable", "infeasible", "solver_error")


@dataclass(frozen=True)
class AllocationResult:
    """Rotor thrusts for a wanted wrench, and what they achieve.

    Attributes
    ----------
    method, status : str
        The method and one of :data:`STATUSES`: ``ok`` (the wanted wrench lies within reach
        and is produced: within ``tolerance``, or for ``wls`` up to the regularization's small
        bias, since whether the bounds bind is decided exactly by an LP), ``saturated`` (the
        bounds keep it out of reach: ``achieved`` is the best reachable by the method's
        criterion), ``unreachable`` (it has a component no input can produce, see
        ``unreachable``), ``infeasible`` (``direct`` only: not even ``lambda = 0`` fits the
        bounds), ``solver_error``.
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


class Unanswered(Exception):
    """A solve gave no answer (the layer's status ``solver_error``, or an infeasibility that a
    well-posed allocation problem cannot have); ``str()`` names the backend status and the
    residuals.  :func:`allocate` turns it into a result with status ``solver_error``."""


def unanswered_result(
    vehicle: Vehicle,
    method: str,
    w: np.ndarray,
    A: np.ndarray,
    null: np.ndarray,
    rank: int,
    iterations: int,
    solver: str,
    message: str,
) -> AllocationResult:
    """The result of an allocation that the solvers could not answer: status
    ``solver_error``, ``message`` naming the backend status and residuals, and no thrusts
    (``thrust``, ``achieved`` and ``unallocated`` are NaN; no rotor is reported at a bound)."""
    nan6 = np.full(6, np.nan)
    thrust = np.full(vehicle.n, np.nan)
    for arr in (thrust, w, nan6):
        arr.setflags(write=False)
    return AllocationResult(
        method=method,
        status="solver_error",
        vehicle=vehicle.name,
        failed=tuple(sorted(vehicle.failed)),
        ids=vehicle.ids,
        thrust=thrust,
        wanted=w,
        achieved=nan6,
        unallocated=nan6,
        saturated=(),
        at_lower=(),
        at_upper=(),
        iterations=int(iterations),
        rank=rank,
        unreachable=tuple(tuple(float(v) for v in row) for row in null),
        scale=None,
        solver=solver,
        kkt_residual=None,
        tilt=None,
        message=message,
    )


def build_result(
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
        try:
            reach = wrench_reachable(A, lo, hi, w - null.T @ (null @ w))
        except SolverError as exc:
            status = "solver_error"
            message = "; ".join(
                m
                for m in (
                    message,
                    f"the thrusts are the wls optimum, but whether the wanted "
                    f"wrench is reachable was not decided: {exc}",
                )
                if m
            )
        else:
            status = "ok" if reach else "saturated"
            bias = float(np.max(np.abs(unallocated)))
            if reach and bias > tol:
                message = "; ".join(
                    m
                    for m in (
                        message,
                        f"the wanted wrench is reachable, but the regularization's pull to the "
                        f"preferred input leaves {bias:.3g} unallocated (it scales with the "
                        "thrust range); lower regularization or pass preferred= near the answer",
                    )
                    if m
                )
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
