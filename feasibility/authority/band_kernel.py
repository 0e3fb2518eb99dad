"""Compiled upper envelope of planar point sets over a band, and the cap support of the
zero-moment forces: the best hover's inner loop.

For points ``(a_i, t_i)``, :func:`envelope_max` gives

    max {t : (a, t) ∈ conv{(a_i, t_i)}, |a - target| <= half}

(``-inf`` when the hull does not meet the band).  The hull's upper boundary is a concave
piecewise-linear function of ``a`` (Andrew's monotone chain over the points sorted by ``a``,
``O(K log K)``), so its largest value over an interval is at an end of the interval or at a hull
vertex inside it.  A hull that misses the band by at most ``WALK_FEASIBILITY_RTOL`` of the
points' largest ``|a|`` is read at its nearest end (round-off of the vertex solutions).

Used by :mod:`hoverkit.feasibility.authority.best_hover` (docs/design.md §3, "the best hover"):
``a = c . F1 u`` and ``t`` the moment along a ray over the vertices of a slice of ``U``, each
cell and ray of a batch in one pass (:func:`cell_reaches`).  One signature
(:data:`CELLS_SIGNATURE`), compiled on first use and cached (:mod:`hoverkit.numerics.compiled`).
"""

from __future__ import annotations

import numpy as np
from numba import boolean, float64, njit, types

from hoverkit.numerics.compiled import compiled_once  # also sets numba's cache folder: first
from hoverkit.numerics.tolerances import WALK_FEASIBILITY_RTOL

_IN2 = types.Array(float64, 2, "C", readonly=True)
_IN1 = types.Array(float64, 1, "C", readonly=True)
_OK1 = types.Array(boolean, 1, "C", readonly=True)
#: The cell kernel's one signature: ``(lower, upper, x, y, keep, rays, c, delta, mg, pos,
#: neg, zero_x, zero_y, zero_keep, most)``.
CELLS_SIGNATURE = types.void(
    _IN2,
    _IN2,
    _IN2,
    _IN2,
    _OK1,
    types.int64,
    _IN2,
    _IN1,
    float64,
    float64[:, ::1],
    float64[:, ::1],
    _IN2,
    _IN2,
    _OK1,
    float64[::1],
)


@njit(cache=True)
def envelope_max(xs, ys, m, target, half, order_key, hx, hy):  # pragma: no cover - compiled
    """``max {t : (a, t) ∈ conv{(xs_i, ys_i) : i < m}, |a - target| <= half}`` (``-inf``
    when the hull misses the band); ``order_key``, ``hx``, ``hy`` scratch of length >= m.
    Compiled into :func:`cell_reaches`; called from Python (a test) it compiles for the
    arguments given."""
    if m == 0:
        return -np.inf
    scale = 1.0
    for i in range(m):
        if abs(xs[i]) > scale:
            scale = abs(xs[i])
    eps = WALK_FEASIBILITY_RTOL * scale
    lo = target - half
    hi = target + half
    # sort by a, then t descending: the first of equal a carries the most t
    for i in range(m):
        order_key[i] = xs[i]
    order = np.argsort(order_key[:m], kind="mergesort")
    amin = xs[order[0]]
    amax = xs[order[m - 1]]
    if amax < lo - eps or amin > hi + eps:
        return -np.inf
    x_lo = max(lo, amin)
    x_hi = min(hi, amax)
    if x_lo > x_hi:  # missed by round-off only: the nearest end
        if amin > hi:
            x_lo = amin
            x_hi = amin
        else:
            x_lo = amax
            x_hi = amax
    # upper hull (monotone chain); equal a: keep the largest t
    h = 0
    i = 0
    while i < m:
        px = xs[order[i]]
        py = ys[order[i]]
        j = i + 1
        while j < m and xs[order[j]] == px:
            if ys[order[j]] > py:
                py = ys[order[j]]
            j += 1
        i = j
        while h >= 2:
            cross = (hx[h - 1] - hx[h - 2]) * (py - hy[h - 2]) - (hy[h - 1] - hy[h - 2]) * (
                px - hx[h - 2]
            )
            if cross >= 0.0:
                h -= 1
            else:
                break
        hx[h] = px
        hy[h] = py
        h += 1
    best = -np.inf
    for q in range(h):
        if x_lo <= hx[q] <= x_hi and hy[q] > best:
            best = hy[q]
    for e in range(2):
        x = x_lo if e == 0 else x_hi
        if x <= hx[0]:
            value = hy[0]
        elif x >= hx[h - 1]:
            value = hy[h - 1]
        else:
            value = -np.inf
            for q in range(h - 1):
                if hx[q] <= x <= hx[q + 1]:
                    width = hx[q + 1] - hx[q]
                    if width <= 0.0:
                        value = max(hy[q], hy[q + 1])
                    else:
                        lam = (x - hx[q]) / width
                        value = hy[q] + lam * (hy[q + 1] - hy[q])
                    break
        if value > best:
            best = value
    return best


