"""Static hover of vehicles with tiltable units through A' (Hamandi et al. eq. 15-17).

With the vector allocation matrix ``A'`` (:func:`hoverkit.alloc.tilting.vector_allocation`) a
vehicle hovers statically when ``rank A'_m = 3`` and the weight fits in the zero-moment force
set: some ``x`` with ``A'_f x = m g d``, ``A'_m x = 0``, ``x_i in C_i``
(:func:`tiltable_static_hover`).  The witness minimises the largest unit thrust [N] (one SOCP,
:func:`hover_witness`) and is checked against the nonlinear model (eq. 2).  Without a given
direction, "does not hover" needs a certificate: the zero-moment set certified empty, a
certified upper bound on its longest force below the weight (a covering bound on the support
function, :func:`~hoverkit.feasibility.tiltable.force_set.force_reach`), or every zero-moment
force certified longer than the weight; else the answer is ``undetermined`` with the bounds.
Directions are in the body frame, attitudes roll/pitch in rad (:func:`orientation_of`,
:func:`hover_direction`).

The force set, its support function and certified ODL
(:mod:`hoverkit.feasibility.tiltable.force_set`) and the conic program
(:mod:`hoverkit.feasibility.tiltable.conic`) are re-exported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hoverkit.alloc.errors import OptionError, SolverError
from hoverkit.alloc.numerics import numeric_rank
from hoverkit.alloc.qp_backends import accept_tolerance
from hoverkit.alloc.tilting import VectorAllocation, unit_wrench, vector_allocation
from hoverkit.alloc.tolerances import CONIC_TOLERANCE, STRICT_RTOL
from hoverkit.alloc.vehicle import Vehicle
from hoverkit.feasibility.force_sets.zero_moment import bounded_vehicle
from hoverkit.feasibility.tiltable.conic import build_conic, conic_backend
from hoverkit.feasibility.tiltable.force_set import (
    SupportOracle,
    force_reach,
    nearest_force,
    unit_thrust_sum,
)

__all__ = [
    "TiltableHoverResult",
    "hover_direction",
    "hover_witness",
    "orientation_of",
    "solver_pad",
    "strict_tolerance",
    "tiltable_static_hover",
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

    ``status`` is ``"feasible"``, ``"infeasible"`` (answered, with ``certificate``: ``"rank"``
    -- a rank condition fails, eq. 15; ``"empty"`` -- no input gives zero moment;
    ``"reach_upper"`` -- the certified bound on the longest zero-moment force is below ``W +
    eps``; ``"nearest_lower"`` -- every zero-moment force is longer than ``W``; along a given
    direction ``"direction"`` -- its witness SOCP is certified infeasible -- or
    ``"direction_boundary"`` -- the weight only touches the force set's boundary there),
    ``"solver_error"`` (an SOCP was not answered, or a witness of exact unit sets failed its
    check) or ``"undetermined"`` (the bounds found straddle the weight within the search's
    budget, or the witness of convex-hull unit sets is not realisable by the units); the last
    two are no verdict, ``reason`` says why.  ``evidence`` holds the numbers behind it [N]:
    ``weight_n``, ``strict_tolerance_n`` (``eps``), ``solver_pad_n``, and when computed
    ``reach_lower_n`` (the longest zero-moment force found), ``reach_upper_n`` (its certified
    upper bound), ``nearest_n`` (the shortest found), ``climb_room_n`` / ``descent_room_n``
    (``h(d) - W`` and ``W + h(-d)`` at the hover direction).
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
    certificate: str = ""
    evidence: dict = field(default_factory=dict)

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
            "certificate": self.certificate or None,
            "evidence": {
                k: (v.tolist() if isinstance(v, np.ndarray) else v)
                for k, v in self.evidence.items()
            },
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


#: Support SOCPs the search for a hover direction solves at most before it says
#: ``undetermined`` (with the bounds it reached).
SEARCH_EVALUATIONS = 4000
#: Each support value ``h(d)`` [N] is taken to be within ``PAD_FACTOR`` x the solver layer's
#: accepted tolerance x ``(1 + sum_i max |u_i|)`` of its true value (:func:`solver_pad`).
PAD_FACTOR = 10.0


def strict_tolerance(vehicle: Vehicle) -> float:
    """``eps`` [N]: ``STRICT_RTOL`` x the widest unit thrust range, the room a hover must leave
    (as the margin of fixed rotors, :func:`hoverkit.feasibility.static.verdict.strict_margin`)."""
    widths = [r.thrust[1] - r.thrust[0] for r in vehicle.rotors]
    return STRICT_RTOL * max(widths, default=0.0)


def solver_pad(vehicle: Vehicle) -> float:
    """``pad`` [N] added to every support value before it bounds anything from above:
    ``PAD_FACTOR accept_tolerance(CONIC_TOLERANCE) (1 + sum_i max |u_i|)``."""
    return PAD_FACTOR * accept_tolerance(CONIC_TOLERANCE) * (1.0 + unit_thrust_sum(vehicle))


def tiltable_static_hover(
    vehicle: Vehicle,
    *,
    direction=None,
    bounds: str = "thrust",
    solver: str = "clarabel",
    tol: float = 1e-6,
    max_evaluations: int | None = None,
) -> TiltableHoverResult:
    """Static hover through A' (eq. 15-17): ``rank A'_m = 3`` and the weight in the force set.

    With ``F = {A'_f x : A'_m x = 0, x_i in C_i}`` (eq. 12, convex and compact) and ``W = m g``
    [N], the vehicle hovers at the attitude that puts body direction ``d`` up when ``W d`` is in
    ``F`` (eq. 16) and the thrust along ``d`` can still be raised and lowered there:

        h(d) >= W + eps   and   -h(-d) <= W - eps,

    with ``h`` the support function of ``F`` and ``eps`` = :func:`strict_tolerance` (a hover
    that only touches the boundary of ``F`` does not count, as for fixed rotors touching a
    bound); both are checked with the solver tolerance :func:`solver_pad` against them.
    Without ``direction`` every ``d`` is a candidate; ``F`` meets the sphere ``|f| = W`` exactly
    when ``min |f| <= W <= max |f|`` over ``F`` (``F`` is convex, hence connected).

    A verdict needs a witness or a certificate:

    - ``feasible``: an ``x`` with ``A' x = (W d, 0)`` (the SOCP of :func:`hover_witness`),
      checked in the nonlinear model (eq. 2), and the two support values above;
    - ``infeasible``: ``rank A'_m < 3`` (eq. 15); along a given ``direction``, the witness SOCP
      certified infeasible or ``h(d) + pad < W + eps``; otherwise the zero-moment set certified
      empty, or ``max |f| <= upper < W + eps`` with ``upper`` the covering bound of
      :func:`~hoverkit.feasibility.tiltable.force_set.force_reach`, or every force longer than
      ``W`` (``u . f >= -h(-u) - pad > W`` for ``u`` towards the nearest force,
      :func:`~hoverkit.feasibility.tiltable.force_set.nearest_force`);
    - otherwise ``undetermined`` (the bounds straddle the weight after ``max_evaluations``
      support SOCPs; ``evidence`` holds the best force found and the certified upper bound [N])
      or ``solver_error`` (an SOCP was not answered).

    Bounds on ``F`` are for the convex hull of the unit sets when a unit's set is not convex
    (``exact`` False): an ``infeasible`` certificate holds for the units too, a witness is
    checked against them.

    Parameters
    ----------
    direction : (3,), optional
        Body-frame direction to hold up.  Default: body z if it hovers there, else a direction
        found from the support function of ``F``.
    tol : float
        Accepted residual of the witness in the nonlinear model [N, N m].
    max_evaluations : int, optional
        Support SOCPs the direction search may solve (default :data:`SEARCH_EVALUATIONS`).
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
            certificate="rank",
        )
    if direction is not None:
        first = np.asarray(direction, dtype=float)
        if first.shape != (3,) or np.linalg.norm(first) < 1e-12:
            raise OptionError(f"direction {direction!r} must be a nonzero 3-vector")
    else:
        first = np.array([0.0, 0.0, 1.0])
    try:
        budget = SEARCH_EVALUATIONS if max_evaluations is None else int(max_evaluations)
        found = _decide(veh, alloc, first, direction is None, solver, budget)
    except SolverError as exc:
        return _replace(
            empty,
            status="solver_error",
            reason=f"a solver did not answer, so whether the weight fits is unknown: {exc}",
        )
    if found.x is None:
        return _replace(
            empty,
            status=found.status,
            direction=found.direction,
            reason=found.reason,
            certificate=found.certificate,
            evidence=found.evidence,
        )
    x, d = found.x, found.direction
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
            evidence=found.evidence,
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
        evidence=found.evidence,
    )


