"""The zero-moment force set of fixed rotors, its inscribed sphere (ODL) and support function.

For fixed rotors the force set at hover (Hamandi et al. eq. 12, Michieletto et al. Sec. III)

    F = {F1 u : F2 u = 0, lo <= u <= hi}

is the image under ``F1`` of a slice of the input box, hence a polytope.  Its vertices are images
of basic solutions of the slice (``n - rank F2`` inputs at a bound, the rest solving ``F2 u = 0``),
enumerated exactly and handed to Qhull (:class:`scipy.spatial.ConvexHull`) for the facets.  The
omnidirectional lift (ODL, Hamandi Def. 6 after ref. [25]) is the radius of the largest
origin-centred ball inside ``F``: the smallest facet offset, 0 when the origin is not interior
(in particular when ``F`` has dimension < 3, e.g. when every thrust points up).

The support function ``h(d) = max {d . F1 u : F2 u = 0, u in U}`` is an LP (:func:`build_support_lp`
builds it, :func:`solve_support_lp` solves it with ``"highs"`` or ``"clarabel"``).  A generic
inner/outer scheme (:func:`radius_from_support`) bounds the inscribed radius of any compact convex
set from its support oracle; it cross-checks the polytope here and is the method for tiltable
units (:mod:`hoverkit.feasibility.tiltable`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from hoverkit.alloc import OptionError, SolverError, Vehicle
from hoverkit.alloc.qp_backends import LPProblem, solve_lp

BOUNDS = ("thrust", "hover")

MAX_CANDIDATES = 2_000_000  # basic solutions to enumerate before falling back to the LP scheme


def bounded_vehicle(vehicle: Vehicle, bounds: str) -> Vehicle:
    """``vehicle`` itself for ``bounds="thrust"`` (U), or with each rotor's thrust bounds replaced
    by its hover bounds H (Michieletto et al. Sec. III) for ``bounds="hover"``."""
    if bounds == "thrust":
        return vehicle
    if bounds != "hover":
        raise OptionError(f"bounds {bounds!r} is unknown; use one of {', '.join(BOUNDS)}")
    rotors = []
    for r in vehicle.rotors:
        if r.hover[1] <= 0:
            raise OptionError(
                f"rotor {r.id} has hover bounds {list(r.hover)} N with no positive "
                "thrust; use bounds='thrust'"
            )
        rotors.append(replace(r, thrust=r.hover))
    return replace(vehicle, rotors=tuple(rotors))


def fibonacci_sphere(count: int) -> np.ndarray:
    """``count`` nearly uniform unit vectors (golden-angle spiral), shape (count, 3)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


# --- polytopes in R^3 --------------------------------------------------------------------------


