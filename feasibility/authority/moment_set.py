"""Moment authority at hover: the moment set while the weight is held (Hamandi et al. eq. 13).

At a hover whose thrust points along the body direction ``d`` the vehicle must keep producing
its weight along ``d``, ``d . F1 u = m g``; the moments it can add meanwhile form

    M(d) = {F2 u : d . F1 u = m g, u in U}

(for tiltable units ``{A'_m x : d . A'_f x = m g, x_i in C_i}``).  Hamandi's eq. 13 asks
``||A'_f V'|| >= m g``, which is not convex; holding the weight along the hover direction (the
sideways force is left free, the attitude loop absorbs it) is its convex inner version, and the
set a hover controller actually has.  Holding the whole force vector instead would leave a
five-rotor vehicle a flat moment set.  The moment margin is the radius of
the largest origin-centred ball in ``M(d)`` [N m] (Property 1: static hover needs ``0`` interior);
per body axis the authority is the support ``h_M(+e_k)``, ``h_M(-e_k)``, and an axis whose smaller
value is 0 is flagged.  For fixed rotors ``M(d)`` is a polytope enumerated exactly
(:func:`~.force_sets.zero_moment.projected_polytope`); for tiltable units the margin is
bounded from its support SOCPs.

The hover direction is the caller's (the static-hover module passes its max-margin hover input
``u`` or its direction); without one, :func:`default_hover_direction` is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hoverkit.alloc.errors import OptionError, SolverError
from hoverkit.alloc.numerics import null_space, numeric_rank, rank_decision
from hoverkit.alloc.results import Result
from hoverkit.alloc.tilting import vector_allocation
from hoverkit.alloc.tolerances import (
    MOMENT_AUTHORITY_ATOL,
    MOMENT_RADIUS_RTOL,
    ROUND_OFF_RTOL,
    SOLVED_RTOL,
)
from hoverkit.alloc.vehicle import Vehicle
from hoverkit.feasibility.force_sets.polytope import inscribed_radius, projected_polytope
from hoverkit.feasibility.force_sets.support import radius_from_support
from hoverkit.feasibility.force_sets.zero_moment import bounded_vehicle

AXES = ("x", "y", "z")


def default_hover_direction(vehicle: Vehicle, *, iterations: int = 3) -> np.ndarray:
    """A hover direction for a fixed-rotor vehicle when the caller gives none.

    Start from ``F1 u`` for the mid-range input projected onto ``ker F2``; then, ``iterations``
    times, solve the LP ``max s`` s.t. ``F2 u = 0``, ``lo + s w <= u <= hi - s w`` (``w`` the
    range width), ``d . F1 u >= m g`` and take ``d`` along its ``F1 u`` (the most centred hover
    input, Michieletto et al. Sec. III).  Body z for tiltable units or when nothing works (an
    LP the solver layer certifies infeasible stops the refinement).

    Raises
    ------
    SolverError
        An LP was not answered (never read as "no better direction").
    """
    up = np.array([0.0, 0.0, 1.0])
    if vehicle.tiltable:
        return up
    from hoverkit.alloc.qp_backends import LPProblem, solve_lp

    F1, F2 = vehicle.force_matrix, vehicle.moment_matrix
    basis = null_space(F2)
    d = up
    if basis.size:
        mid = 0.5 * (vehicle.lower + vehicle.upper)
        f = F1 @ (basis @ (basis.T @ mid))
        if np.linalg.norm(f) > SOLVED_RTOL * max(1.0, float(np.abs(vehicle.upper).max())):
            d = f / np.linalg.norm(f)
    n = vehicle.n
    w = vehicle.upper - vehicle.lower
    free = np.full(n + 1, np.inf)
    free[-1] = 1.0  # s <= 1/2 whenever some range is nonzero; bounded either way
    for _ in range(iterations):
        c = np.zeros(n + 1)
        c[-1] = -1.0
        A_ub = np.vstack(
            [
                np.hstack([-np.eye(n), w[:, None]]),
                np.hstack([np.eye(n), w[:, None]]),
                np.append(-(F1.T @ d), 0.0)[None, :],
            ]
        )
        b_ub = np.concatenate([-vehicle.lower, vehicle.upper, [-vehicle.weight]])
        A_eq = np.hstack([F2, np.zeros((3, 1))])
        lower = np.full(n + 1, -np.inf)
        lp = LPProblem(c=c, lower=lower, upper=free, E=A_eq, e=np.zeros(3), A_ub=A_ub, b_ub=b_ub)
        sol = solve_lp(lp)
        if sol.status == "infeasible":  # certified: no input within U holds the weight along d
            break
        if not sol.optimal:
            raise sol.error("the most centred hover input (LP)")
        f = F1 @ sol.x[:n]
        if np.linalg.norm(f) < ROUND_OFF_RTOL:
            break
        d = f / np.linalg.norm(f)
    return d


@dataclass(frozen=True, kw_only=True)
class MomentMargin(Result):
    """Moment authority at hover (Hamandi eq. 13 with the force held at the weight).

    Attributes
    ----------
    status : str
        ``"ok"``, or ``"infeasible"`` when the weight cannot be produced along ``direction``
        with these bounds.
    moment_margin_nm : float
        Radius of the largest origin-centred ball of moments in ``M(d)`` [N m].
    direction : (3,) array
        The body-frame hover direction ``d``.
    limiting_direction : (3,) array or None
        The moment direction that limits the margin (unit).
    axis_authority_nm : dict
        ``{"x": (h(-e_x), h(+e_x)), ...}``: the largest moment about each body axis, both signs
        [N m] (negative: that sign cannot be reached at all).
    zero_axes : tuple of str
        Axes whose authority in one sign is zero (the vehicle hovers with no moment margin
        there).
    dimension : int
        Affine dimension of ``M(d)`` (fixed rotors; 3 for a solid set, -1 when empty).
    exact : bool
        False when a tiltable unit's set is a convex hull.
    gap_nm : float
        Certified gap of the margin (0 for the exact polytope).
    """

    status: str
    moment_margin_nm: float
    direction: np.ndarray
    limiting_direction: np.ndarray | None
    axis_authority_nm: dict[str, tuple[float, float]]
    zero_axes: tuple[str, ...]
    dimension: int
    exact: bool
    gap_nm: float
    weight_n: float

    STATUSES: ClassVar[tuple[str, ...]] = ("ok", "infeasible")
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "status",
        "moment_margin_nm",
        "direction",
        "zero_axes",
        "limiting_direction",
        "axis_authority_nm",
        "dimension",
        "exact",
        "gap_nm",
    )

    @property
    def flagged(self) -> bool:
        """Whether some axis has zero moment authority at hover."""
        return bool(self.zero_axes) or self.moment_margin_nm <= 0


def _direction_from(vehicle: Vehicle, direction, hover_u) -> np.ndarray:
    if direction is not None and hover_u is not None:
        raise OptionError("give either direction or hover_u, not both")
    if hover_u is not None:
        if vehicle.tiltable:
            raise OptionError(
                "hover_u is a thrust per rotor of a fixed-rotor vehicle; for "
                "tiltable units give direction"
            )
        if isinstance(hover_u, dict):
            hover_u = [hover_u[i] for i in vehicle.ids]
        u = np.asarray(hover_u, dtype=float)
        if u.shape != (vehicle.n,):
            raise OptionError(
                f"hover_u has {u.size} values; give one thrust per rotor ({vehicle.n})"
            )
        f = vehicle.force_matrix @ u
        if np.linalg.norm(f) < ROUND_OFF_RTOL:
            raise OptionError("hover_u produces no force; give a hover input")
        return f / np.linalg.norm(f)
    if direction is None:
        return default_hover_direction(vehicle)
    d = np.asarray(direction, dtype=float).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < ROUND_OFF_RTOL:
        raise OptionError(f"direction {direction!r} must be a finite nonzero 3-vector")
    return d / np.linalg.norm(d)


def moment_margin(
    vehicle: Vehicle,
    direction=None,
    *,
    hover_u=None,
    bounds: str = "thrust",
    tol: float = MOMENT_AUTHORITY_ATOL,
) -> MomentMargin:
    """Moment authority at hover along body ``direction`` (or that of ``hover_u`` [N]).

    Parameters
    ----------
    direction : (3,), optional
        Body-frame direction of the hover thrust (world up at hover).
    hover_u : (n,) or {id: N}, optional
        A hover input (e.g. the max-margin hover); its force direction is used.
    bounds : {"thrust", "hover"}
        ``U_i`` or the conservative ``H_i``.
    tol : float
        Authority below ``tol`` [N m] counts as zero.
    """
    d = _direction_from(vehicle, direction, hover_u)
    veh = bounded_vehicle(vehicle, bounds)
    weight = vehicle.weight
    if veh.tiltable:
        return _tiltable_margin(veh, d, weight, tol)
    poly, _ = projected_polytope(
        veh.moment_matrix, (d @ veh.force_matrix)[None, :], np.array([weight]), veh.lower, veh.upper
    )
    if poly.dimension < 0:
        return _no_hover_margin(d, weight, exact=True)
    radius, j = inscribed_radius(poly)
    axis = {
        name: (poly.support(-e), poly.support(e)) for name, e in zip(AXES, np.eye(3), strict=True)
    }
    zero = tuple(k for k, (neg, pos) in axis.items() if min(neg, pos) <= tol)
    limiting = None if j is None else poly.normals[j].copy()
    return MomentMargin(
        status="ok",
        moment_margin_nm=radius,
        direction=d,
        limiting_direction=limiting,
        axis_authority_nm=axis,
        zero_axes=zero,
        dimension=poly.dimension,
        exact=True,
        gap_nm=0.0,
        weight_n=weight,
    )


def _no_hover_margin(d: np.ndarray, weight: float, *, exact: bool) -> MomentMargin:
    """The weight cannot be produced along ``d``: no moment set at hover."""
    return MomentMargin(
        status="infeasible",
        moment_margin_nm=0.0,
        direction=d,
        limiting_direction=None,
        axis_authority_nm={},
        zero_axes=AXES,
        dimension=-1,
        exact=exact,
        gap_nm=0.0,
        weight_n=weight,
    )


def _tiltable_margin(veh: Vehicle, d: np.ndarray, weight: float, tol: float) -> MomentMargin:
    from hoverkit.feasibility.tiltable.force_set import SupportOracle

    alloc = vector_allocation(veh)
    oracle = SupportOracle(
        alloc, alloc.moment_rows, (d @ alloc.force_rows)[None, :], np.array([weight])
    )
    try:
        axis = {
            name: (oracle(-e)[0], oracle(e)[0]) for name, e in zip(AXES, np.eye(3), strict=True)
        }
    except SolverError:
        if oracle.feasible:
            raise
        return _no_hover_margin(d, weight, exact=alloc.exact)
    arm = max(float(np.linalg.norm(u.moment_arm, 2)) for u in alloc.units)
    radius_bound = arm * sum(max(abs(u.thrust[0]), abs(u.thrust[1])) for u in alloc.units)
    bound = radius_from_support(
        oracle,
        radius_bound=radius_bound,
        tol=max(tol, MOMENT_RADIUS_RTOL * radius_bound),
        max_evaluations=1500,
    )
    basis = null_space((d @ alloc.force_rows)[None, :])
    reference = float(np.linalg.norm(alloc.moment_rows, 2))  # s_max of A'_m, not the product's
    dim = numeric_rank(alloc.moment_rows @ basis, reference=reference) if basis.size else 0
    zero = tuple(k for k, (neg, pos) in axis.items() if min(neg, pos) <= max(tol, bound.gap))
    margin = bound.value if dim == 3 and not math.isclose(bound.value, 0.0, abs_tol=tol) else 0.0
    return MomentMargin(
        status="ok",
        moment_margin_nm=margin,
        direction=d,
        limiting_direction=bound.direction,
        axis_authority_nm=axis,
        zero_axes=zero,
        dimension=dim,
        exact=alloc.exact,
        gap_nm=bound.gap if dim == 3 else 0.0,
        weight_n=weight,
    )


def opposite_rotor(vehicle: Vehicle, rotor_id: int) -> int:
    """The id of the rotor whose arm points most nearly opposite to ``rotor_id``'s."""
    p = np.array(vehicle.rotor(rotor_id).position)
    best, best_cos = None, math.inf
    for r in vehicle.rotors:
        if r.id == rotor_id:
            continue
        q = np.array(r.position)
        c = float(p @ q) / max(ROUND_OFF_RTOL, float(np.linalg.norm(p) * np.linalg.norm(q)))
        if c < best_cos:
            best, best_cos = r.id, c
    if best is None:
        raise OptionError(f"{vehicle.name} has no rotor besides {rotor_id}")
    return best