@dataclass(frozen=True)
class _Found:
    """What :func:`_decide` found: a witness ``x`` along ``direction`` (``status`` feasible),
    or none with the status, reason, certificate and evidence of the verdict."""

    status: str
    x: np.ndarray | None
    direction: np.ndarray | None
    reason: str = ""
    certificate: str = ""
    evidence: dict = field(default_factory=dict)


def _room(oracle, d: np.ndarray, weight: float, eps: float, pad: float) -> tuple[str, dict]:
    """Whether the thrust along unit ``d`` can be raised and lowered at the hover ``W d``:
    ``"ok"`` when ``h(d) - pad >= W + eps`` and ``-h(-d) + pad <= W - eps`` (either way the
    solver's tolerance ``pad`` counts against the answer); ``"high"`` / ``"low"`` when certified
    not (``h(d) + pad < W + eps``, ``-h(-d) - pad > W - eps``); else ``"unclear"``.
    The evidence gives both room values [N]."""
    up, _ = oracle(d)
    down, _ = oracle(-d)
    low = -down
    evidence = {"climb_room_n": up - weight, "descent_room_n": weight - low}
    if up - pad >= weight + eps and low + pad <= weight - eps:
        return "ok", evidence
    if up + pad < weight + eps:
        return "high", evidence
    if low - pad > weight - eps:
        return "low", evidence
    return "unclear", evidence