@dataclass(frozen=True)
class Polytope:
    """A convex polytope in R^3 given by its vertices and (for dimension 3) its facets.

    ``normals[j] . y <= offsets[j]`` for every point ``y``; ``facet_vertices[j]`` indexes the
    vertices on facet ``j``.  ``dimension`` is the affine dimension (-1 when empty).
    """

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    facet_vertices: tuple[tuple[int, ...], ...]
    dimension: int

    def support(self, d: np.ndarray) -> float:
        """``max_v d . v`` over the vertices."""
        return (
            float(np.max(self.vertices @ np.asarray(d, dtype=float)))
            if len(self.vertices)
            else -math.inf
        )

    def contains(self, y: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether ``y`` is in the polytope (dimension 3 only; tolerance in the set's units)."""
        if self.dimension < 3:
            return False
        return bool(np.all(self.normals @ np.asarray(y, dtype=float) <= self.offsets + tol))


def polytope_from_points(points: np.ndarray, *, scale: float | None = None) -> Polytope:
    """The convex hull of ``points`` (p, 3) through Qhull, coplanar triangles merged into facets.

    A point set of affine dimension < 3 gives a polytope without facets.
    """
    from scipy.spatial import ConvexHull, QhullError

    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) == 0:
        return Polytope(pts, np.zeros((0, 3)), np.zeros(0), (), -1)
    scale = scale or max(1.0, float(np.abs(pts).max()))
    pts = _dedupe(pts, 1e-10 * scale)
    dim = _affine_dimension(pts, 1e-9 * scale)
    if dim < 3:
        return Polytope(_flat_hull(pts, dim), np.zeros((0, 3)), np.zeros(0), (), dim)
    try:
        hull = ConvexHull(pts)
    except QhullError:  # numerically flat after all
        return Polytope(pts, np.zeros((0, 3)), np.zeros(0), (), 2)
    verts = pts[hull.vertices]
    eq = hull.equations
    normals, offsets = eq[:, :3], -eq[:, 3]
    key = np.round(np.column_stack([normals, offsets / scale]), 7)
    _, first = np.unique(key, axis=0, return_index=True)
    normals, offsets = normals[np.sort(first)], offsets[np.sort(first)]
    tol = 1e-8 * scale
    on = np.abs(verts @ normals.T - offsets) <= tol
    facets = tuple(tuple(int(i) for i in np.flatnonzero(on[:, j])) for j in range(len(offsets)))
    return Polytope(verts, normals, offsets, facets, 3)


def _flat_hull(pts: np.ndarray, dim: int) -> np.ndarray:
    """The extreme points of a point set of affine dimension 1 or 2 (segment ends, polygon)."""
    if dim <= 0:
        return pts[:1]
    centre = pts.mean(axis=0)
    _, _, Vt = np.linalg.svd(pts - centre)
    coords = (pts - centre) @ Vt[:dim].T
    if dim == 1:
        return pts[[int(np.argmin(coords[:, 0])), int(np.argmax(coords[:, 0]))]]
    from scipy.spatial import ConvexHull, QhullError

    try:
        return pts[ConvexHull(coords).vertices]
    except QhullError:
        return pts


def _dedupe(pts: np.ndarray, tol: float) -> np.ndarray:
    if len(pts) <= 1:
        return pts
    key = np.round(pts / tol).astype(np.int64) if tol > 0 else pts
    _, idx = np.unique(key, axis=0, return_index=True)
    return pts[np.sort(idx)]


def _affine_dimension(pts: np.ndarray, tol: float) -> int:
    if len(pts) == 0:
        return -1
    centred = pts - pts.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False) if len(pts) > 1 else np.zeros(0)
    return int(np.sum(s > tol))


def inscribed_radius(poly: Polytope) -> tuple[float, int | None]:
    """``(r, j)``: radius of the largest origin-centred ball in ``poly`` and its limiting facet.

    ``r = max(0, min_j offsets[j])``; ``(0, None)`` when the polytope has no facets (dimension
    < 3 or empty).
    """
    if poly.dimension < 3 or len(poly.offsets) == 0:
        return 0.0, None
    j = int(np.argmin(poly.offsets))
    return max(0.0, float(poly.offsets[j])), j


# --- exact vertex enumeration of {G u : E u = b, lo <= u <= hi} -------------------------------


def _row_reduce(E: np.ndarray, b: np.ndarray, tol: float = 1e-10):
    """Full-row-rank ``(E', b')`` with the solutions of ``E u = b``; None when inconsistent."""
    E = np.atleast_2d(np.asarray(E, dtype=float))
    b = np.asarray(b, dtype=float).reshape(-1)
    if E.size == 0:
        return np.zeros((0, E.shape[1])), np.zeros(0)
    U, s, Vt = np.linalg.svd(E)
    r = int(np.sum(s > tol * max(1.0, s[0] if len(s) else 0.0)))
    if np.linalg.norm(U[:, r:].T @ b) > 1e-9 * max(1.0, np.linalg.norm(b)):
        return None
    return s[:r, None] * Vt[:r], U[:, :r].T @ b


