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
per body axis and sign the authority is the pure moment about that axis alone, the other two
held at zero: ``max {t >= 0 : t (+-e_k) in M(d)}`` (not the support ``h_M(+-e_k)``, which lets the
other two axes take whatever they must: a five-rotor hexarotor reaches 3.46 N m of roll that way
but only 0.052 N m of pure roll), and an axis whose smaller value is 0 is flagged.  For fixed
rotors ``M(d)`` is a polytope enumerated exactly
(:func:`~.force_sets.zero_moment.projected_polytope`); for tiltable units the margin is
bounded from its support SOCPs and each axis's reach is two SOCPs along that axis.

The hover direction is the caller's (the static-hover module passes its max-margin hover input
``u`` or its direction); without one, :func:`default_hover_direction` is used.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from hoverkit.errors import OptionError, SolverError
from hoverkit.feasibility.force_sets.polytope import inscribed_radius, projected_polytope
from hoverkit.feasibility.force_sets.support import radius_from_support
from hoverkit.feasibility.force_sets.zero_moment import bounded_vehicle
from hoverkit.feasibility.vocabulary import DEFAULT_MARGINAL_BELOW_PCT
from hoverkit.model.tilting import vector_allocation
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import equal_to_round_off, null_space, numeric_rank, rank_decision
from hoverkit.numerics.solvers.faults import active_fault
from hoverkit.numerics.tolerances import (
    MOMENT_AUTHORITY_ATOL,
    MOMENT_RADIUS_RTOL,
    ROUND_OFF_RTOL,
    SOLVED_RTOL,
    STRICT_RTOL,
    WORST_TIE_RTOL,
)
from hoverkit.results import Result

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
    from hoverkit.numerics.solvers.problems import LPProblem
    from hoverkit.numerics.solvers.solve import solve_lp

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
    found = _fixed_moment_set(veh, d, veh.lower, veh.upper)
    if found is None:
        return _no_hover_margin(d, weight, exact=True)
    poly, radius, limiting, axis = found
    zero = tuple(k for k, (neg, pos) in axis.items() if min(neg, pos) <= tol)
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


#: the last few moment sets taken in each thread, by their exact data (:func:`_fixed_moment_set`)
_RECENT = threading.local()  # .sets: OrderedDict, one per thread (no state shared across them)
_RECENT_KEPT = 4


def _recent_sets() -> OrderedDict[tuple, tuple]:
    sets = getattr(_RECENT, "sets", None)
    if sets is None:
        sets = _RECENT.sets = OrderedDict()
    return sets