@njit(cache=True)
def _inside(solutions, b, col, width, lower, upper, tol):  # pragma: no cover - compiled
    """Whether basic solution ``col`` of cell ``b`` lies within the cell's bounds to ``tol``,
    input by input (component ``j`` at ``j * width + col``; NaN: outside)."""
    for j in range(lower.shape[1]):
        x = solutions[b, j * width + col]
        if not (lower[b, j] - tol <= x <= upper[b, j] + tol):
            return False
    return True


@njit(cache=True)
def _cap_most(zero_x, zero_y, zero_keep, b, lower, upper, tol, c, d):  # pragma: no cover
    """The most ``d' . g`` over the zero-moment forces ``g`` of cell ``b``'s basic solutions
    within its bounds and the unit ``d'`` within chord ``d`` of ``c_b`` (``-inf`` when no
    solution is within the bounds).  Per ``g``, the support of the cap of angular radius
    ``ρ = 2 asin(d / 2)``: ``|g| cos(max(ψ - ρ, 0))`` with ``ψ`` the angle of ``g`` from ``c``,
    without angles ``a cos ρ + p sin ρ`` (``a = c . g``, ``p = |g - a c|``) where ``ψ > ρ``,
    i.e. ``a < |g| cos ρ``, and ``|g|`` elsewhere; ``a`` itself when ``d = 0``."""
    width = zero_keep.shape[0]
    half = min(0.5 * d, 1.0)  # sin(rho / 2)
    cos_rho = 1.0 - 2.0 * half * half
    sin_rho = 2.0 * half * np.sqrt(1.0 - half * half)
    most = -np.inf
    for col in range(width):
        if not zero_keep[col] or not _inside(zero_x, b, col, width, lower, upper, tol):
            continue
        g0 = zero_y[b, col]
        g1 = zero_y[b, width + col]
        g2 = zero_y[b, 2 * width + col]
        along = g0 * c[b, 0] + g1 * c[b, 1] + g2 * c[b, 2]
        if d > 0.0:
            norm = np.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
            across = np.sqrt(max(norm * norm - along * along, 0.0))
            value = along * cos_rho + across * sin_rho if along < norm * cos_rho else norm
        else:
            value = along
        if value > most:
            most = value
    return most


@njit(cache=True)
def _cells_kernel(
    lower, upper, xs_all, ys_all, keep, rays, c, delta, mg, pos, neg,
    zero_x, zero_y, zero_keep, most,
):  # pragma: no cover  # fmt: skip
    b_count, n = lower.shape
    width = keep.shape[0]  # R K
    k_count = width // rays if rays > 0 else 0
    xs = np.empty(k_count)
    ts = np.empty(k_count)
    ns = np.empty(k_count)
    key = np.empty(k_count)
    hx = np.empty(k_count)
    hy = np.empty(k_count)
    for b in range(b_count):
        scale = 1.0
        for i in range(n):
            scale = max(scale, abs(lower[b, i]), abs(upper[b, i]))
        tol = WALK_FEASIBILITY_RTOL * scale
        if most.shape[0]:
            most[b] = _cap_most(zero_x, zero_y, zero_keep, b, lower, upper, tol, c, delta[b])
        for r in range(rays):
            m = 0
            side = 0.0
            for k in range(k_count):
                col = r * k_count + k
                if not keep[col] or not _inside(xs_all, b, col, width, lower, upper, tol):
                    continue
                f0 = ys_all[b, col]  # its readings: F1 u (3) and w . F2 u
                f1 = ys_all[b, width + col]
                f2 = ys_all[b, 2 * width + col]
                a = f0 * c[b, 0] + f1 * c[b, 1] + f2 * c[b, 2]
                across = f0 * f0 + f1 * f1 + f2 * f2 - a * a
                side = max(side, np.sqrt(max(across, 0.0)))
                xs[m] = a
                ts[m] = ys_all[b, 3 * width + col]
                ns[m] = -ts[m]
                m += 1
            # the values c . f can take when d . f = m g for a unit d within chord delta of c,
            # f with |f - (c . f) c| <= side: with e = d - c, c . e = -|e|^2 / 2 and
            # c . f = (m g - e . f_perp) / (1 - |e|^2 / 2), between the extremes of
            # (m g +- delta side) / (1 - delta^2 / 2 .. 1); unbounded when delta >= sqrt 2
            d = delta[b]
            lo_num = mg - d * side
            hi_num = mg + d * side
            den = 1.0 - 0.5 * d * d
            if den > 0.0:
                lo_b = min(lo_num, lo_num / den)
                hi_b = max(hi_num, hi_num / den)
                target = 0.5 * (lo_b + hi_b)
                half = 0.5 * (hi_b - lo_b)
            else:
                target = mg
                half = np.inf
            pos[b, r] = envelope_max(xs, ts, m, target, half, key, hx, hy)
            neg[b, r] = envelope_max(xs, ns, m, target, half, key, hx, hy)