def slice_vertices(
    E: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray, *, tol: float = 1e-9
) -> np.ndarray:
    """The vertices of ``{u : E u = b, lower <= u <= upper}`` (rows), by basic solutions.

    Every vertex has ``n - r`` inputs at a bound (``r = rank E``) and the ``r`` others solving
    the equations with a nonsingular ``r x r`` block.  Raises :class:`OptionError` when there
    are more than ``MAX_CANDIDATES`` candidates.
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    n = len(lower)
    reduced = _row_reduce(E, b)
    if reduced is None:
        return np.zeros((0, n))
    Er, br = reduced
    r = Er.shape[0]
    count = math.comb(n, r) * 2 ** (n - r)
    if count > MAX_CANDIDATES:
        raise OptionError(
            f"{count} basic solutions to enumerate ({n} inputs); too many for the "
            "exact polytope: use radius_from_support with the LP oracle"
        )
    patterns = np.array(list(itertools.product((0, 1), repeat=n - r)), dtype=bool).reshape(
        2 ** (n - r), n - r
    )
    width = np.maximum(upper - lower, 1.0)
    basic = list(itertools.combinations(range(n), r))
    combos = np.array(basic, dtype=int).reshape(len(basic), r)
    others = np.array([[k for k in range(n) if k not in c] for c in basic], dtype=int).reshape(
        len(basic), n - r
    )
    if r:
        EB = np.transpose(Er[:, combos], (1, 0, 2))  # (C, r, r)
        scale = np.maximum(1.0, np.abs(EB).max(axis=(1, 2))) ** r
        good = np.abs(np.linalg.det(EB)) >= 1e-12 * scale
        combos, others, EB = combos[good], others[good], EB[good]
    out = []
    chunk = max(1, 200_000 // len(patterns))
    for c0 in range(0, len(combos), chunk):
        B, N = combos[c0 : c0 + chunk], others[c0 : c0 + chunk]
        uN = np.where(patterns[None, :, :], upper[N][:, None, :], lower[N][:, None, :])
        if r:
            EN = np.transpose(Er[:, N], (1, 0, 2))  # (c, r, n - r)
            rhs = br[None, None, :] - np.einsum("cpk,crk->cpr", uN, EN)
            uB = np.einsum("crs,cps->cpr", np.linalg.inv(EB[c0 : c0 + chunk]), rhs)
        else:
            uB = np.zeros(uN.shape[:2] + (0,))
        lo_B, hi_B, w_B = lower[B][:, None, :], upper[B][:, None, :], width[B][:, None, :]
        ok = np.all((uB >= lo_B - tol * w_B) & (uB <= hi_B + tol * w_B), axis=2)
        if not ok.any():
            continue
        u = np.empty(uN.shape[:2] + (n,))
        np.put_along_axis(
            u, np.broadcast_to(B[:, None, :], uB.shape), np.clip(uB, lo_B, hi_B), axis=2
        )
        np.put_along_axis(u, np.broadcast_to(N[:, None, :], uN.shape), uN, axis=2)
        out.append(u[ok])
    if not out:
        return np.zeros((0, n))
    return np.vstack(out)


def projected_polytope(
    G: np.ndarray, E: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[Polytope, np.ndarray]:
    """``{G u : E u = b, lower <= u <= upper}`` as a :class:`Polytope` (G is 3 x n), and the
    inputs (rows) whose images are its vertices (in the order of ``Polytope.vertices``)."""
    U = slice_vertices(E, b, lower, upper)
    if len(U) == 0:
        return Polytope(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), (), -1), U
    Y = U @ np.asarray(G, dtype=float).T
    scale = max(1.0, float(np.abs(upper).max() + np.abs(lower).max())) * max(
        1.0, float(np.abs(G).max())
    )
    poly = polytope_from_points(Y, scale=scale)
    # the input behind each vertex: the first enumerated input mapping onto it
    d = np.linalg.norm(Y[None, :, :] - poly.vertices[:, None, :], axis=2)
    return poly, U[np.argmin(d, axis=1)]


# --- the zero-moment force set -----------------------------------------------------------------


@dataclass(frozen=True)
class ForceSet:
    """The zero-moment force set of a fixed-rotor vehicle and its inscribed sphere.

    Attributes
    ----------
    status : str
        ``"ok"``, or ``"empty"`` when no input in the bounds gives zero moment.
    polytope : Polytope
        ``F`` (vertices [N], facets).
    vertex_inputs : (p, n) array
        An input [N] behind each vertex.
    odl_n : float
        Radius of the largest origin-centred ball inside ``F`` [N] (0 if the origin is not
        interior).
    weight_n : float
        ``m g`` [N].
    limiting_direction : (3,) array or None
        Unit outward normal of the facet closest to the origin (the worst direction).
    limiting_facet : int or None
        Its index in ``polytope.normals``.
    saturated : dict
        ``{id: "lower"|"upper"}``: rotors at a bound on every vertex of the limiting facet.
    max_force_n : float
        Largest force magnitude in ``F`` (its farthest vertex) [N].
    bounds : str
        ``"thrust"`` (U) or ``"hover"`` (H).
    ids : tuple of int
        Rotor ids in column order.
    """

    status: str
    polytope: Polytope
    vertex_inputs: np.ndarray
    odl_n: float
    weight_n: float
    limiting_direction: np.ndarray | None
    limiting_facet: int | None
    saturated: dict[int, str] = field(default_factory=dict)
    max_force_n: float = 0.0
    bounds: str = "thrust"
    ids: tuple[int, ...] = ()

    @property
    def odl_over_weight(self) -> float:
        """``ODL / (m g)``: above 1 the vehicle is omnidirectional (Hamandi Def. 6)."""
        return self.odl_n / self.weight_n

    @property
    def dimension(self) -> int:
        """Affine dimension of ``F`` (-1 empty, 0 a point, 1 a segment, 2 flat, 3 solid)."""
        return self.polytope.dimension

    def to_dict(self) -> dict:
        """JSON-ready summary (SI units)."""
        return {
            "status": self.status,
            "bounds": self.bounds,
            "dimension": self.dimension,
            "odl_n": self.odl_n,
            "weight_n": self.weight_n,
            "odl_over_weight": self.odl_over_weight,
            "max_force_n": self.max_force_n,
            "limiting_direction": None
            if self.limiting_direction is None
            else self.limiting_direction.tolist(),
            "saturated": {str(k): v for k, v in self.saturated.items()},
            "vertices_n": self.polytope.vertices.tolist(),
            "facets": [
                {"normal": n.tolist(), "offset_n": float(o)}
                for n, o in zip(self.polytope.normals, self.polytope.offsets, strict=True)
            ],
        }


def force_set(vehicle: Vehicle, *, bounds: str = "thrust") -> ForceSet:
    """The zero-moment force set ``{F1 u : F2 u = 0, u in U}`` as an exact polytope, and the ODL.

    Parameters
    ----------
    vehicle : Vehicle
        A vehicle without tiltable units (use :mod:`hoverkit.feasibility.tiltable` for those).
    bounds : {"thrust", "hover"}
        Input bounds ``U_i`` or the conservative hover bounds ``H_i``.
    """
    if vehicle.tiltable:
        raise OptionError(
            f"{vehicle.name} has tiltable units; use "
            "hoverkit.feasibility.tiltable.tiltable_force_set"
        )
    veh = bounded_vehicle(vehicle, bounds)
    poly, inputs = projected_polytope(
        veh.force_matrix, veh.moment_matrix, np.zeros(3), veh.lower, veh.upper
    )
    if poly.dimension < 0:
        return ForceSet(
            "empty", poly, inputs, 0.0, vehicle.weight, None, None, {}, 0.0, bounds, vehicle.ids
        )
    odl, j = inscribed_radius(poly)
    saturated: dict[int, str] = {}
    direction = None
    if j is not None:
        direction = poly.normals[j].copy()
        on = list(poly.facet_vertices[j])
        width = np.maximum(veh.upper - veh.lower, 1e-12)
        at_hi = np.all(np.abs(inputs[on] - veh.upper) <= 1e-9 * width, axis=0)
        at_lo = np.all(np.abs(inputs[on] - veh.lower) <= 1e-9 * width, axis=0)
        for k, rid in enumerate(veh.ids):
            if at_hi[k]:
                saturated[rid] = "upper"
            elif at_lo[k]:
                saturated[rid] = "lower"
    max_force = float(np.linalg.norm(poly.vertices, axis=1).max())
    return ForceSet(
        "ok",
        poly,
        inputs,
        odl,
        vehicle.weight,
        direction,
        j,
        saturated,
        max_force,
        bounds,
        vehicle.ids,
    )


# --- the support function as an LP: build, then solve ------------------------------------------


@dataclass(frozen=True)
class SupportLP:
    """``max c . u  s.t.  A_eq u = b_eq, lower <= u <= upper`` with ``c = G^T d``."""

    c: np.ndarray
    A_eq: np.ndarray
    b_eq: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    G: np.ndarray


@dataclass(frozen=True)
class SupportValue:
    """The LP's answer: ``value = h(d)`` [N], the maximiser ``u`` and the point ``G u``."""

    status: str
    value: float
    u: np.ndarray | None
    point: np.ndarray | None
    solver: str