def moment_condition_sweep(vehicle: Vehicle, failed_id: int, alphas, betas) -> np.ndarray:
    """Condition number of ``F2`` with rotor ``failed_id`` failed and its opposite off, for
    alternating tilts ``alpha_i = (-1)^(i-1) alpha`` (column order) and ``beta_i = beta``
    (Michieletto et al. Sec. V-B, Fig. 4: the matrix ``^k A_2^l``).

    Returns an array (len(alphas), len(betas)); ``inf`` where the rank drops below 3 (by the
    rule of :mod:`hoverkit.alloc.numerics`: a condition number above ``1 / RANK_RTOL``).
    """
    from hoverkit.alloc.vehicle import tilted_axis

    off = {failed_id, opposite_rotor(vehicle, failed_id)}
    keep = [r for r in vehicle.rotors if r.id not in off]
    order = {r.id: k for k, r in enumerate(vehicle.rotors)}
    out = np.full((len(alphas), len(betas)), math.inf)
    for i, a in enumerate(alphas):
        for j, b in enumerate(betas):
            cols = []
            for r in keep:
                z = tilted_axis(r.azimuth, a * (-1) ** order[r.id], b)
                cols.append(np.cross(np.array(r.position), z) + r.spin * r.drag_to_thrust * z)
            decision = rank_decision(np.array(cols).T)
            if decision.rank == 3:
                s = decision.singular_values
                out[i, j] = s[0] / s[-1]
    return out