def compiled_cells():
    """The cell kernel, compiled (or loaded from numba's cache) on first use for
    :data:`CELLS_SIGNATURE` alone."""
    return compiled_once(_cells_kernel, CELLS_SIGNATURE)


def cell_reaches(
    lower: np.ndarray,
    upper: np.ndarray,
    solutions: np.ndarray | None,
    readings: np.ndarray | None,
    keep: np.ndarray | None,
    rays: int,
    c: np.ndarray,
    delta: np.ndarray,
    mg: float,
    zero: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The reaches of every ray's moment set over cells, and the most force along the cells'
    directions, in one compiled pass: ``(pos, neg, most)``; ``pos``, ``neg`` (B, R) the largest
    ``+t`` and ``-t`` over ``conv Q_r`` within the band of ``c . f``, ``most`` (B,) or ``None``
    without ``zero``.

    For each cell ``b`` (centre ``c_b``, chord ``delta_b``; bounds ``lower_b``, ``upper_b``)
    and ray ``r``: the basic solutions of the ray's slice (``solutions`` (B, n R K), component
    ``j`` of solution ``k`` at ``j R K + r K + k``; ``keep`` (R K) whether each has a basis)
    within the bounds to ``WALK_FEASIBILITY_RTOL`` of the largest, read as ``f = F1 x`` and
    ``t = w_r . F2 x`` (``readings`` (B, 4 R K), the same layout); ``S`` the largest ``|f -
    (c . f) c|``; the band ``(m g ± δ S) / (1 - δ² / 2 .. 1)`` (unbounded for ``δ >= √2``);
    then :func:`envelope_max` of ``(c . f, ±t)`` over it
    (:class:`~hoverkit.feasibility.authority.best_hover.BasicSolutions` gives both arrays).
    ``zero``: the zero-moment solutions ``(x, F1 x, keep)`` in the same layout (one slice);
    ``most_b`` is the largest cap support ``max d . F1 x`` over those within the bounds and the
    unit ``d`` within chord ``delta_b`` of ``c_b`` (``-inf``: none within the bounds)."""
    b_count = len(lower)
    if rays == 0 or solutions is None:
        rays = 0
        solutions = readings = np.zeros((b_count, 0))
        keep = np.zeros(0, dtype=bool)
    if zero is None:
        zero_x = zero_y = np.zeros((b_count, 0))
        zero_keep = np.zeros(0, dtype=bool)
        most = np.empty(0)
    else:
        zero_x, zero_y, zero_keep = zero
        most = np.empty(b_count)
    pos = np.empty((b_count, rays))
    neg = np.empty((b_count, rays))
    compiled_cells()(
        np.ascontiguousarray(lower, dtype=float),
        np.ascontiguousarray(upper, dtype=float),
        np.ascontiguousarray(solutions, dtype=float),
        np.ascontiguousarray(readings, dtype=float),
        np.ascontiguousarray(keep, dtype=bool),
        int(rays),
        np.ascontiguousarray(c, dtype=float),
        np.ascontiguousarray(delta, dtype=float),
        float(mg),
        pos,
        neg,
        np.ascontiguousarray(zero_x, dtype=float),
        np.ascontiguousarray(zero_y, dtype=float),
        np.ascontiguousarray(zero_keep, dtype=bool),
        most,
    )
    return pos, neg, (most if zero is not None else None)