def _segment_point(p: np.ndarray, q: np.ndarray, radius: float) -> np.ndarray:
    """The point of the segment ``[p, q]`` at distance ``radius`` from the origin, for
    ``|p| <= radius <= |q|`` (the larger root of ``|p + s (q - p)|^2 = radius^2``)."""
    v = q - p
    a, b, c = float(v @ v), 2.0 * float(p @ v), float(p @ p) - radius * radius
    if a <= 0.0:
        return q
    s = (-b + math.sqrt(max(0.0, b * b - 4.0 * a * c))) / (2.0 * a)
    return p + min(1.0, max(0.0, s)) * v


def _decide(
    veh: Vehicle,
    alloc: VectorAllocation,
    first: np.ndarray,
    search: bool,
    solver: str,
    max_evaluations: int,
) -> _Found:
    """The hover witness along ``first`` (body frame) or, with ``search``, along a direction
    found from the support function; else the certificate that none exists, or
    ``undetermined`` with the bounds reached (see :func:`tiltable_static_hover`).

    Raises
    ------
    SolverError
        A witness, support or nearest-force SOCP was not answered (never read as "no
        direction").
    """
    weight, eps, pad = veh.weight, strict_tolerance(veh), solver_pad(veh)
    evidence: dict = {"weight_n": weight, "strict_tolerance_n": eps, "solver_pad_n": pad}
    oracle = SupportOracle(alloc, alloc.force_rows, alloc.moment_rows, np.zeros(3), solver=solver)
    d = first / np.linalg.norm(first)
    _, x = hover_witness(veh, d, alloc=alloc, solver=solver)
    if x is not None:
        room, numbers = _room(oracle, d, weight, eps, pad)
        if room == "ok":
            return _Found("feasible", x, d, evidence=evidence | numbers)
        if not search:
            evidence |= numbers
            if room == "unclear":
                return _Found(
                    "undetermined",
                    None,
                    d,
                    "along the given direction the weight sits within the solver tolerance "
                    f"of the boundary of the zero-moment force set (climb room "
                    f"{numbers['climb_room_n']:.3g} N, descent room "
                    f"{numbers['descent_room_n']:.3g} N, tolerance {pad:.2g} N): whether the "
                    "hover leaves the units room is not decided",
                    evidence=evidence,
                )
            side = "raised" if room == "high" else "lowered"
            return _Found(
                "infeasible",
                None,
                d,
                f"along the given direction the weight {weight:.4g} N is held only at the "
                f"boundary of the zero-moment force set: the thrust could not be {side} "
                f"(climb room {numbers['climb_room_n']:.3g} N, descent room "
                f"{numbers['descent_room_n']:.3g} N; a hover that only touches the bounds "
                "does not count, eq. 16)",
                "direction_boundary",
                evidence,
            )
    elif not search:
        return _Found(
            "infeasible",
            None,
            None,
            f"the weight {weight:.4g} N does not fit in the zero-moment force set along the "
            "given direction (its witness SOCP is certified infeasible, eq. 16)",
            "direction",
            evidence,
        )
    empty_reason = (
        "no unit input gives zero moment: the zero-moment force set is empty (certified by "
        "the solver layer, eq. 16)"
    )
    p = nearest_force(alloc, solver=solver)
    if p is None or not oracle.feasible:
        return _Found("infeasible", None, None, empty_reason, "empty", evidence)
    nearest = float(np.linalg.norm(p))
    evidence["nearest_n"] = nearest
    if nearest > weight:  # the low side: every zero-moment force may be longer than W
        u = p / nearest
        down, _ = oracle(-u)
        lower = -down - pad  # u . f >= lower for every f in F, so |f| >= lower
        evidence["nearest_lower_n"] = lower
        if lower > weight:
            return _Found(
                "infeasible",
                None,
                None,
                f"every zero-moment force is longer than the weight {weight:.4g} N: its "
                f"component along {np.round(u, 4).tolist()} is at least {lower:.4g} N "
                f"(certified; the nearest force found is {nearest:.4g} N), so the thrust "
                "lower bounds keep it from hovering (eq. 16)",
                "nearest_lower",
                evidence,
            )
        return _Found(
            "undetermined",
            None,
            None,
            f"the weight {weight:.4g} N lies between the certified lower bound {lower:.4g} N "
            f"on the shortest zero-moment force and the shortest one found, {nearest:.4g} N: "
            "whether a hover exists is not decided",
            evidence=evidence,
        )
    reach = force_reach(
        oracle,
        radius_bound=unit_thrust_sum(veh),
        pad=pad,
        stop_above=weight + eps + pad,
        stop_below=weight + eps,
        max_evaluations=max_evaluations,
    )
    evidence |= reach.to_dict()
    if reach.upper_n < weight + eps:
        if reach.upper_n < weight:
            text = (
                f"the weight {weight:.4g} N does not fit in the zero-moment force set: no "
                f"zero-moment force is longer than {reach.upper_n:.4g} N"
            )
        else:
            text = (
                f"the weight {weight:.4g} N could at most be held at the boundary of the "
                f"zero-moment force set (no zero-moment force is longer than "
                f"{reach.upper_n:.6g} N < W + {eps:.2g} N), where the thrust could not be "
                "raised: a hover that only touches the bounds does not count"
            )
        return _Found(
            "infeasible",
            None,
            None,
            f"{text} (certified upper bound from {reach.evaluations} support SOCPs covering "
            f"every direction, largest force found {reach.lower_n:.4g} N, eq. 16)",
            "reach_upper",
            evidence,
        )
    if reach.lower_n >= weight + eps + pad:
        q = reach.point
        candidates = [_segment_point(p, q, weight), q]
        last = "unclear"
        for f in candidates:
            norm = float(np.linalg.norm(f))
            if norm == 0.0:
                continue
            d = f / norm
            _, x = hover_witness(veh, d, alloc=alloc, solver=solver)
            if x is None:
                continue
            last, numbers = _room(oracle, d, weight, eps, pad)
            if last == "ok":
                return _Found("feasible", x, d, evidence=evidence | numbers)
        return _Found(
            "undetermined",
            None,
            None,
            f"the zero-moment force set holds forces of {reach.lower_n:.4g} N and "
            f"{nearest:.4g} N around the weight {weight:.4g} N, but no hover direction found "
            f"between them passed its witness and room checks ({last}): whether a hover "
            "exists is not decided",
            evidence=evidence,
        )
    return _Found(
        "undetermined",
        None,
        None,
        f"the weight {weight:.4g} N lies between the largest zero-moment force found, "
        f"{reach.lower_n:.6g} N, and its certified upper bound {reach.upper_n:.6g} N after "
        f"{reach.evaluations} support SOCPs (a hover needs a force of at least W + "
        f"{eps + pad:.2g} N, the strict tolerance and the solver's): "
        "whether a hover exists is not decided",
        evidence=evidence,
    )


def _replace(result: TiltableHoverResult, **changes) -> TiltableHoverResult:
    from dataclasses import replace

    return replace(result, **changes)