def build_support_lp(vehicle: Vehicle, direction, *, bounds: str = "thrust") -> SupportLP:
    """The LP of ``h(d) = max {d . F1 u : F2 u = 0, u in U}`` (no solver involved)."""
    d = np.asarray(direction, dtype=float).reshape(3)
    veh = bounded_vehicle(vehicle, bounds)
    G = np.array(veh.force_matrix)
    return SupportLP(
        G.T @ d,
        np.array(veh.moment_matrix),
        np.zeros(3),
        np.array(veh.lower),
        np.array(veh.upper),
        G,
    )


def solve_support_lp(lp: SupportLP, *, solver: str = "highs") -> SupportValue:
    """Solve a :class:`SupportLP` with ``solver`` (``"highs"`` or ``"clarabel"``, through the
    backend layer of :mod:`hoverkit.alloc.qp_backends`)."""
    sol = solve_lp(
        LPProblem(
            c=-np.asarray(lp.c, dtype=float), lower=lp.lower, upper=lp.upper, E=lp.A_eq, e=lp.b_eq
        ),
        solver=solver,
    )
    if sol.status == "infeasible":
        return SupportValue("infeasible", -math.inf, None, None, solver)
    if sol.status != "optimal":
        raise SolverError(f"{solver}: {sol.status} {sol.message}".strip())
    u = sol.x
    return SupportValue("optimal", float(lp.c @ u), u, lp.G @ u, solver)


