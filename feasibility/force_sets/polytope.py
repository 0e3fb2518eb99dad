"""Convex polytopes in R^3 from points, their inscribed radius, and exact vertex enumeration.

A :class:`Polytope` holds its vertices and (for dimension 3) its facets ``normals[j] . y <=
offsets[j]``, from Qhull (:class:`scipy.spatial.ConvexHull`) with coplanar triangles merged
(:func:`polytope_from_points`).  :func:`inscribed_radius` is the radius of the largest
origin-centred ball inside: the smallest facet offset, 0 when the origin is not interior (for the
zero-moment force set, the ODL of Hamandi et al. Def. 6).

The vertices of a slice ``{u : E u = b, lower <= u <= upper}`` are its basic solutions (``n -
rank E`` inputs at a bound, the rest solving ``E u = b``), enumerated exactly by
:func:`slice_vertices`; :func:`projected_polytope` maps them through ``G`` (3 x n) and takes the
hull, e.g. the force set ``{F1 u : F2 u = 0, lo <= u <= hi}`` (Hamandi eq. 12) or a moment set.
Values are in the units of the data (N for forces, N m for moments).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from hoverkit.alloc.errors import SolverError
from hoverkit.alloc.numerics import numeric_rank, row_reduce
from hoverkit.alloc.tolerances import RANK_RTOL

MAX_CANDIDATES = 2_000_000  # basic solutions to enumerate before falling back to the LP scheme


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
    dim = _affine_dimension(pts)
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


def _affine_dimension(pts: np.ndarray) -> int:
    """The rank of the centred points by the rule of :mod:`hoverkit.alloc.numerics` (-1: none)."""
    if len(pts) == 0:
        return -1
    return numeric_rank(pts - pts.mean(axis=0)) if len(pts) > 1 else 0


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


def slice_vertices(
    E: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray, *, tol: float = 1e-9
) -> np.ndarray:
    """The vertices of ``{u : E u = b, lower <= u <= upper}`` (rows), by basic solutions.

    Every vertex has ``n - r`` inputs at a bound (``r = rank E``) and the ``r`` others solving
    the equations with a nonsingular ``r x r`` block (rank ``r`` by the rule of
    :mod:`hoverkit.alloc.numerics`).  Raises :class:`SolverError` (no answer, not bad input)
    when there are more than ``MAX_CANDIDATES`` candidates.
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    n = len(lower)
    reduced = row_reduce(E, b)
    if reduced is None:
        return np.zeros((0, n))
    Er, br = reduced
    r = Er.shape[0]
    count = math.comb(n, r) * 2 ** (n - r)
    if count > MAX_CANDIDATES:  # a question left unanswered (exit 3), not bad input
        raise SolverError(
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
        sv = np.linalg.svd(EB, compute_uv=False)  # a basis: rank r by the one rank rule
        good = sv[:, -1] > RANK_RTOL * sv[:, 0]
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
    from scipy.spatial import cKDTree

    from hoverkit.feasibility.static.hover_polytope import polytope_vertex_candidates

    G = np.asarray(G, dtype=float)
    U = None
    if G.shape[0] == 3 and row_reduce(E, b) is not None:
        # the walk's candidates, whose images include every vertex of the projection (far
        # fewer than the slice's own vertices for many rotors)
        U = polytope_vertex_candidates(G, E, lower, upper, b)
    if U is None:
        U = slice_vertices(E, b, lower, upper)
    if len(U) == 0:
        return Polytope(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), (), -1), U
    Y = U @ G.T
    scale = max(1.0, float(np.abs(upper).max() + np.abs(lower).max())) * max(
        1.0, float(np.abs(G).max())
    )
    _, first = np.unique(np.round(Y / (1e-12 * scale)), axis=0, return_index=True)
    first = np.sort(first)  # one input per distinct image, in enumeration order
    U, Y = U[first], Y[first]
    poly = polytope_from_points(Y, scale=scale)
    # the input behind each vertex: the first enumerated input mapping onto it
    _, nearest = cKDTree(Y).query(poly.vertices)
    return poly, U[np.atleast_1d(nearest)]
