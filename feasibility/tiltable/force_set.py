"""Support function and certified ODL of the zero-moment force set through A' (Hamandi et al.).

For a vehicle with tiltable units the zero-moment force set (eq. 12)

    F = {A'_f x : A'_m x = 0, x_i in C_i}

is convex when every ``C_i`` is (thrust lower bound 0 and tilt ranges of at most 180 deg, or a
full circle / sphere); otherwise the sets used are convex hulls and so is the answer (``exact``
is then False).  Its support function ``h(d)`` [N] is one SOCP per direction
(:class:`SupportOracle`, on the conic form of :mod:`hoverkit.feasibility.tiltable.conic`).  The
ODL (Def. 6) is ``min_{|d|=1} h(d)`` [N], bounded from both sides by
:func:`~.force_sets.support.radius_from_support` (:func:`tiltable_force_set`), and 0
exactly when ``rank(A'_f B'_m) < 3`` (eq. 17, Prop. 1: :func:`force_span_rank`).

How far ``F`` reaches, ``R = max {|f| : f in F} = max_{|d|=1} h(d)`` [N], is bounded from both
sides by :func:`force_reach` (below: a force of ``F`` found; above: a covering bound of the
sampled directions, refined where it matters), and the force of ``F`` nearest the origin is one
SOCP (:func:`nearest_force`); the static hover through A' (eq. 16) decides with these.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hoverkit.alloc.errors import OptionError, SolverError
from hoverkit.alloc.numerics import fibonacci_sphere, null_space, numeric_rank
from hoverkit.alloc.tilting import VectorAllocation, vector_allocation
from hoverkit.alloc.vehicle import Vehicle
from hoverkit.feasibility.force_sets.support import (
    RadiusBound,
    radius_from_support,
)
from hoverkit.feasibility.force_sets.zero_moment import bounded_vehicle
from hoverkit.feasibility.tiltable.conic import build_conic, conic_backend, with_norm_epigraph


def force_span_rank(alloc: VectorAllocation) -> int:
    """``rank(A'_f B'_m)`` with ``B'_m`` a basis of ``ker A'_m`` (Hamandi eq. 17, Prop. 1): the
    dimension of the span of the zero-moment forces (< 3: the force set is flat, ODL 0).

    Both the null space and the rank follow the one rule of :mod:`hoverkit.alloc.numerics`; the
    product's singular values are measured against the largest of ``A'_f``.
    """
    basis = null_space(alloc.moment_rows)
    if not basis.size:
        return 0
    reference = float(np.linalg.norm(alloc.force_rows, 2))
    return numeric_rank(alloc.force_rows @ basis, reference=reference)


# --- the support function: one SOCP per direction ----------------------------------------------


class SupportOracle:
    """``h(d) = max {d . G x : E x = e, x_i in C_i}`` and its maximiser, one SOCP per call.

    ``oracle(d) -> (h, G x*)``; ``last_x`` holds the last maximiser.  ``G`` is 3 x m.
    """

    def __init__(
        self,
        alloc: VectorAllocation,
        G: np.ndarray,
        E: np.ndarray,
        e: np.ndarray,
        *,
        solver: str = "clarabel",
    ):
        self.alloc = alloc
        self.G = np.asarray(G, dtype=float)
        self.data = build_conic(alloc, E, e)
        self.feasible = self.data is not None
        self._backend = conic_backend(self.data, solver) if self.feasible else None
        self.last_x: np.ndarray | None = None
        self.calls = 0

    def __call__(self, d: np.ndarray) -> tuple[float, np.ndarray]:
        if not self.feasible:
            raise SolverError("the constraints E x = e are inconsistent")
        q = np.zeros(self.data.n_var)
        q[: self.data.n_x] = -(self.G.T @ np.asarray(d, dtype=float))
        status, z = self._backend.solve(q)
        self.calls += 1
        if z is None:
            self.feasible = False
            raise SolverError("the set is empty (no input satisfies the constraints)")
        x = z[: self.data.n_x]
        self.last_x = x
        y = self.G @ x
        return float(np.asarray(d, dtype=float) @ y), y


def force_oracle(
    vehicle: Vehicle, *, bounds: str = "thrust", solver: str = "clarabel"
) -> SupportOracle:
    """The support oracle of the zero-moment force set ``{A'_f x : A'_m x = 0}``."""
    alloc = vector_allocation(bounded_vehicle(vehicle, bounds))
    return SupportOracle(alloc, alloc.force_rows, alloc.moment_rows, np.zeros(3), solver=solver)


def support_value(
    vehicle: Vehicle, direction, *, bounds: str = "thrust", solver: str = "clarabel"
) -> float:
    """``h(d)`` of the zero-moment force set of any vehicle (fixed or tiltable) [N]."""
    return force_oracle(vehicle, bounds=bounds, solver=solver)(np.asarray(direction, float))[0]


# --- the force set and its ODL -----------------------------------------------------------------


@dataclass(frozen=True)
class TiltableForceSet:
    """The zero-moment force set of a vehicle through A', with certified ODL bounds.

    Attributes
    ----------
    status : str
        ``"ok"`` or ``"empty"`` (no input gives zero moment).
    odl_n : float
        The ODL [N] (the upper bound: attained within ``gap_n`` by direction ``direction``).
    lower_n, upper_n, gap_n : float
        Certified bounds ``lower <= ODL <= upper`` [N] and their difference.
    direction : (3,) array
        The worst direction found (unit, body frame).
    exact : bool
        False when a unit's set is not convex: the numbers are then for the convex hull.
    points : (p, 3) array
        Support points of ``F`` (an inner polytope; for plots) [N].
    radius_n : float
        ``max |f|`` over the support points (how far ``F`` reaches) [N].
    evaluations : int
        Support-function SOCPs solved.
    """

    status: str
    odl_n: float
    lower_n: float
    upper_n: float
    gap_n: float
    direction: np.ndarray
    exact: bool
    points: np.ndarray
    radius_n: float
    weight_n: float
    evaluations: int
    bound: RadiusBound | None = field(default=None, repr=False)

    @property
    def odl_over_weight(self) -> float:
        """``ODL / (m g)``."""
        return self.odl_n / self.weight_n

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "status": self.status,
            "odl_n": self.odl_n,
            "odl_lower_n": self.lower_n,
            "odl_upper_n": self.upper_n,
            "odl_gap_n": self.gap_n,
            "odl_over_weight": self.odl_over_weight,
            "weight_n": self.weight_n,
            "direction": self.direction.tolist(),
            "exact": self.exact,
            "max_force_n": self.radius_n,
            "evaluations": self.evaluations,
        }


def unit_thrust_sum(vehicle: Vehicle) -> float:
    """``sum_i max |u_i|``: a bound on ``|f|`` over the force set (for the Lipschitz bound)."""
    return float(sum(max(abs(r.thrust[0]), abs(r.thrust[1])) for r in vehicle.rotors))


def _empty_force_set(exact: bool, weight: float, calls: int) -> TiltableForceSet:
    """The result for a vehicle with no zero-moment force at all (status ``"empty"``)."""
    return TiltableForceSet(
        "empty",
        0.0,
        0.0,
        0.0,
        0.0,
        np.array([0.0, 0.0, 1.0]),
        exact,
        np.zeros((0, 3)),
        0.0,
        weight,
        calls,
    )


def tiltable_force_set(
    vehicle: Vehicle,
    *,
    tol: float | None = None,
    bounds: str = "thrust",
    solver: str = "clarabel",
    initial: int = 98,
    max_evaluations: int = 3000,
) -> TiltableForceSet:
    """The zero-moment force set through A' and its ODL with a certified gap.

    Parameters
    ----------
    tol : float, optional
        Target gap ``upper - lower`` [N]; default ``1e-4 u_max`` (largest unit thrust).
    bounds : {"thrust", "hover"}
        Input bounds used for the thrust of each unit.
    solver : {"clarabel", "cvxpy"}
        The SOCP backend.
    initial : int
        Fibonacci directions sampled before the local refinement.
    """
    veh = bounded_vehicle(vehicle, bounds)
    u_max = max(max(abs(r.thrust[0]), abs(r.thrust[1])) for r in veh.rotors)
    tol = 1e-4 * u_max if tol is None else float(tol)
    if tol <= 0:
        raise OptionError(f"tol {tol!r} N must be > 0")
    oracle = force_oracle(vehicle, bounds=bounds, solver=solver)
    exact = oracle.alloc.exact
    if not oracle.feasible:
        return _empty_force_set(exact, vehicle.weight, 0)
    flat = force_span_rank(oracle.alloc) < 3
    if flat:  # F lies in a plane or a line (rank A'_f B'_m < 3): the ODL is 0 exactly
        tol = math.inf
    try:
        bound = radius_from_support(
            oracle,
            radius_bound=unit_thrust_sum(veh),
            tol=tol,
            initial=initial,
            max_evaluations=max_evaluations,
        )
    except SolverError:
        if oracle.feasible:
            raise
        return _empty_force_set(exact, vehicle.weight, oracle.calls)
    radius = float(np.linalg.norm(bound.points, axis=1).max())
    if flat:
        return TiltableForceSet(
            "ok",
            0.0,
            0.0,
            0.0,
            0.0,
            bound.direction,
            exact,
            bound.points,
            radius,
            vehicle.weight,
            bound.evaluations,
            bound,
        )
    return TiltableForceSet(
        "ok",
        bound.value,
        bound.lower,
        bound.upper,
        bound.gap,
        bound.direction,
        exact,
        bound.points,
        radius,
        vehicle.weight,
        bound.evaluations,
        bound,
    )


# --- how far the force set reaches, and its force nearest the origin ---------------------------


@dataclass(frozen=True)
class ReachBound:
    """Certified bounds ``lower_n <= R <= upper_n`` [N] on ``R = max {|f| : f in F}``.

    ``point`` (3,) [N] is the farthest force of ``F`` found (``|point| = lower_n``, a support
    point); ``upper_n`` is the covering bound of :func:`force_reach` (at least its value for
    the convex hull of the unit sets, so it bounds the units' own set too).  ``covering_deg`` is
    the largest angular circumradius of the direction triangulation [deg]; ``evaluations`` the
    support SOCPs solved; ``converged`` whether a threshold was crossed before the budget ran
    out.
    """

    lower_n: float
    upper_n: float
    point: np.ndarray
    evaluations: int
    covering_deg: float
    converged: bool

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "reach_lower_n": self.lower_n,
            "reach_upper_n": self.upper_n,
            "reach_point_n": self.point.tolist(),
            "reach_evaluations": self.evaluations,
            "covering_deg": self.covering_deg,
        }


#: Ascent steps (``d <- y(d) / |y(d)|``) per round of :func:`force_reach`.
ASCENT_STEPS = 8


def _covering(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The triangles of unit directions (their convex hull's facets) as ``(simplices,
    offsets)``: facet ``T`` lies in the plane ``n_T . x = o_T``, so its three vertices are at
    angle ``acos(o_T)`` from ``n_T`` (the circumradius).  None when the hull is degenerate or
    does not contain the origin (the directions do not cover the sphere)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(dirs)
    except (QhullError, ValueError):
        return None
    offsets = -hull.equations[:, 3]
    if np.any(offsets <= 0.0):
        return None
    return hull.simplices, hull.equations


def force_reach(
    oracle,
    *,
    radius_bound: float,
    pad: float,
    stop_above: float = math.inf,
    stop_below: float = -math.inf,
    initial: int = 200,
    max_evaluations: int = 4000,
    batch: int = 64,
) -> ReachBound:
    """Bound ``R = max {|f| : f in F} = max_{|d|=1} h(d)`` [N] of a compact convex ``F`` from
    its support oracle ``oracle(d) = (h(d), y)``.

    Below: ``|y_k|`` of any support point.  Above (the covering bound): let ``f*`` be a force
    with ``|f*| = R`` and ``u* = f* / R``, and ``d_k`` the sampled direction nearest ``u*``, at
    angle ``phi``; then ``h(d_k) >= d_k . f* = R cos(phi)``.  ``u*`` lies in the Voronoi cell of
    ``d_k``, whose farthest points are circumcentres of the direction triangles ``T`` at
    ``d_k`` (angle ``acos(o_T)``, :func:`_covering`), so

        R <= max_T (max_{k in T} h(d_k) + pad) / o_T,

    and also ``R <= radius_bound + pad``.  ``pad`` [N] covers the solver's accepted tolerance on
    each ``h(d_k)``.  Directions: ``initial`` Fibonacci ones, then (in rounds of ``batch``) the
    circumcentres of the triangles whose bound is highest and at least ``stop_below``, and the
    direction ``y / |y|`` of the farthest point found (``h(y/|y|) >= |y|``: an ascent step).
    Stops when ``lower >= stop_above``, ``upper < stop_below``, no triangle is left to refine or
    ``max_evaluations`` support SOCPs were solved.

    Raises
    ------
    SolverError
        A support SOCP was not answered (from ``oracle``).
    """
    dirs: list[np.ndarray] = []
    values: list[float] = []
    points: list[np.ndarray] = []

    def evaluate(d: np.ndarray) -> None:
        h, y = oracle(d)
        dirs.append(np.asarray(d, dtype=float))
        values.append(float(h))
        points.append(np.asarray(y, dtype=float))

    for d in fibonacci_sphere(initial):
        evaluate(d)
    upper, covering, converged = math.inf, math.pi, False
    while True:
        # ascent: the direction of the farthest point found reaches at least as far
        for _ in range(ASCENT_STEPS):
            norms = np.linalg.norm(np.array(points), axis=1)
            best = int(np.argmax(norms))
            if norms[best] <= 0.0 or len(values) >= max_evaluations:
                break
            u = points[best] / norms[best]
            if float(np.min(np.linalg.norm(np.array(dirs) - u, axis=1))) <= 1e-9:
                break
            evaluate(u)
        lower = float(np.linalg.norm(np.array(points), axis=1).max())
        cover = _covering(np.array(dirs))
        if cover is None:  # keep the last bound (or the trivial one)
            upper = min(upper, radius_bound + pad)
            break
        simplices, equations = cover
        offsets = -equations[:, 3]
        h_pad = np.maximum(np.array(values) + pad, 0.0)
        bounds = h_pad[simplices].max(axis=1) / offsets
        upper = float(min(bounds.max(), radius_bound + pad))
        covering = float(np.arccos(min(1.0, offsets.min())))
        if lower >= stop_above or upper < stop_below:
            converged = True
            break
        if len(values) >= max_evaluations:
            break
        order = np.argsort(-bounds)
        added = 0
        for j in order[:batch]:
            if bounds[j] < stop_below or len(values) >= max_evaluations:
                break
            evaluate(equations[j, :3].copy())
            added += 1
        if not added:
            converged = True
            break
    norms = np.linalg.norm(np.array(points), axis=1)
    best = int(np.argmax(norms))
    return ReachBound(
        float(norms[best]),
        max(upper, float(norms[best])),
        points[best].copy(),
        len(values),
        math.degrees(covering),
        converged,
    )


def nearest_force(alloc: VectorAllocation, *, solver: str = "clarabel") -> np.ndarray | None:
    """The zero-moment force nearest the origin, ``argmin {|A'_f x| : A'_m x = 0, x_i in C_i}``
    [N] (one SOCP with ``t >= |A'_f x|``); None when the layer certifies the set empty.

    Raises
    ------
    SolverError
        The SOCP was not answered.
    """
    data = build_conic(alloc, alloc.moment_rows, np.zeros(3))
    if data is None:
        return None
    data = with_norm_epigraph(data, alloc.force_rows)
    q = np.zeros(data.n_var)
    q[-1] = 1.0
    status, z = conic_backend(data, solver).solve(q)
    if z is None:
        return None
    return alloc.force_rows @ z[: data.n_x]
