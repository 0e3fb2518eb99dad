"""Compiled scans over the vertices of ``P(t)`` (see :mod:`.hover_polytope` for the maths).

:func:`.hover_polytope.enumerate_vertices` builds every vertex as arrays (clear, and the
reference in the tests); the audit calls the static-hover solve hundreds of times, so these
numba kernels walk the same bases and bound patterns without building them, keeping only what
the max-margin hover needs.  A vertex is named by its basis ``b`` and bound pattern ``p`` (bit
``j`` set: the ``j``-th non-basic rotor sits at its upper bound).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hoverkit.alloc import compiled  # noqa: F401  (numba cache folder, before the decorators)


@njit(cache=True, inline="always")
def _vertex_line(b, p, mats, basic, rest, lower, upper, slope, u0, u1):
    """Fill ``u0, u1`` with vertex ``(b, p)``: ``u(t) = u0 + t u1``."""
    r = basic.shape[1]
    k = rest.shape[1]
    for j in range(k):
        i = rest[b, j]
        if (p >> j) & 1:
            u0[i] = upper[i]
            u1[i] = -slope[i]
        else:
            u0[i] = lower[i]
            u1[i] = slope[i]
    for a in range(r):
        s0 = 0.0
        s1 = 0.0
        for j in range(k):
            i = rest[b, j]
            s0 -= mats[b, a, j] * u0[i]
            s1 -= mats[b, a, j] * u1[i]
        u0[basic[b, a]] = s0
        u1[basic[b, a]] = s1


@njit(cache=True, inline="always")
def _start_basis(b, mats, gains, basic, rest, lower, upper, slope, ub0, ub1, f0, f1):
    """Pattern 0 of basis ``b`` (every non-basic rotor at its lower bound)."""
    r = basic.shape[1]
    k = rest.shape[1]
    for a in range(r):
        s0 = 0.0
        s1 = 0.0
        for j in range(k):
            i = rest[b, j]
            s0 -= mats[b, a, j] * lower[i]
            s1 -= mats[b, a, j] * slope[i]
        ub0[a] = s0
        ub1[a] = s1
    for c in range(3):
        s0 = 0.0
        s1 = 0.0
        for j in range(k):
            i = rest[b, j]
            s0 += gains[b, c, j] * lower[i]
            s1 += gains[b, c, j] * slope[i]
        f0[c] = s0
        f1[c] = s1


@njit(cache=True, inline="always")
def _flip(b, j, up, mats, gains, rest, lower, upper, slope, ub0, ub1, f0, f1):
    """Move non-basic rotor ``j`` of basis ``b`` to its upper (``up``) or lower bound."""
    i = rest[b, j]
    d0 = upper[i] - lower[i]
    d1 = -2.0 * slope[i]
    if not up:
        d0 = -d0
        d1 = -d1
    for a in range(ub0.shape[0]):
        ub0[a] -= mats[b, a, j] * d0
        ub1[a] -= mats[b, a, j] * d1
    for c in range(3):
        f0[c] += gains[b, c, j] * d0
        f1[c] += gains[b, c, j] * d1


@njit(cache=True, inline="always")
def _next_pattern(b, g, gray, mats, gains, rest, lower, upper, slope, ub0, ub1, f0, f1):
    """Gray-code step ``g``: flip the one non-basic rotor whose bit changes; the new pattern."""
    j = 0
    while not (g >> j) & 1:
        j += 1
    gray ^= 1 << j
    _flip(b, j, (gray >> j) & 1, mats, gains, rest, lower, upper, slope, ub0, ub1, f0, f1)
    return gray


@njit(cache=True, inline="always")
def _basic_interval(b, basic, lower, upper, slope, ub0, ub1, tmin, tmax):
    """``t`` interval on which the basic variables stay within their bounds."""
    t_from = tmin
    t_to = tmax
    for a in range(basic.shape[1]):
        i = basic[b, a]
        for side in range(2):
            if side == 0:
                alpha = ub0[a] - lower[i]
                beta = ub1[a] - slope[i]
            else:
                alpha = upper[i] - ub0[a]
                beta = -slope[i] - ub1[a]
            if beta > 1e-12:
                t_from = max(t_from, -alpha / beta)
            elif beta < -1e-12:
                t_to = min(t_to, -alpha / beta)
            elif alpha < -1e-9:
                return 1.0, -1.0
    return t_from, t_to


@njit(cache=True)
def scan(mats, gains, basic, rest, lower, upper, slope, tmin, tmax, weight, t_at, out):
    """One walk over every vertex of ``P(t)``: ``out[0]`` the largest ``t`` at which a vertex
    has ``|F1 u| >= weight``, with that vertex's ``b, p`` in ``out[1:3]`` and ``out[3] = 1`` when
    it has ``|F1 u| = weight`` exactly there (a root of the quadratic), ``0`` when more; and the
    vertices of ``P(t_at)`` with the largest and smallest ``|F1 u|``: ``out[4:7] = (max, b, p)``,
    ``out[7:10] = (min, b, p)``.  Bound patterns are walked in Gray-code order, one rotor moving
    per step; ``gains[b] = F1_N - F1_B M_b`` maps the non-basic inputs to the force."""
    nb = basic.shape[0]
    r = basic.shape[1]
    k = rest.shape[1]
    ub0 = np.zeros(r)
    ub1 = np.zeros(r)
    f0 = np.zeros(3)
    f1 = np.zeros(3)
    best = -np.inf
    best_b = best_p = hi_b = hi_p = lo_b = lo_p = -1
    best_root = False
    hi = -np.inf
    lo = np.inf
    w2 = weight * weight
    for b in range(nb):
        _start_basis(b, mats, gains, basic, rest, lower, upper, slope, ub0, ub1, f0, f1)
        gray = 0
        for g in range(1 << k):
            if g > 0:
                gray = _next_pattern(
                    b, g, gray, mats, gains, rest, lower, upper, slope, ub0, ub1, f0, f1
                )
            t_from, t_to = _basic_interval(b, basic, lower, upper, slope, ub0, ub1, tmin, tmax)
            if t_from > t_to + 1e-12:
                continue
            if t_from <= t_at + 1e-12 and t_at <= t_to + 1e-12:
                x = f0[0] + t_at * f1[0]
                y = f0[1] + t_at * f1[1]
                z = f0[2] + t_at * f1[2]
                norm = np.sqrt(x * x + y * y + z * z)
                if norm > hi:
                    hi, hi_b, hi_p = norm, b, gray
                if norm < lo:
                    lo, lo_b, lo_p = norm, b, gray
            qa = f1[0] * f1[0] + f1[1] * f1[1] + f1[2] * f1[2]
            qb = 2.0 * (f0[0] * f1[0] + f0[1] * f1[1] + f0[2] * f1[2])
            qc = f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2] - w2
            root = False
            if (qa * t_to + qb) * t_to + qc >= 0.0:
                cand = t_to
            elif qa > 0.0:
                disc = max(qb * qb - 4.0 * qa * qc, 0.0)
                cand = (-qb - np.sqrt(disc)) / (2.0 * qa)
                root = True
                if cand < t_from - 1e-12:
                    continue
            else:
                continue
            if cand > best:
                best, best_b, best_p, best_root = cand, b, gray, root
    out[0] = best
    out[1] = best_b
    out[2] = best_p
    out[3] = 1.0 if best_root else 0.0
    out[4] = hi
    out[5] = hi_b
    out[6] = hi_p
    out[7] = lo
    out[8] = lo_b
    out[9] = lo_p


def vertex_input(b: int, p: int, t: float, mats, basic, rest, lower, upper, slope) -> np.ndarray:
    """The vertex ``(b, p)`` at margin ``t`` [N]."""
    n = len(lower)
    u0, u1 = np.zeros(n), np.zeros(n)
    _vertex_line(int(b), int(p), mats, basic, rest, lower, upper, slope, u0, u1)
    return u0 + t * u1
