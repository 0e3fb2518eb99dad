"""Static hover of vehicles with tiltable units through A' (Hamandi et al. eq. 15-17).

With the vector allocation matrix ``A'`` (:func:`hoverkit.alloc.tilting.vector_allocation`) a
vehicle hovers statically when ``rank A'_m = 3`` and the weight fits in the zero-moment force
set: some ``x`` with ``A'_f x = m g d``, ``A'_m x = 0``, ``x_i in C_i``
(:func:`tiltable_static_hover`).  The witness minimises the largest unit thrust [N] (one SOCP,
:func:`hover_witness`) and is checked against the nonlinear model (eq. 2).  Directions are in the
body frame, attitudes roll/pitch in rad (:func:`orientation_of`, :func:`hover_direction`).

The force set, its support function and certified ODL
(:mod:`hoverkit.feasibility.tiltable_support`) and the conic program
(:mod:`hoverkit.feasibility.tiltable_conic`) are re-exported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoverkit.alloc import OptionError, SolverError, Vehicle
from hoverkit.alloc.numerics import RANK_RTOL, numeric_rank
from hoverkit.alloc.tilting import VectorAllocation, unit_wrench, vector_allocation

from .force_set import bounded_vehicle
from .tiltable_conic import CONIC_SOLVERS, ConicData, build_conic, conic_backend
from .tiltable_support import (
    SupportOracle,
    TiltableForceSet,
    force_oracle,
    force_span_rank,
    support_value,
    tiltable_force_set,
    unit_thrust_sum,
)

__all__ = [
    "CONIC_SOLVERS",
    "RANK_RTOL",
    "ConicData",
    "SupportOracle",
    "TiltableForceSet",
    "TiltableHoverResult",
    "build_conic",
    "conic_backend",
    "force_oracle",
    "force_span_rank",
    "hover_direction",
    "hover_witness",
    "numeric_rank",
    "orientation_of",
    "support_value",
    "tiltable_force_set",
    "tiltable_static_hover",
    "unit_thrust_sum",
]


# --- static hover through A' (eq. 15-17) -------------------------------------------------------


def orientation_of(direction: np.ndarray) -> tuple[float, float]:
    """Roll and pitch ``(phi, theta)`` [rad] that put body ``direction`` up (ZYX, yaw 0):
    ``R^T e3 = (-sin theta, cos theta sin phi, cos theta cos phi)``."""
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return math.atan2(d[1], d[2]), math.asin(max(-1.0, min(1.0, -d[0])))


def hover_direction(roll: float, pitch: float) -> np.ndarray:
    """Body-frame direction of world up at roll ``phi``, pitch ``theta`` [rad] (ZYX, yaw 0)."""
    return np.array(
        [-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll)]
    )


@dataclass(frozen=True)
class TiltableHoverResult:
    """Static hover of a vehicle through A' (Hamandi eq. 15-17), with its witness.

    ``thrust`` ``{id: N}`` and ``angles`` ``{id: (alpha, beta)}`` [rad] realise force ``m g
    direction`` (body frame) with zero moment; ``residual_force_n``/``residual_moment_nm`` are
    those of the nonlinear model (eq. 2) at the witness.  ``roll``/``pitch`` [rad] is an attitude
    that puts ``direction`` up.  ``max_thrust_n`` is the largest unit thrust (minimised).

    ``status`` is ``"feasible"``, ``"infeasible"`` (answered: a rank condition fails or the
    weight provably does not fit), ``"solver_error"`` (an SOCP was not answered, or a witness of
    exact unit sets failed its check) or ``"undetermined"`` (the witness of convex-hull unit sets
    is not realisable by the units); the last two are no verdict, ``reason`` says why.
    """

    status: str
    direction: np.ndarray | None
    thrust: dict[int, float]
    angles: dict[int, tuple[float, float]]
    x: np.ndarray | None
    max_thrust_n: float
    residual_force_n: float
    residual_moment_nm: float
    rank_moment: int
    exact: bool
    reason: str
    weight_n: float

    @property
    def feasible(self) -> bool:
        """Whether the vehicle can hover statically."""
        return self.status == "feasible"

    @property
    def orientation(self) -> tuple[float, float] | None:
        """``(roll, pitch)`` [rad] of a hover attitude (None when not hoverable)."""
        return None if self.direction is None else orientation_of(self.direction)

    def to_dict(self) -> dict:
        """JSON-ready summary (angles in degrees where the key says ``_deg``)."""
        ori = self.orientation
        return {
            "status": self.status,
            "reason": self.reason,
            "exact": self.exact,
            "direction": None if self.direction is None else self.direction.tolist(),
            "roll_deg": None if ori is None else math.degrees(ori[0]),
            "pitch_deg": None if ori is None else math.degrees(ori[1]),
            "thrust_n": {str(k): v for k, v in self.thrust.items()},
            "alpha_deg": {str(k): math.degrees(a) for k, (a, _) in self.angles.items()},
            "beta_deg": {str(k): math.degrees(b) for k, (_, b) in self.angles.items()},
            "max_thrust_n": self.max_thrust_n,
            "residual_force_n": self.residual_force_n,
            "residual_moment_nm": self.residual_moment_nm,
            "rank_moment": self.rank_moment,
            "weight_n": self.weight_n,
        }


def hover_witness(
    vehicle: Vehicle, direction, *, alloc: VectorAllocation | None = None, solver: str = "clarabel"
) -> tuple[str, np.ndarray | None]:
    """``x`` with ``A' x = (m g d, 0)``, ``x_i in C_i``, minimising the largest unit thrust
    (one SOCP); ``("infeasible", None)`` when the weight does not fit in that direction."""
    alloc = alloc or vector_allocation(vehicle)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    data = build_conic(
        alloc, alloc.matrix, np.concatenate([vehicle.weight * d, np.zeros(3)]), minmax=True
    )
    if data is None:
        return "infeasible", None
    q = np.zeros(data.n_var)
    q[data.tau] = 1.0
    status, z = conic_backend(data, solver).solve(q)
    return status, None if z is None else z[: data.n_x]


def tiltable_static_hover(
    vehicle: Vehicle,
    *,
    direction=None,
    bounds: str = "thrust",
    solver: str = "clarabel",
    tol: float = 1e-6,
) -> TiltableHoverResult:
    """Static hover through A' (eq. 15-17): ``rank A'_m = 3`` and the weight in the force set.

    Parameters
    ----------
    direction : (3,), optional
        Body-frame direction to hold up.  Default: body z if the weight fits there, else the
        sampled direction in which the force set reaches farthest.
    tol : float
        Accepted residual of the witness in the nonlinear model [N, N m].
    """
    veh = bounded_vehicle(vehicle, bounds)
    alloc = vector_allocation(veh)
    rank_m = numeric_rank(alloc.moment_rows)
    empty = TiltableHoverResult(
        "infeasible",
        None,
        {},
        {},
        None,
        math.nan,
        math.nan,
        math.nan,
        rank_m,
        alloc.exact,
        "",
        vehicle.weight,
    )
    if rank_m < 3:
        return _replace(
            empty,
            reason=f"rank(A'_m) = {rank_m} < 3 (eq. 15): the moment cannot be set about every axis",
        )
    if direction is not None:
        candidates = [np.asarray(direction, dtype=float)]
        if candidates[0].shape != (3,) or np.linalg.norm(candidates[0]) < 1e-12:
            raise OptionError(f"direction {direction!r} must be a nonzero 3-vector")
    else:
        candidates = [np.array([0.0, 0.0, 1.0])]
    try:
        _, x, d = _find_witness(veh, alloc, candidates[0], direction is None, solver)
    except SolverError as exc:
        return _replace(
            empty,
            status="solver_error",
            reason=f"a solver did not answer, so whether the weight fits is unknown: {exc}",
        )
    if x is None:
        where = (
            "along body z or any sampled direction"
            if direction is None
            else "along the given direction"
        )
        return _replace(
            empty,
            reason=f"the weight {vehicle.weight:.4g} N does not fit in the "
            f"zero-moment force set {where} (eq. 16)",
        )
    thrust, angles = alloc.unit_commands(x)
    w = unit_wrench(veh, thrust, angles)
    res_f = float(np.linalg.norm(w[:3] - vehicle.weight * d))
    res_m = float(np.linalg.norm(w[3:]))
    ok = res_f <= tol * max(1.0, vehicle.weight) and res_m <= tol * max(1.0, vehicle.weight)
    if not ok:
        # the witness of the convex (hull) problem fails its check in the nonlinear model: with
        # exact unit sets that is a numerical failure, with hulls the question stays open
        reason = (
            f"the SOCP witness is not realisable by the units (residual {res_f:.2e} N, "
            f"{res_m:.2e} N m): "
            + (
                "the witness failed its check"
                if alloc.exact
                else "the convex-hull answer does not carry over, so whether the units hover "
                "is not decided"
            )
        )
        return TiltableHoverResult(
            "solver_error" if alloc.exact else "undetermined",
            d,
            thrust,
            angles,
            x,
            max(thrust.values()),
            res_f,
            res_m,
            rank_m,
            alloc.exact,
            reason,
            vehicle.weight,
        )
    return TiltableHoverResult(
        "feasible",
        d,
        thrust,
        angles,
        x,
        max(abs(t) for t in thrust.values()),
        res_f,
        res_m,
        rank_m,
        alloc.exact,
        "the weight fits in the zero-moment force set",
        vehicle.weight,
    )


def _find_witness(
    veh: Vehicle, alloc: VectorAllocation, first: np.ndarray, search: bool, solver: str
) -> tuple[str, np.ndarray | None, np.ndarray]:
    """The hover witness along ``first`` (body frame) or, with ``search``, along the sampled
    direction in which the zero-moment force set reaches farthest: ``(status, x, d)`` with ``d``
    the unit direction tried last and ``x`` None when the weight does not fit.

    "Does not fit" comes only from answered SOCPs: the witness problem certified infeasible,
    the search's farthest reach below the weight [N], or a zero-moment set the layer certified
    empty.

    Raises
    ------
    SolverError
        A witness or support SOCP was not answered (never read as "no direction").
    """
    status, x = hover_witness(veh, first, alloc=alloc, solver=solver)
    d = first / np.linalg.norm(first)
    if x is not None or not search:
        return status, x, d
    oracle = SupportOracle(alloc, alloc.force_rows, alloc.moment_rows, np.zeros(3), solver=solver)
    from .force_set import fibonacci_sphere

    best, best_y = -math.inf, None
    for dd in fibonacci_sphere(200):
        try:
            _, y = oracle(dd)
        except SolverError:
            if oracle.feasible:  # not answered: re-raise, never "no direction"
                raise
            return "infeasible", None, d  # the layer certified the zero-moment set empty
        if np.linalg.norm(y) > best:
            best, best_y = float(np.linalg.norm(y)), y
    if best_y is None or best < veh.weight * (1 - 1e-9) or np.linalg.norm(best_y) == 0.0:
        return "infeasible", None, d
    d = best_y / np.linalg.norm(best_y)
    status, x = hover_witness(veh, d, alloc=alloc, solver=solver)
    return status, x, d


def _replace(result: TiltableHoverResult, **changes) -> TiltableHoverResult:
    from dataclasses import replace

    return replace(result, **changes)