def _fixed_moment_set(veh: Vehicle, d: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """``M(d) = {F2 u : d . F1 u = m g, lower <= u <= upper}`` of fixed rotors, exactly:
    ``(polytope, inscribed radius [N m], limiting unit normal or None, {axis: (reach along -e,
    reach along +e)})`` (:meth:`~hoverkit.feasibility.force_sets.polytope.Polytope.ray_extent`),
    or ``None`` when the set is empty.

    The last few answers are kept, per thread, by their exact data (``F2``, ``d . F1``,
    ``m g`` and the bounds, bit for bit): an audit's witness and the grading of its orbit's
    images (:func:`held_moment_set`) ask for the same set in turn, and get the same polytope.
    Under an injected solver fault nothing is kept or reused."""
    row = d @ veh.force_matrix
    if active_fault() is not None:
        return _moment_set_of(veh, row, lower, upper)
    key = tuple(
        np.ascontiguousarray(a, dtype=float).tobytes()
        for a in (veh.moment_matrix, row, veh.weight, lower, upper)
    )
    kept = _recent_sets()
    if key in kept:
        kept.move_to_end(key)
        return kept[key]
    found = _moment_set_of(veh, row, lower, upper)
    kept[key] = found
    if len(kept) > _RECENT_KEPT:
        kept.popitem(last=False)
    return found


def forget_moment_sets() -> None:
    """Drop the moment sets :func:`_fixed_moment_set` keeps (a benchmark that times one vehicle
    twice starts each time from none, as a new design does); this thread's."""
    _recent_sets().clear()


def _moment_set_of(veh: Vehicle, row: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    poly, _ = projected_polytope(
        veh.moment_matrix, row[None, :], np.array([veh.weight]), lower, upper
    )
    if poly.dimension < 0:
        return None
    radius, j = inscribed_radius(poly)
    reach = poly.ray_extents(np.vstack([-np.eye(3), np.eye(3)]))  # -x, -y, -z, +x, +y, +z
    axis = {name: (float(reach[k]), float(reach[k + 3])) for k, name in enumerate(AXES)}
    limiting = None if j is None else poly.normals[j].copy()
    return poly, radius, limiting, axis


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


def _edge_margin(d: np.ndarray, weight: float, *, exact: bool) -> MomentMargin:
    """The weight is the most the units give along ``d`` within :data:`STRICT_RTOL` (the
    static hover's strict tolerance): ``W >= (1 - STRICT_RTOL) sum_i max_{x_i in C_i} d .
    A'_f,i x_i``.  Every unit whose force has a component along ``d`` is then held at (or
    within that tolerance of) its extreme, so the moment set at hover has no interior to speak
    of and the margin is 0 by rule.  (The support SOCPs over that set have no interior
    point either; on PX4's 14001 with a rotor failed at 13 N, exactly its two rotors' full
    thrust, Clarabel stopped at a gap of 1.4e-4 against 4.1e-6.)"""
    return MomentMargin(
        status="ok",
        moment_margin_nm=0.0,
        direction=d,
        limiting_direction=None,
        axis_authority_nm={name: (0.0, 0.0) for name in AXES},
        zero_axes=AXES,
        dimension=0,
        exact=exact,
        gap_nm=0.0,
        weight_n=weight,
    )


def _tiltable_axis_reach(alloc, d: np.ndarray, weight: float, e: np.ndarray, tol: float):
    """``(reach along -e, reach along +e)`` [N m] of the tiltable units' moment set at hover:
    the segment ``{t : t e in M(d)}`` from two SOCPs (``max``/``min e . A'_m x`` with the other
    two moment axes and ``d . A'_f x = m g`` held), its ends beyond 0 (0 when it misses 0)."""
    from hoverkit.feasibility.tiltable.force_set import SupportOracle

    across = null_space(e[None, :])  # the two moment axes held at zero
    E = np.vstack([across.T @ alloc.moment_rows, (d @ alloc.force_rows)[None, :]])
    G = np.zeros((3, alloc.m))
    G[0] = e @ alloc.moment_rows
    line = SupportOracle(alloc, G, E, np.array([0.0, 0.0, weight]))
    if not line.feasible:
        return 0.0, 0.0
    try:
        top = line(np.array([1.0, 0.0, 0.0]))[0]
        bottom = -line(np.array([-1.0, 0.0, 0.0]))[0]
    except SolverError:
        if line.feasible:
            raise
        return 0.0, 0.0  # the line along e misses the set
    if bottom > tol or top < -tol:
        return 0.0, 0.0
    return max(-bottom, 0.0), max(top, 0.0)


#: The band below the units' full force along ``d`` (relative) where a support SOCP that
#: fails is answered from two lighter weights by concavity (:func:`_concave_margin`).
EDGE_BAND_RTOL = 1e-3


def _tiltable_margin(veh: Vehicle, d: np.ndarray, weight: float, tol: float) -> MomentMargin:
    alloc = vector_allocation(veh)
    along = d @ alloc.force_rows
    most = sum(u.support(along[sl]) for u, sl in zip(alloc.units, alloc.slices, strict=True))
    if weight > most * (1.0 + SOLVED_RTOL):
        return _no_hover_margin(d, weight, exact=alloc.exact)
    if weight >= most * (1.0 - STRICT_RTOL):
        return _edge_margin(d, weight, exact=alloc.exact)
    try:
        return _socp_margin(alloc, d, weight, tol)
    except SolverError:
        if weight < most * (1.0 - EDGE_BAND_RTOL):
            raise
        return _concave_margin(alloc, d, weight, most, tol)


def _concave_margin(alloc, d: np.ndarray, weight: float, most: float, tol: float) -> MomentMargin:
    """The margin of a hover within :data:`EDGE_BAND_RTOL` of the units' full force ``F`` along
    ``d`` when its support SOCPs fail (the set there is a thin sliver): 0 by rule, with the
    certified upper bound from the margins at ``W1 = (1 - 10 b) F`` and ``W0 = (1 - 20 b) F``
    (``b`` the band), which the SOCPs resolve, as ``gap_nm``.

    The hover sets ``{(d . A'_f x, A'_m x) : x in C}`` form one convex set, so the radius
    ``r(W)`` of the largest ball of moments about 0 in the slice at ``W`` is concave where it
    exists (a convex combination of two such balls is one): beyond ``W1``, ``r(W) <= r(W1) +
    (W - W1) (r(W1) - r(W0)) / (W1 - W0)``.  No lower bound above 0 follows (the slice shrinks
    towards the moment of the full-thrust point, not towards 0), so the margin reported is its
    lower bound, 0, and the gap says how much more it can be."""
    w1, w0 = most * (1.0 - 10 * EDGE_BAND_RTOL), most * (1.0 - 20 * EDGE_BAND_RTOL)
    m1, m0 = _socp_margin(alloc, d, w1, tol), _socp_margin(alloc, d, w0, tol)
    slope = (m1.moment_margin_nm - m0.moment_margin_nm) / (w1 - w0)
    upper = max(m1.moment_margin_nm + m1.gap_nm + (weight - w1) * slope, 0.0)
    return MomentMargin(
        status="ok",
        moment_margin_nm=0.0,
        direction=d,
        limiting_direction=m1.limiting_direction,
        axis_authority_nm={name: (0.0, 0.0) for name in AXES},
        zero_axes=AXES,
        dimension=m1.dimension,
        exact=alloc.exact,
        gap_nm=upper,
        weight_n=weight,
    )


def _socp_margin(alloc, d: np.ndarray, weight: float, tol: float) -> MomentMargin:
    """The margin at ``weight`` from the support SOCPs of the moment set at hover."""
    from hoverkit.feasibility.tiltable.force_set import SupportOracle

    along = d @ alloc.force_rows
    oracle = SupportOracle(alloc, alloc.moment_rows, along[None, :], np.array([weight]))
    try:
        oracle(np.array([1.0, 0.0, 0.0]))  # raises for an empty set
    except SolverError:
        if oracle.feasible:
            raise
        return _no_hover_margin(d, weight, exact=alloc.exact)
    axis = {
        name: _tiltable_axis_reach(alloc, d, weight, e, tol)
        for name, e in zip(AXES, np.eye(3), strict=True)
    }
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


# --- control authority at the case's own hover --------------------------------------------------

#: The body axes by their flight names, with the sign of the moment about each.
SIGNED_AXES = ("roll+", "roll-", "pitch+", "pitch-", "yaw+", "yaw-")


@dataclass(frozen=True, kw_only=True)
class ControlAuthority(Result):
    """What the controller has left at one hover: the attainable moment set and the thrust range.

    At the hover witness (body direction ``d`` of its force, the rotors of ``constant_set`` held
    at their thrusts, the others anywhere in ``U``) the weight is held along ``d``,
    ``d . F1 u = m g`` (the sideways force is left free, as in :func:`moment_margin`), and the
    moments attainable meanwhile form ``M = {F2 u}`` (Hamandi et al. eq. 13, convex version).

    Attributes
    ----------
    status : str
        ``"ok"``, or ``"infeasible"`` when the weight cannot be held along ``direction``.
    direction : (3,) array
        The body-frame hover direction ``d`` (unit).
    constant_set : dict
        ``{id: N}``: the rotors held constant at this hover.
    moment_authority_nm : float
        Radius of the largest origin-centred ball in ``M`` [N m] (the moment margin at this
        hover): the moment available in every direction at once.
    axis_nm : dict
        ``{"roll+": ..., "roll-": ..., "yaw-": ...}`` [N m]: the largest pure moment about each
        body axis in each sign, the other two held at zero, ``max {t >= 0 : t (+-e_k) in M}``
        (0: that sign is not reachable on its own).
    limiting_direction : (3,) array or None
        The moment direction that limits the radius (unit).
    thrust_above_n, thrust_below_n : float or None
        Vertical force headroom at zero moment: ``max d . F1 u - m g`` and
        ``m g - min d . F1 u`` over ``F2 u = 0`` within the same bounds [N].
    weight_n : float
        ``m g`` [N].
    exact : bool
        False when a tiltable unit's set is a convex hull.
    gap_nm : float
        Certified gap of the radius (0 for fixed rotors: the exact polytope).
    intact_moment_authority_nm : float or None
        The intact vehicle's radius at its own hover (the reference of the percentages).
    intact_axis_nm : dict or None
        The intact vehicle's :attr:`axis_nm`.
    marginal_below_pct : float
        The threshold of :attr:`marginal` [% of the intact vehicle's radius].
    axis_rad_s2 : dict or None
        ``{"roll+": ..., ...}`` [rad/s²]: the largest pure angular acceleration about each body
        axis in each sign, the other two at zero.  At hover ``ω = 0`` and ``I α = M``, so the
        acceleration ``α e_k`` needs the moment ``α I e_k``: ``max {t >= 0 : ±t I e_k ∈ M}``
        (the reach of ``M`` along ``I e_k``, through the whole inertia matrix; for a diagonal
        inertia :attr:`axis_nm` divided by ``I_kk``).  ``None`` for an unknown inertia.
    required_axis_rad_s2 : dict or None
        ``{"roll+": ..., ...}`` [rad/s²]: the accelerations required of the signed axes that
        have a requirement (:mod:`hoverkit.feasibility.authority.grading`), which decide
        :attr:`weakest_axis`.
    """

    status: str
    direction: np.ndarray
    constant_set: dict[int, float]
    moment_authority_nm: float
    axis_nm: dict[str, float]
    limiting_direction: np.ndarray | None
    thrust_above_n: float | None
    thrust_below_n: float | None
    weight_n: float
    exact: bool = True
    gap_nm: float = 0.0
    intact_moment_authority_nm: float | None = None
    intact_axis_nm: dict[str, float] | None = None
    marginal_below_pct: float = DEFAULT_MARGINAL_BELOW_PCT
    axis_rad_s2: dict[str, float] | None = None
    required_axis_rad_s2: dict[str, float] | None = None

    STATUSES: ClassVar[tuple[str, ...]] = ("ok", "infeasible")
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "status",
        "moment_authority_nm",
        "moment_authority_pct",
        "axis_nm",
        "axis_rad_s2",
        "axis_pct",
        "weakest_axis",
        "weakest_axis_rad_s2",
        "marginal",
        "marginal_below_pct",
        "thrust_above_n",
        "thrust_below_n",
        "direction",
        "constant_set",
        "limiting_direction",
        "intact_moment_authority_nm",
        "exact",
        "gap_nm",
    )

    @property
    def moment_authority_pct(self) -> float | None:
        """:attr:`moment_authority_nm` as % of the intact vehicle's (``None`` without one)."""
        return _percent(self.moment_authority_nm, self.intact_moment_authority_nm)

    @property
    def axis_pct(self) -> dict[str, float | None] | None:
        """:attr:`axis_nm` as % of the intact vehicle's, axis by axis (``None`` without one)."""
        if self.intact_axis_nm is None:
            return None
        return {k: _percent(v, self.intact_axis_nm.get(k)) for k, v in self.axis_nm.items()}

    @property
    def weakest_axis(self) -> str | None:
        """The signed axis a controller runs out of first: among the axes with a required
        acceleration (:attr:`required_axis_rad_s2`), the least relative margin
        ``(α - required) / required``; without one, the least angular acceleration [rad/s²]
        (the least moment [N m] when the inertia is unknown).  Not the share of the intact
        vehicle's: a yaw of 1.2 rad/s² is weaker than a roll of 1.7 rad/s² whatever the
        intact vehicle had.  Ties to round-off: the first axis in :data:`SIGNED_AXES`."""
        if not self.axis_nm:
            return None
        axes = list(SIGNED_AXES)
        accel = self.axis_rad_s2
        required = self.required_axis_rad_s2 or {}
        if accel is not None and required:
            margins = {k: (accel[k] - v) / v for k, v in required.items()}
            return _least([k for k in axes if k in margins], margins, WORST_TIE_RTOL)[0]
        return _least(axes, accel if accel is not None else self.axis_nm, WORST_TIE_RTOL)[0]

    @property
    def weakest_axis_rad_s2(self) -> float | None:
        """The angular acceleration of :attr:`weakest_axis` [rad/s²] (``None``: unknown)."""
        axis = self.weakest_axis
        if axis is None or self.axis_rad_s2 is None:
            return None
        return self.axis_rad_s2[axis]

    @property
    def marginal(self) -> bool:
        """Whether the radius is below :attr:`marginal_below_pct` % of the intact vehicle's
        (False when there is no intact reference)."""
        pct = self.moment_authority_pct
        return self.status == "ok" and pct is not None and pct < self.marginal_below_pct

    def relative_to(
        self, intact: ControlAuthority | None, marginal_below_pct: float
    ) -> ControlAuthority:
        """The same authority with ``intact``'s values as the reference of the percentages."""
        if intact is None or intact.status != "ok":
            return replace(self, marginal_below_pct=marginal_below_pct)
        return replace(
            self,
            intact_moment_authority_nm=intact.moment_authority_nm,
            intact_axis_nm=dict(intact.axis_nm),
            marginal_below_pct=marginal_below_pct,
        )


def _percent(value: float, reference: float | None) -> float | None:
    if reference is None or reference <= MOMENT_AUTHORITY_ATOL:
        return None
    return 100.0 * value / reference


def _least(keys: list[str], values: dict[str, float], rtol: float = SOLVED_RTOL) -> list[str]:
    """The ``keys`` (in their order) whose value equals the least to round-off (``rtol``)."""
    least = min(values[k] for k in keys)
    return [k for k in keys if equal_to_round_off(values[k], least, rtol)]


def _signed(axis: dict[str, tuple[float, float]]) -> dict[str, float]:
    """``{"x": (h(-e), h(+e)), ...}`` as ``{"roll+": h(+e_x), "roll-": h(-e_x), ...}``."""
    out = {}
    for name, key in zip(("roll", "pitch", "yaw"), AXES, strict=True):
        neg, pos = axis[key]
        out[f"{name}+"], out[f"{name}-"] = float(pos), float(neg)
    return out


def control_authority(
    vehicle: Vehicle,
    direction,
    *,
    constant_set: dict[int, float] | None = None,
    intact: ControlAuthority | None = None,
    marginal_below_pct: float = DEFAULT_MARGINAL_BELOW_PCT,
) -> ControlAuthority:
    """The control authority at a hover along body ``direction`` (its witness's force).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle of the case (failed rotors removed).
    direction : (3,)
        The body direction of the hover force (the static hover's ``hover_direction``).
    constant_set : {id: N}, optional
        Rotors held at these thrusts (the witness's constant set ``C``); the others are
        anywhere within their thrust bounds ``U``.  Fixed rotors only.
    intact : ControlAuthority, optional
        The intact vehicle's authority: the reference of the percentages and of ``marginal``.
    marginal_below_pct : float
        Threshold of ``marginal`` [%].

    Raises
    ------
    SolverError
        An LP, SOCP or the vertex walk gave no answer.
    """
    d = _direction_from(vehicle, direction, None)
    held = dict(constant_set or {})
    if vehicle.tiltable:
        if held:
            raise OptionError("tiltable units have no constant set at their hover; give none")
        result = _tiltable_authority(vehicle, d)
    else:
        result = _fixed_authority(vehicle, d, held)
    return result.relative_to(intact, marginal_below_pct)


def _fixed_authority(vehicle: Vehicle, d: np.ndarray, held: dict[int, float]) -> ControlAuthority:
    """Fixed rotors: the moment polytope exactly, the thrust range by two LPs."""
    lower, upper = vehicle.lower.copy(), vehicle.upper.copy()
    index = {rid: k for k, rid in enumerate(vehicle.ids)}
    for rid, thrust in held.items():
        lower[index[rid]] = upper[index[rid]] = thrust
    found = _fixed_moment_set(vehicle, d, lower, upper)
    if found is None:
        return _no_authority(vehicle, d, held, exact=True)
    poly, radius, limiting, axis = found
    accel = axis_accelerations(vehicle, _signed(axis), poly.ray_extents)
    thrust_range = _fixed_thrust_range(vehicle, d, lower, upper)
    most, least = (None, None) if thrust_range is None else thrust_range
    return ControlAuthority(
        status="ok",
        direction=d,
        constant_set=held,
        moment_authority_nm=radius,
        axis_nm=_signed(axis),
        limiting_direction=limiting,
        thrust_above_n=None if most is None else most - vehicle.weight,
        thrust_below_n=None if least is None else vehicle.weight - least,
        weight_n=vehicle.weight,
        axis_rad_s2=accel,
    )


def axis_accelerations(
    vehicle: Vehicle, axis_nm: dict[str, float], reach: Callable[[np.ndarray], np.ndarray]
) -> dict[str, float] | None:
    """``{"roll+": α, ...}`` [rad/s²]: the pure angular accelerations of a moment set at hover,
    ``α_k± = max {t >= 0 : ±t I e_k ∈ M}`` (``I α = M`` at ``ω = 0``).  ``reach(directions)``
    gives the set's ray extents along unit directions (k, 3) [N m]; a diagonal inertia needs
    none (``I e_k`` is along ``e_k``: ``axis_nm / I_kk``).  ``None`` without an inertia."""
    inertia = np.asarray(vehicle.inertia_matrix, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        return None
    names = ("roll", "pitch", "yaw")
    if np.count_nonzero(inertia - np.diag(np.diag(inertia))) == 0:
        return {
            f"{name}{sign}": axis_nm[f"{name}{sign}"] / float(inertia[k, k])
            for k, name in enumerate(names)
            for sign in "+-"
        }
    columns = inertia.T  # row k: I e_k (the inertia is symmetric)
    scale = np.linalg.norm(columns, axis=1)
    units = columns / scale[:, None]
    extents = reach(np.vstack([units, -units]))  # +x, +y, +z, -x, -y, -z
    out = {}
    for k, name in enumerate(names):
        out[f"{name}+"] = float(extents[k]) / float(scale[k])
        out[f"{name}-"] = float(extents[k + 3]) / float(scale[k])
    return out


def _fixed_thrust_range(
    vehicle: Vehicle, d: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[float, float] | None:
    """The largest and least ``d . F1 u`` [N] over ``F2 u = 0``, ``lower <= u <= upper``
    (``None`` when no input within the bounds has zero moment).

    A linear function's extremes over the slice are at its vertices: the compiled walk's
    candidates for the image ``{(d . F1 u, 0, 0)}`` (a segment) include both ends
    (:func:`~hoverkit.feasibility.static.hover_polytope.polytope_vertex_candidates`), exactly
    and some 2-10x faster than two LPs on six to eight rotors; the LPs answer when the walk is
    over its budget."""
    from hoverkit.feasibility.static.hover_polytope import polytope_vertex_candidates
    from hoverkit.numerics.solvers.problems import LPProblem
    from hoverkit.numerics.solvers.solve import solve_lp

    along = d @ vehicle.force_matrix
    segment = np.vstack([along, np.zeros((2, vehicle.n))])
    candidates = polytope_vertex_candidates(segment, vehicle.moment_matrix, lower, upper)
    if candidates is not None:
        if len(candidates) == 0:
            return None
        values = candidates @ along
        return float(values.max()), float(values.min())
    values = []
    for sign in (-1.0, 1.0):  # min of -f is the most, of +f the least
        lp = LPProblem(
            c=sign * along, lower=lower, upper=upper, E=vehicle.moment_matrix, e=np.zeros(3)
        )
        sol = solve_lp(lp)
        if sol.status == "infeasible":
            return None
        if not sol.optimal:
            raise sol.error("the thrust range at zero moment (LP)")
        values.append(float(along @ sol.x[: vehicle.n]))
    return values[0], values[1]


def _tiltable_authority(vehicle: Vehicle, d: np.ndarray) -> ControlAuthority:
    """Tiltable units: the moment set's bounds from :func:`moment_margin`'s SOCPs, the thrust
    range from two more support SOCPs."""
    from hoverkit.feasibility.tiltable.force_set import SupportOracle

    margin = moment_margin(vehicle, d)
    if margin.status != "ok":
        return _no_authority(vehicle, d, {}, exact=margin.exact)
    alloc = vector_allocation(vehicle)

    def reach(directions: np.ndarray) -> np.ndarray:
        tol = MOMENT_AUTHORITY_ATOL
        ends = [_tiltable_axis_reach(alloc, d, vehicle.weight, e, tol) for e in directions[:3]]
        return np.array([pos for _, pos in ends] + [neg for neg, _ in ends])

    axis_nm = _signed(margin.axis_authority_nm)
    accel = axis_accelerations(vehicle, axis_nm, reach)
    along = np.zeros((3, alloc.m))
    along[0] = d @ alloc.force_rows
    oracle = SupportOracle(alloc, along, alloc.moment_rows, np.zeros(3))
    most = oracle(np.array([1.0, 0.0, 0.0]))[0]
    least = -oracle(np.array([-1.0, 0.0, 0.0]))[0]
    return ControlAuthority(
        status="ok",
        direction=d,
        constant_set={},
        moment_authority_nm=margin.moment_margin_nm,
        axis_nm=axis_nm,
        limiting_direction=margin.limiting_direction,
        thrust_above_n=most - vehicle.weight,
        thrust_below_n=vehicle.weight - least,
        weight_n=vehicle.weight,
        exact=margin.exact,
        gap_nm=margin.gap_nm,
        axis_rad_s2=accel,
    )


def _no_authority(
    vehicle: Vehicle, d: np.ndarray, held: dict[int, float], *, exact: bool
) -> ControlAuthority:
    """The weight cannot be held along ``d``: no moment at all."""
    return ControlAuthority(
        status="infeasible",
        direction=d,
        constant_set=held,
        moment_authority_nm=0.0,
        axis_nm={},
        limiting_direction=None,
        thrust_above_n=None,
        thrust_below_n=None,
        weight_n=vehicle.weight,
        exact=exact,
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
    rule of :mod:`hoverkit.numerics.linalg`: a condition number above ``1 / RANK_RTOL``).
    """
    from hoverkit.model.vehicle import tilted_axis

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


def held_moment_set(vehicle: Vehicle, direction, constant_set: dict[int, float]):
    """The attainable moment set ``M`` of :func:`control_authority` (fixed rotors): the
    polytope ``{F2 u : d . F1 u = m g}`` with the rotors of ``constant_set`` held at their
    thrusts [N] and the others within ``U`` (``None`` when it is empty)."""
    d = _direction_from(vehicle, direction, None)
    lower, upper = vehicle.lower.copy(), vehicle.upper.copy()
    for rid, thrust in constant_set.items():
        k = vehicle.index(rid)
        lower[k] = upper[k] = thrust
    found = _fixed_moment_set(vehicle, d, lower, upper)
    return None if found is None else found[0]


def mapped_authority(
    authority: ControlAuthority,
    moment_set,
    image: dict[int, int],
    axes: np.ndarray,
    vehicle: Vehicle,
) -> ControlAuthority:
    """The control authority that a rotor symmetry ``(pi, Q)`` (:mod:`hoverkit.model.symmetry`)
    carries ``authority`` onto, ``vehicle`` a vehicle of the orbit (the first set's or the
    image's: only its inertia is read, the one of the accelerations, which no failure changes):
    the hover direction ``Q d``, the held rotors ``pi(j)`` at the same
    thrusts, the moment set ``s Q M`` (``s = det Q``, a moment being a pseudo-vector), so the
    radius and the thrust headroom are ``authority``'s while the per-axis moments and
    accelerations are the reaches of ``M`` along ``s Q^T (±e_k)`` and ``s Q^T (±I e_k)``
    (``moment_set``: ``authority``'s ``M``, :func:`held_moment_set`)."""
    q = np.asarray(axes, dtype=float)
    s = float(np.sign(np.linalg.det(q)))

    def reach(directions: np.ndarray) -> np.ndarray:
        # t v in s Q M  <=>  t (s Q^T v) in M; rows: v^T -> s v^T Q
        return moment_set.ray_extents(s * (np.atleast_2d(directions) @ q))

    extents = reach(np.vstack([-np.eye(3), np.eye(3)]))  # -x, -y, -z, +x, +y, +z
    axis_nm = _signed(
        {name: (float(extents[k]), float(extents[k + 3])) for k, name in enumerate(AXES)}
    )
    limiting = authority.limiting_direction
    return replace(
        authority,
        direction=q @ np.asarray(authority.direction),
        constant_set={image[i]: t for i, t in authority.constant_set.items()},
        axis_nm=axis_nm,
        axis_rad_s2=axis_accelerations(vehicle, axis_nm, reach),
        limiting_direction=None if limiting is None else s * (q @ np.asarray(limiting)),
    )