def support_function(
    vehicle: Vehicle, direction, *, bounds: str = "thrust", solver: str = "highs"
) -> SupportValue:
    """``h(d)`` of the zero-moment force set of a fixed-rotor vehicle (one LP)."""
    return solve_support_lp(build_support_lp(vehicle, direction, bounds=bounds), solver=solver)


# --- inscribed radius of a convex set from its support oracle ----------------------------------


@dataclass(frozen=True)
class RadiusBound:
    """Certified bounds on the inscribed radius of a convex set ``K`` around the origin.

    ``lower <= r <= upper``: ``upper = min_k h(d_k)`` over the evaluated directions; ``lower`` is
    the better of (a) the inscribed radius of the inner polytope ``conv{y_k}`` of the support
    points (each ``y_k`` in ``K``) and (b) the Lipschitz bound ``min_k h(d_k) - R delta`` with
    ``R`` a bound on ``max |y|`` over ``K`` and ``delta`` the chordal covering radius of the
    sampled directions.  ``points``/``values``/``directions`` are every evaluation.
    """

    lower: float
    upper: float
    lower_inner: float
    lower_lipschitz: float
    direction: np.ndarray
    points: np.ndarray
    directions: np.ndarray
    values: np.ndarray
    evaluations: int
    converged: bool

    @property
    def gap(self) -> float:
        """``upper - lower``."""
        return self.upper - self.lower

    @property
    def value(self) -> float:
        """The reported radius: the upper bound (attained by a direction within ``gap``)."""
        return self.upper


