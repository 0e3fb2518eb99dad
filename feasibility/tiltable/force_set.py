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
from typing import ClassVar

import numpy as np

from hoverkit.arguments import positive_finite
from hoverkit.errors import SolverError
from hoverkit.feasibility.force_sets.support import (
    RadiusBound,
    radius_from_support,
)
from hoverkit.feasibility.force_sets.zero_moment import bounded_vehicle
from hoverkit.feasibility.tiltable.conic import unit_set_problem
from hoverkit.model.tilting import VectorAllocation, vector_allocation
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import fibonacci_sphere, null_space, numeric_rank
from hoverkit.numerics.solvers.warm import ConicSolver
from hoverkit.numerics.tolerances import CONIC_RETRY_TOLERANCE, CONIC_TOLERANCE, SOLVED_RTOL
from hoverkit.results import Result


def force_span_rank(alloc: VectorAllocation) -> int:
    """``rank(A'_f B'_m)`` with ``B'_m`` a basis of ``ker A'_m`` (Hamandi eq. 17, Prop. 1): the
    dimension of the span of the zero-moment forces (< 3: the force set is flat, ODL 0).

    Both the null space and the rank follow the one rule of :mod:`hoverkit.numerics.linalg`; the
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

    ``oracle(d) -> (h, G x*)``; ``last_x`` holds the last maximiser.  ``G`` is 3 x m.  A solve
    whose answer fails the solver layer's residual check at :data:`CONIC_TOLERANCE` is solved
    once more by a fresh instance at :data:`CONIC_RETRY_TOLERANCE` (a thin set -- a hover
    within 1e-4 of the units' full thrust -- stops Clarabel at a gap of 1.2e-5 against 3.2e-6,
    while the tighter solve passes at 4.5e-9); only that second answer's error is raised.
    A set that is one point (``E`` of full column rank, ``e = 0``) is answered without a
    solver (:func:`_single_point`).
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
        self.point = _single_point(alloc, np.asarray(E, dtype=float), np.asarray(e, float))
        problem = None if self.point is not None else unit_set_problem(alloc, E, e)
        self.feasible = problem is not None or self.point is not None
        if self.point is not None and not _holds_origin(alloc):
            self.feasible = False  # the one solution, x = 0, lies outside some unit's set
        self._solver = self._retry = None
        self._kind = solver
        if problem is not None:
            self._solver = ConicSolver(problem, solver=solver, tolerance=CONIC_TOLERANCE)
        self.last_x: np.ndarray | None = None
        self.calls = 0

    def __call__(self, d: np.ndarray) -> tuple[float, np.ndarray]:
        if not self.feasible:
            raise SolverError("the constraints E x = e are inconsistent")
        m = self.alloc.m
        if self.point is not None:  # the set is one point: h(d) = d . G x0, no SOCP
            self.calls += 1
            self.last_x = self.point
            y = self.G @ self.point
            return float(np.asarray(d, dtype=float) @ y), y
        q = np.zeros(self._solver.problem.n)
        q[:m] = -(self.G.T @ np.asarray(d, dtype=float))
        solution = self._solver.solve(q)
        if solution.status == "solver_error":  # once more, from scratch, tighter (docstring)
            if self._retry is None:
                problem = self._solver.problem
                self._retry = ConicSolver(
                    problem, solver=self._kind, tolerance=CONIC_RETRY_TOLERANCE
                )
            solution = self._retry.solve(q)
        z = solution.answer("a support SOCP of the tiltable units' force set")
        self.calls += 1
        if z is None:
            self.feasible = False
            raise SolverError("the set is empty (no input satisfies the constraints)")
        x = z[:m]
        self.last_x = x
        y = self.G @ x
        return float(np.asarray(d, dtype=float) @ y), y


def _single_point(alloc: VectorAllocation, E: np.ndarray, e: np.ndarray) -> np.ndarray | None:
    """``x = 0`` when ``E x = e`` has that one solution (``e = 0`` and ``rank E = m``, the
    rank by :mod:`hoverkit.numerics.linalg`' rule), else ``None``.

    Then the feasible set is a point or empty: it has no interior, where an interior-point
    SOCP solver stalls (on the generic tricopter with tilt, PX4 14001, with one rotor failed,
    Clarabel stopped at a gap of 1.4e-4 against 4.1e-6), so the oracle answers without one.
    A unit given by sampled points (``set_kind`` ``"points"``) keeps the SOCP.
    """
    if np.any(e != 0) or any(u.set_kind == "points" for u in alloc.units):
        return None
    if E.shape[1] != alloc.m or numeric_rank(E) < alloc.m:
        return None
    return np.zeros(alloc.m)


def _holds_origin(alloc: VectorAllocation) -> bool:
    """Whether ``x = 0`` lies in every unit's set: its linear inequalities ``G x_i <= h`` hold
    at 0 (``h >= 0``; a norm bound always does)."""
    return all(np.all(u.inequalities[1] >= 0) for u in alloc.units)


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


@dataclass(frozen=True, kw_only=True)
class TiltableForceSet(Result):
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
    weight_n : float
        ``m g`` [N].
    evaluations : int
        Support-function SOCPs solved.
    bound : RadiusBound or None
        The support search's bound (directions, values), when one ran.
    """

    STATUSES: ClassVar[tuple[str, ...]] = ("ok", "empty")
    #: The JSON summary (as for the fixed-rotor
    #: :class:`~hoverkit.feasibility.force_sets.zero_moment.ForceSet`).
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "status",
        "odl_n",
        "odl_lower_n",
        "odl_upper_n",
        "odl_gap_n",
        "odl_over_weight",
        "weight_n",
        "direction",
        "exact",
        "max_force_n",
        "evaluations",
    )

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

    @property
    def odl_lower_n(self) -> float:
        """The certified lower bound on the ODL [N] (JSON key of :attr:`lower_n`)."""
        return self.lower_n

    @property
    def odl_upper_n(self) -> float:
        """The certified upper bound on the ODL [N] (JSON key of :attr:`upper_n`)."""
        return self.upper_n

    @property
    def odl_gap_n(self) -> float:
        """``upper - lower`` [N] (JSON key of :attr:`gap_n`)."""
        return self.gap_n

    @property
    def max_force_n(self) -> float:
        """How far ``F`` reaches over the support points [N] (JSON key of :attr:`radius_n`;
        the name :class:`~hoverkit.feasibility.force_sets.zero_moment.ForceSet` uses)."""
        return self.radius_n