def covering_chord(directions: np.ndarray) -> float:
    """Chordal covering radius of unit vectors: the largest distance from a point of the sphere
    to the nearest direction (from the spherical Delaunay triangles, i.e. their convex hull)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(directions)
    except (QhullError, ValueError):
        return 2.0
    offsets = -hull.equations[:, 3]
    if np.any(offsets <= 0):
        return 2.0
    return float(np.sqrt(max(0.0, 2.0 - 2.0 * offsets.min())))


def radius_from_support(
    oracle: Callable[[np.ndarray], tuple[float, np.ndarray]],
    *,
    radius_bound: float,
    tol: float,
    initial: int = 98,
    max_evaluations: int = 2000,
    batch: int = 32,
) -> RadiusBound:
    """Bound the inscribed radius of a compact convex ``K`` from ``oracle(d) = (h(d), y)``.

    Evaluates ``h`` on ``initial`` Fibonacci directions, then repeatedly at the normals of the
    ``batch`` facets of the inner polytope ``conv{y_k}`` nearest the origin (local refinement)
    until ``upper - lower <= tol`` (for a polytope it terminates exactly).  ``radius_bound``
    bounds ``|y|`` over ``K`` (for the Lipschitz bound).
    """
    from scipy.spatial import ConvexHull, QhullError

    dirs = list(fibonacci_sphere(initial))
    values, points = [], []
    for d in dirs:
        h, y = oracle(d)
        values.append(h)
        points.append(y)
    lower_inner, converged = 0.0, False
    faces: set[tuple] = set()  # facet normals already evaluated
    hull = None
    while True:
        upper = float(min(values))
        if upper <= tol:  # the origin is on the boundary or outside, or K is flat
            lower_inner, converged = 0.0, True
            break
        try:
            if hull is None:
                hull = ConvexHull(np.array(points), incremental=True)
            else:
                hull.add_points(np.array(points[hull.npoints :]))
        except (QhullError, ValueError):  # the support points are flat
            lower_inner = 0.0
            break
        offsets = -hull.equations[:, 3]
        order = np.argsort(offsets)
        lower_inner = max(0.0, float(offsets[order[0]]))
        if upper - lower_inner <= tol:
            converged = True
            break
        if len(values) >= max_evaluations:
            break
        added = 0
        for j in order:
            if added >= batch or offsets[j] > upper - tol:
                break
            n = hull.equations[j, :3]
            key = tuple(np.round(n, 9))
            if key in faces:
                continue
            faces.add(key)
            h, y = oracle(n)
            dirs.append(n.copy())
            values.append(h)
            points.append(y)
            added += 1
        if not added:
            converged = True
            break
    if hull is not None:
        hull.close()
    arr_dirs = np.array(dirs)
    best_dir = arr_dirs[int(np.argmin(values))]
    upper = max(0.0, float(min(values)))  # a negative h: the origin is outside K, radius 0
    lipschitz = max(0.0, upper - radius_bound * covering_chord(arr_dirs))
    lower = min(max(lower_inner, lipschitz), upper)
    return RadiusBound(
        lower,
        upper,
        lower_inner,
        lipschitz,
        best_dir,
        np.array(points),
        arr_dirs,
        np.array(values),
        len(values),
        converged,
    )


def lp_oracle(vehicle: Vehicle, *, bounds: str = "thrust", solver: str = "highs"):
    """``oracle(d) = (h(d), F1 u*)`` for :func:`radius_from_support` (fixed rotors, one LP each)."""

    def oracle(d: np.ndarray) -> tuple[float, np.ndarray]:
        res = support_function(vehicle, d, bounds=bounds, solver=solver)
        if res.u is None:
            raise SolverError(f"the zero-moment force set of {vehicle.name} is empty")
        return res.value, res.point

    return oracle