def unit_thrust_sum(vehicle: Vehicle) -> float:
    """``sum_i max |u_i|``: a bound on ``|f|`` over the force set (for the Lipschitz bound)."""
    return float(sum(max(abs(r.thrust[0]), abs(r.thrust[1])) for r in vehicle.rotors))


def _empty_force_set(exact: bool, weight: float, calls: int) -> TiltableForceSet:
    """The result for a vehicle with no zero-moment force at all (status ``"empty"``)."""
    return TiltableForceSet(
        status="empty",
        odl_n=0.0,
        lower_n=0.0,
        upper_n=0.0,
        gap_n=0.0,
        direction=np.array([0.0, 0.0, 1.0]),
        exact=exact,
        points=np.zeros((0, 3)),
        radius_n=0.0,
        weight_n=weight,
        evaluations=calls,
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
    tol = 1e-4 * u_max if tol is None else positive_finite("tol", tol, unit="N")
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
    odl = (0.0, 0.0, 0.0, 0.0) if flat else (bound.value, bound.lower, bound.upper, bound.gap)
    return TiltableForceSet(
        status="ok",
        odl_n=odl[0],
        lower_n=odl[1],
        upper_n=odl[2],
        gap_n=odl[3],
        direction=bound.direction,
        exact=exact,
        points=bound.points,
        radius_n=float(np.linalg.norm(bound.points, axis=1).max()),
        weight_n=vehicle.weight,
        evaluations=bound.evaluations,
        bound=bound,
    )


# --- how far the force set reaches, and its force nearest the origin ---------------------------


@dataclass(frozen=True, kw_only=True)
class ReachBound(Result):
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


#: Ascent steps (``d <- y(d) / |y(d)|``) per round of :func:`force_reach`.
ASCENT_STEPS = 8


def _covering(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The triangles of unit directions (their convex hull's facets) as ``(simplices,
    offsets)``: facet ``T`` lies in the plane ``n_T . x = o_T``, so its three vertices are at
    angle ``acos(o_T)`` from ``n_T`` (the circumradius).  None when the hull is degenerate or
    does not contain the origin (the directions do not cover the sphere)."""
    from hoverkit.numerics.hull import hull

    covering = hull(dirs)
    if not covering.solid or np.any(covering.offsets <= 0.0):
        return None
    return covering.simplices, covering.equations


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

    and also ``R <= radius_bound`` (given by the caller from the bounds alone, e.g.
    :func:`unit_thrust_sum` by the triangle inequality, so no solver tolerance is added to it:
    at a rated thrust-to-weight of exactly 1 it certifies that no force exceeds the weight,
    where the padded bound straddled it).  ``pad`` [N] covers the solver's accepted tolerance
    on each ``h(d_k)``.  Directions: ``initial`` Fibonacci ones, then (in rounds of ``batch``) the
    circumcentres of the triangles whose bound is highest and at least ``stop_below``, and the
    direction ``y / |y|`` of the farthest point found (``h(y/|y|) >= |y|``: an ascent step).
    Stops when ``lower >= stop_above``, ``upper < stop_below``, no triangle is left to refine or
    ``max_evaluations`` support SOCPs were solved.

    Raises
    ------
    SolverError
        A support SOCP was not answered (from ``oracle``).
    """
    samples = _Samples(oracle)
    for d in fibonacci_sphere(initial):
        samples.evaluate(d)
    upper, covering, converged = math.inf, math.pi, False
    while True:
        samples.ascend(max_evaluations)
        lower = samples.farthest()[0]
        cover = _covering(np.array(samples.dirs))
        if cover is None:  # keep the last bound (or the trivial one)
            upper = min(upper, radius_bound)
            break
        simplices, equations = cover
        offsets = -equations[:, 3]
        h_pad = np.maximum(np.array(samples.values) + pad, 0.0)
        bounds = h_pad[simplices].max(axis=1) / offsets
        upper = float(min(bounds.max(), radius_bound))
        covering = float(np.arccos(min(1.0, offsets.min())))
        if lower >= stop_above or upper < stop_below:
            converged = True
            break
        if samples.count >= max_evaluations:
            break
        added = 0
        for j in np.argsort(-bounds)[:batch]:
            if bounds[j] < stop_below or samples.count >= max_evaluations:
                break
            samples.evaluate(equations[j, :3].copy())
            added += 1
        if not added:
            converged = True
            break
    radius, point = samples.farthest()
    return ReachBound(
        lower_n=radius,
        upper_n=max(upper, radius),
        point=point.copy(),
        evaluations=samples.count,
        covering_deg=math.degrees(covering),
        converged=converged,
    )


class _Samples:
    """The support values ``h(d)`` [N] and points ``y(d)`` of the directions ``d`` evaluated
    so far by :func:`force_reach`."""

    def __init__(self, oracle):
        self.oracle = oracle
        self.dirs: list[np.ndarray] = []
        self.values: list[float] = []
        self.points: list[np.ndarray] = []

    @property
    def count(self) -> int:
        """Support SOCPs solved."""
        return len(self.values)

    def evaluate(self, d: np.ndarray) -> None:
        """Solve the support SOCP at ``d`` and keep its value and point."""
        h, y = self.oracle(d)
        self.dirs.append(np.asarray(d, dtype=float))
        self.values.append(float(h))
        self.points.append(np.asarray(y, dtype=float))

    def farthest(self) -> tuple[float, np.ndarray]:
        """``(|y|, y)`` of the support point farthest from the origin [N]."""
        norms = np.linalg.norm(np.array(self.points), axis=1)
        best = int(np.argmax(norms))
        return float(norms[best]), self.points[best]

    def ascend(self, max_evaluations: int) -> None:
        """Up to :data:`ASCENT_STEPS` steps ``d <- y / |y|`` from the farthest point ``y``
        (``h(y / |y|) >= |y|``: the direction of a far point reaches at least as far), until
        that direction was already sampled or the budget is spent."""
        for _ in range(ASCENT_STEPS):
            radius, point = self.farthest()
            if radius <= 0.0 or self.count >= max_evaluations:
                return
            u = point / radius
            if float(np.min(np.linalg.norm(np.array(self.dirs) - u, axis=1))) <= SOLVED_RTOL:
                return
            self.evaluate(u)


def nearest_force(alloc: VectorAllocation, *, solver: str = "clarabel") -> np.ndarray | None:
    """The zero-moment force nearest the origin, ``argmin {|A'_f x| : A'_m x = 0, x_i in C_i}``
    [N] (one SOCP with ``t >= |A'_f x|``); None when the layer certifies the set empty.

    Raises
    ------
    SolverError
        The SOCP was not answered.
    """
    problem = unit_set_problem(alloc, alloc.moment_rows, np.zeros(3), norm_of=alloc.force_rows)
    if problem is None:
        return None
    q = np.zeros(problem.n)
    q[-1] = 1.0  # min t, t >= |A'_f x|
    sol = ConicSolver(problem, solver=solver, tolerance=CONIC_TOLERANCE).solve(q)
    z = sol.answer("the zero-moment force nearest the origin (SOCP)")
    return None if z is None else alloc.force_rows @ z[: alloc.m]
