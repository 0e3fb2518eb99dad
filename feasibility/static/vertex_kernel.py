"""Compiled walk over the vertices of ``P(t)`` that can carry the largest force.

:mod:`.hover_polytope` explains the maths of ``P(t) = {u : F2 u = 0, lo + s t <= u <= hi - s t}``:
a vertex is a basis ``B`` (``r = rank F2`` rotors solved from ``F2 u = 0``) with every other
rotor at one of its bounds, ``u(t) = u0 + t u1``.  There are ``C(n, r) 2^(n - r)`` of them, but
the largest force ``max |F1 u|`` over ``P(t)`` is attained at a vertex of the force polytope
``F1 P(t)``, i.e. at a maximiser of some linear function ``d . F1 u``, and the simplex method
says which bound patterns those are: with basis ``B`` the force is ``F1 u = sum_j g_j u_j`` over
the non-basic rotors, ``g_j = F1_j - F1_B M_j`` (``M = F2_B^-1 F2_N``), so an optimal pattern has
rotor ``j`` at its upper bound exactly where ``d . g_j > 0``.  For a generic ``d`` the LP's
optimal basis has no zero reduced cost, so only the patterns of the open cells of the plane
arrangement ``{d : d . g_j = 0}`` in ``R^3`` are needed, and every cell (a cone) has an edge
``d = +-(g_i x g_j)``: walking the edges of every basis and the cells around each edge gives all
of them — about ``4 (n - r)^2`` patterns per basis instead of ``2^(n - r)``.  Rotors with
``g_j = 0`` move no force; both of their bounds are tried.  Extra (non-optimal) vertices never
hurt: every vertex valid at ``t`` is a point of ``P(t)``.

The walk is exact for any vehicle; its cost grows as ``C(n, 3) (n - 3)^3`` rather than
``C(n, 3) 2^(n - 3)`` (24 rotors: about 0.2 s instead of hours).
docs/design.md §4 (step 3) summarises this walk.

Compilation.  The walk is two compiled functions, over every bound pattern and over the cells
(:func:`compiled_walk`; :func:`walk` picks one), each with one signature
(:data:`WALK_SIGNATURE`), compiled on first use -- a command that walks only vehicles of up to
12 rotors (moment rank 3) never compiles the cells -- and cached
(:mod:`hoverkit.numerics.compiled`).  A cache entry holds the code of every helper its function
calls, so the helpers are not cached on their own (a cache entry per helper cost a third more
compile time) and are not compiled at all once the walk is in the cache.
"""

from __future__ import annotations

import numpy as np
from numba import float64, int64, njit, types

from hoverkit.numerics.compiled import compiled_once  # also sets numba's cache folder: first
from hoverkit.numerics.tolerances import (
    DIRECTION_TIE_ATOL,
    FORCE_RTOL,
    GAIN_ZERO_RTOL,
    PLANE_TOL,
    ROUND_OFF_RTOL,
    SOLVED_RTOL,
    WALK_FEASIBILITY_RTOL,
    WALK_QUANTUM_RTOL,
    WALK_SCALE_FLOOR,
    WALK_TIE_RTOL,
)

#: Rotors without force gain tried both ways, at most per basis (``2^MAX_FREE`` patterns); more
#: makes the walk report itself incomplete (``out[5] = 1``).
MAX_FREE = 12
#: Bases with at most this many non-basic rotors walk all ``2^k`` bound patterns (Gray code, one
#: rotor moving per step) instead of the cells: cheaper below about ``2^k = 8 k^2``.
GRAY_MAX = 9
#: Slots of the set of emitted force points when a walk starts (a power of two; before each basis
#: it grows to keep at most half of them used, :func:`_seen_room`).
SEEN_SLOTS = 64

_IN = types.Array(float64, 1, "C", readonly=True)
_IN3 = types.Array(float64, 3, "C", readonly=True)
_INDEX = types.Array(int64, 2, "C", readonly=True)
#: The one signature each compiled walk has: inputs read-only (a writable array converts to its
#: read-only type, so one machine code serves both), C order.
WALK_SIGNATURE = types.void(
    _IN3, _IN3, _INDEX, _INDEX, _IN, _IN, _IN, float64, float64, float64, float64,
    float64[::1], float64[:, :, ::1],
)  # fmt: skip


@njit(inline="always")
def _add(b, j, sign, mats, gains, d0, d1, ub0, ub1, f0, f1):
    """Move non-basic rotor ``j`` of basis ``b`` from its lower to its upper bound (``sign`` 1)
    or back (``-1``): ``d0, d1`` are that move's constant and ``t`` parts."""
    for a in range(ub0.shape[0]):
        ub0[a] -= sign * mats[b, a, j] * d0[j]
        ub1[a] -= sign * mats[b, a, j] * d1[j]
    for c in range(3):
        f0[c] += sign * gains[b, c, j] * d0[j]
        f1[c] += sign * gains[b, c, j] * d1[j]


@njit
def _line(b, bits, mats, basic, rest, lower, upper, slope, u0, u1):
    """Fill ``u0, u1`` with the vertex of basis ``b`` and bound pattern ``bits``."""
    r = basic.shape[1]
    k = rest.shape[1]
    for j in range(k):
        i = rest[b, j]
        if bits[j]:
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


@njit(inline="always")
def _precedes(x, y, z, st, at):
    """Whether the force ``(x, y, z)`` comes before the one whose unit direction is stored at
    ``st[at:at + 3]`` (as ``z, x, y``) in the canonical order of tied vertices: its direction
    nearest body z, then the larger x, then the larger y (docs/design.md §4 step 5)."""
    norm = np.sqrt(x * x + y * y + z * z)
    if norm <= 0.0:
        return False
    key = (z / norm, x / norm, y / norm)
    for c in range(3):
        if key[c] > st[at + c] + DIRECTION_TIE_ATOL:
            return True
        if key[c] < st[at + c] - DIRECTION_TIE_ATOL:
            return False
    return False


@njit(inline="always")
def _store_key(x, y, z, st, at):
    """Store the unit direction of ``(x, y, z)`` at ``st[at:at + 3]`` as ``z, x, y``."""
    norm = np.sqrt(x * x + y * y + z * z)
    if norm <= 0.0:
        norm = 1.0
    st[at] = z / norm
    st[at + 1] = x / norm
    st[at + 2] = y / norm


@njit(inline="always")
def _visit(b, ub0, ub1, f0, f1, basic, lower, upper, slope, pars, st):
    """Score one vertex: its ``t``-interval, the largest ``t`` in it with ``|F1 u| >= W``, and
    its force at ``t_at``.  ``pars = (tmin, tmax, W, t_at, feas_tol)``; ``st`` holds the running
    ``(best t, exact, max at t_at, min at t_at, vertices)``, and from ``st[6]`` the canonical
    keys of the vertices behind them (:func:`_precedes`).  A vertex within the tie tolerances
    (``pars[7]`` for ``t``, ``pars[8]`` for norms) of a record replaces it only when its key
    comes first, so that the vertex kept does not depend on the order of the walk or on
    round-off.  Returns which of them this vertex now holds (bits 1, 2, 4: best t, max, min) so
    that the caller records it."""
    tmin, tmax, weight, t_at, feas_tol = pars[0], pars[1], pars[2], pars[3], pars[4]
    t_tie, n_tie = pars[7], pars[8]
    st[4] += 1.0
    t_from = tmin
    t_to = tmax
    for a in range(basic.shape[1]):
        i = basic[b, a]
        # alpha + beta t >= 0 for the lower, then the upper bound of basic rotor i
        alpha = ub0[a] - lower[i]
        beta = ub1[a] - slope[i]
        if beta > ROUND_OFF_RTOL:
            t_from = max(t_from, -alpha / beta)
        elif beta < -ROUND_OFF_RTOL:
            t_to = min(t_to, -alpha / beta)
        elif alpha < -feas_tol:
            return 0
        alpha = upper[i] - ub0[a]
        beta = -slope[i] - ub1[a]
        if beta > ROUND_OFF_RTOL:
            t_from = max(t_from, -alpha / beta)
        elif beta < -ROUND_OFF_RTOL:
            t_to = min(t_to, -alpha / beta)
        elif alpha < -feas_tol:
            return 0
    if t_from > t_to + ROUND_OFF_RTOL:
        return 0
    if t_from > t_to:
        t_to = t_from
    held = 0
    at = t_from - ROUND_OFF_RTOL <= t_at and t_at <= t_to + ROUND_OFF_RTOL
    if t_to < st[0] - t_tie and not at:
        return 0  # can improve neither the margin nor the force range at t_at
    if at:
        x = f0[0] + t_at * f1[0]
        y = f0[1] + t_at * f1[1]
        z = f0[2] + t_at * f1[2]
        norm = np.sqrt(x * x + y * y + z * z)
        if norm > st[2] + n_tie or (norm >= st[2] - n_tie and _precedes(x, y, z, st, 9)):
            st[2] = norm
            _store_key(x, y, z, st, 9)
            held |= 2
        if norm < st[3] - n_tie or (norm <= st[3] + n_tie and _precedes(x, y, z, st, 12)):
            st[3] = norm
            _store_key(x, y, z, st, 12)
            held |= 4
        if pars[5] > 0.0:
            held |= 8
    # g(t) = |f0 + t f1|^2 - W^2, convex: the largest t in [t_from, t_to] with g >= 0
    qa = f1[0] * f1[0] + f1[1] * f1[1] + f1[2] * f1[2]
    qb = 2.0 * (f0[0] * f1[0] + f0[1] * f1[1] + f0[2] * f1[2])
    qc = f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2] - weight * weight
    gtol = 2.0 * FORCE_RTOL * weight * weight
    g_to = (qa * t_to + qb) * t_to + qc
    if g_to >= -gtol:
        cand = t_to
        exact = g_to <= gtol
    else:
        g_from = (qa * t_from + qb) * t_from + qc
        if g_from < -gtol:
            return held
        exact = True
        if g_from <= gtol:
            cand = t_from
        else:  # g(t_from) > 0 > g(t_to): the smaller root, in the stable form, s from t_from
            big_b = 2.0 * qa * t_from + qb  # < 0: g decreases there
            disc = max(big_b * big_b - 4.0 * qa * g_from, 0.0)
            den = -big_b + np.sqrt(disc)
            s = 2.0 * g_from / den if den > 0.0 else 0.0
            cand = min(max(t_from + s, t_from), t_to)
    take = cand > st[0] + t_tie
    if not take and cand >= st[0] - t_tie:  # tied: an exact witness first, then the key
        if exact != (st[1] == 1.0):
            take = exact
        else:
            take = _precedes(
                f0[0] + cand * f1[0], f0[1] + cand * f1[1], f0[2] + cand * f1[2], st, 6
            )
    if take:
        st[0] = cand
        st[1] = 1.0 if exact else 0.0
        _store_key(f0[0] + cand * f1[0], f0[1] + cand * f1[1], f0[2] + cand * f1[2], st, 6)
        held |= 1
    return held


@njit
def _record(held, b, bits, mats, basic, rest, lower, upper, slope, lines, st):
    """Store the vertex ``(b, bits)`` as the one behind each score it now holds, and (bit 8,
    when emitting) as the next vertex of ``P(t_at)`` in ``lines[3:]``."""
    for q in range(3):
        if (held >> q) & 1:
            _line(b, bits, mats, basic, rest, lower, upper, slope, lines[q, 0], lines[q, 1])
    if held & 8:
        row = 3 + int(st[5])
        if row < lines.shape[0]:
            _line(b, bits, mats, basic, rest, lower, upper, slope, lines[row, 0], lines[row, 1])
        st[5] += 1.0


@njit
def _seen_slot(keys, used, x, y, z):
    """The slot of force point ``(x, y, z)`` in the open-addressing set ``keys, used`` (linear
    probing; the number of slots is a power of two, at most half of them used): where it is, or
    the free slot where it would go.  (An array set rather than a typed dictionary: numba
    compiles a dictionary with tuple keys for seconds, this in a fraction of one.)"""
    mask = keys.shape[0] - 1
    h = (x * 73856093) ^ (y * 19349663) ^ (z * 83492791)  # wraps around: any int64 will do
    slot = h & mask
    while used[slot] and not (keys[slot, 0] == x and keys[slot, 1] == y and keys[slot, 2] == z):
        slot = (slot + 1) & mask
    return slot


@njit
def _seen_add(keys, used, count, x, y, z):
    """Add force point ``(x, y, z)`` to the set (``count[0]`` its size); :func:`_seen_room`
    has made room for it."""
    slot = _seen_slot(keys, used, x, y, z)
    if not used[slot]:
        keys[slot, 0] = x
        keys[slot, 1] = y
        keys[slot, 2] = z
        used[slot] = True
        count[0] += 1


@njit
def _seen_room(keys, used, count, more):
    """The set ``keys, used`` with room for ``more`` points (at most half the slots used): the
    same arrays, or a larger copy.  Called once per basis with a bound on the points it can
    add, so that the walk's inner loops never replace the arrays."""
    slots = keys.shape[0]
    while 2 * (count[0] + more) > slots:
        slots *= 2
    if slots == keys.shape[0]:
        return keys, used
    grown_keys = np.zeros((slots, 3), dtype=np.int64)
    grown_used = np.zeros(slots, dtype=np.bool_)
    for old in range(keys.shape[0]):
        if used[old]:
            new = _seen_slot(grown_keys, grown_used, keys[old, 0], keys[old, 1], keys[old, 2])
            for c in range(3):
                grown_keys[new, c] = keys[old, c]
            grown_used[new] = True
    return grown_keys, grown_used


@njit
def _largest_reach(f0, f1, weight, tmin, tmax):
    """An upper bound on the largest ``t`` in ``[tmin, tmax]`` with ``|f0 + t f1| >= W``
    (``-inf``: none): ``tmax`` when it holds there, else just above the smaller root of the
    convex ``|f|^2 - W^2``."""
    x = f0[0] + tmax * f1[0]
    y = f0[1] + tmax * f1[1]
    z = f0[2] + tmax * f1[2]
    if np.sqrt(x * x + y * y + z * z) >= weight * (1.0 - FORCE_RTOL):
        return tmax
    qa = f1[0] * f1[0] + f1[1] * f1[1] + f1[2] * f1[2]
    qb = 2.0 * (f0[0] * f1[0] + f0[1] * f1[1] + f0[2] * f1[2])
    qc = f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2] - weight * weight
    g_min = (qa * tmin + qb) * tmin + qc
    if g_min < -2.0 * FORCE_RTOL * weight * weight:
        return -np.inf
    big_b = 2.0 * qa * tmin + qb
    disc = max(big_b * big_b - 4.0 * qa * g_min, 0.0)
    den = -big_b + np.sqrt(disc)
    if den <= 0.0:
        return tmax
    return min(tmin + 2.0 * max(g_min, 0.0) / den * (1.0 + SOLVED_RTOL) + ROUND_OFF_RTOL, tmax)


@njit
def _visit_free(
    b, bits, free, nfree, ub0, ub1, f0, f1, mats, gains, d0, d1, basic, rest, lower, upper,
    slope, pars, st, lines, keys, used, count, fitc, fitcen,
):  # fmt: skip
    """Visit a cell's vertex with every bound combination of the rotors without force gain,
    unless even the widest interval ``[tmin, tmax]`` could not improve on what is known (the
    force does not depend on those rotors); when emitting, unless its force point was already
    emitted (the set ``keys, used, count``, :func:`_seen_add`; one point added at most), and
    only until one combination is valid."""
    t_at = pars[3]
    x = f0[0] + t_at * f1[0]
    y = f0[1] + t_at * f1[1]
    z = f0[2] + t_at * f1[2]
    norm = np.sqrt(x * x + y * y + z * z)
    kx = ky = kz = 0
    if pars[5] > 0.0:
        q = pars[6]
        kx, ky, kz = int(np.round(x / q)), int(np.round(y / q)), int(np.round(z / q))
        if used[_seen_slot(keys, used, kx, ky, kz)]:
            return
        if fitc[0, 0] < 0.0:  # the zonotope of this basis, once
            _fit_prepare(
                b, free, nfree, mats, d0, d1, basic, lower, upper, slope, t_at, fitc, fitcen
            )
        fit = _fit_test(ub0, ub1, t_at, fitc, fitcen)
        if fit == 1:  # some values of the free rotors keep the basic ones in bounds
            row = 3 + int(st[5])
            if row < lines.shape[0]:
                u0 = lines[row, 0]
                _line(b, bits, mats, basic, rest, lower, upper, slope, u0, lines[row, 1])
                for q in range(nfree):  # mid-range: not at a bound (they move no force)
                    i = rest[b, free[q]]
                    u0[i] = 0.5 * (lower[i] + upper[i])
                    lines[row, 1, i] = 0.0
                for a in range(basic.shape[1]):
                    acc = 0.0
                    for j in range(rest.shape[1]):
                        acc -= mats[b, a, j] * u0[rest[b, j]]
                    u0[basic[b, a]] = acc
            st[5] += 1.0
            _seen_add(keys, used, count, kx, ky, kz)
            return
        if fit == 0:
            return
    if st[3] + pars[8] < norm < st[2] - pars[8] and pars[5] == 0.0:
        reach = _largest_reach(f0, f1, pars[2], pars[0], pars[1])
        if reach < st[0] - pars[7]:
            return
    w0 = ub0.copy()
    w1 = ub1.copy()
    g0 = f0.copy()
    g1 = f1.copy()
    for combo in range(1 << nfree):
        if combo > 0:  # Gray code: one rotor moves
            q = 0
            while not (combo >> q) & 1:
                q += 1
            j = free[q]
            sign = 1.0 if bits[j] == 0 else -1.0
            bits[j] = 1 - bits[j]
            _add(b, j, sign, mats, gains, d0, d1, w0, w1, g0, g1)
        held = _visit(b, w0, w1, g0, g1, basic, lower, upper, slope, pars, st)
        if held:
            _record(held, b, bits, mats, basic, rest, lower, upper, slope, lines, st)
        if held & 8:
            _seen_add(keys, used, count, kx, ky, kz)
            break  # emitting: one input per force point is enough (these rotors move none)
    for q in range(nfree):
        bits[free[q]] = 0


@njit
def _fit_prepare(b, free, nfree, mats, d0, d1, basic, lower, upper, slope, t, fitc, fitcen):
    """The zonotope of basis ``b`` for :func:`_fit_test`, the same for all its cells.

    With the free rotors (no force gain) at their lower bounds the basic ones are
    ``v = ub0 + t ub1``; moving free rotor ``j`` up by ``s_j in [0, w_j]`` changes them by
    ``-M_j s_j``.  Some values keep the basic rotors within their bounds iff the zonotope
    ``{M s}`` meets the box ``[v - hi_B, v - lo_B]``, i.e. iff 0 lies in the zonotope with the
    box's and the free rotors' half-generators and centre ``fitcen - v``.  A full-dimensional
    zonotope contains a point iff no facet normal (cross product of two generators) separates
    it: ``fitc[1 + q] = (n_q, reach_q)``, ``fitc[0] = (count, 1 if full-dimensional, tol)``."""
    r = basic.shape[1]
    fitc[0, 0] = 0.0
    fitc[0, 1] = 0.0
    if r != 3:
        return
    m = nfree + 3
    gens = np.zeros((m, 3))
    for a in range(3):
        i = basic[b, a]
        gens[a, a] = 0.5 * ((upper[i] - slope[i] * t) - (lower[i] + slope[i] * t))
        fitcen[a] = 0.5 * (upper[i] + lower[i])
    for q in range(nfree):
        j = free[q]
        w = d0[j] + t * d1[j]
        for a in range(3):
            gens[3 + q, a] = 0.5 * mats[b, a, j] * w
            fitcen[a] += 0.5 * mats[b, a, j] * w
    scale = 0.0
    for g in range(m):
        for a in range(3):
            scale = max(scale, abs(gens[g, a]))
    for a in range(3):
        scale = max(scale, abs(fitcen[a]))
    tol = WALK_FEASIBILITY_RTOL * max(scale, WALK_SCALE_FLOOR)
    fitc[0, 2] = tol
    count = 0
    for g in range(m):
        for h in range(g + 1, m):
            nx = gens[g, 1] * gens[h, 2] - gens[g, 2] * gens[h, 1]
            ny = gens[g, 2] * gens[h, 0] - gens[g, 0] * gens[h, 2]
            nz = gens[g, 0] * gens[h, 1] - gens[g, 1] * gens[h, 0]
            nn = np.sqrt(nx * nx + ny * ny + nz * nz)
            if nn <= ROUND_OFF_RTOL * scale * scale or 1 + count >= fitc.shape[0]:
                continue
            nx, ny, nz = nx / nn, ny / nn, nz / nn
            reach = 0.0
            for e in range(m):
                reach += abs(nx * gens[e, 0] + ny * gens[e, 1] + nz * gens[e, 2])
            count += 1
            fitc[count, 0] = nx
            fitc[count, 1] = ny
            fitc[count, 2] = nz
            fitc[count, 3] = reach
    fitc[0, 0] = count
    full = gens[0, 0] > tol and gens[1, 1] > tol and gens[2, 2] > tol  # the box spans R^3
    for g in range(m):
        if full:
            break
        for h in range(g + 1, m):
            if full:
                break
            for e in range(h + 1, m):
                det = (
                    gens[g, 0] * (gens[h, 1] * gens[e, 2] - gens[h, 2] * gens[e, 1])
                    - gens[g, 1] * (gens[h, 0] * gens[e, 2] - gens[h, 2] * gens[e, 0])
                    + gens[g, 2] * (gens[h, 0] * gens[e, 1] - gens[h, 1] * gens[e, 0])
                )
                if abs(det) > ROUND_OFF_RTOL * scale * scale * scale:
                    full = True
                    break
    fitc[0, 1] = 1.0 if full else 0.0


@njit
def _fit_test(ub0, ub1, t, fitc, fitcen):
    """Whether the free rotors can keep the basic ones within their bounds (see
    :func:`_fit_prepare`): 1 yes, 0 no, -1 undecided (a flat zonotope, or not a 3-rotor
    basis)."""
    count = int(fitc[0, 0])
    if count == 0 or fitc[0, 1] == 0.0:
        return -1
    tol = fitc[0, 2]
    c0 = fitcen[0] - (ub0[0] + t * ub1[0])
    c1 = fitcen[1] - (ub0[1] + t * ub1[1])
    c2 = fitcen[2] - (ub0[2] + t * ub1[2])
    for q in range(1, count + 1):
        if abs(fitc[q, 0] * c0 + fitc[q, 1] * c1 + fitc[q, 2] * c2) > fitc[q, 3] + tol:
            return 0
    return 1


@njit
def _edge_patterns(dx, dy, dz, nlive, live, unit, on_edge, angles, group, done):
    """The planes through the edge ``d`` of one basis's arrangement, in angular order around it.

    Fills ``on_edge[:m]`` (live indices sorted by the angle of their line in the tangent plane),
    ``group[:m]`` (planes of one angle share a group: they are crossed together) and returns
    ``(m, groups, t1, t2)``: ``t1, t2`` span the tangent plane.  Marks in ``done`` the live
    pairs whose edge is this one, so that it is walked once."""
    m = 0
    for x in range(nlive):
        j = live[x]
        if abs(dx * unit[j, 0] + dy * unit[j, 1] + dz * unit[j, 2]) <= PLANE_TOL:
            on_edge[m] = x
            m += 1
    ax, ay, az = (1.0, 0.0, 0.0) if abs(dx) < 0.9 else (0.0, 1.0, 0.0)
    ad = ax * dx + ay * dy + az * dz
    t1x, t1y, t1z = ax - ad * dx, ay - ad * dy, az - ad * dz
    tn = np.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
    t1x, t1y, t1z = t1x / tn, t1y / tn, t1z / tn
    t2x = dy * t1z - dz * t1y
    t2y = dz * t1x - dx * t1z
    t2z = dx * t1y - dy * t1x
    for e in range(m):  # the line of each plane in the tangent plane: its angle in [0, pi)
        j = live[on_edge[e]]
        n1 = t1x * unit[j, 0] + t1y * unit[j, 1] + t1z * unit[j, 2]
        n2 = t2x * unit[j, 0] + t2y * unit[j, 1] + t2z * unit[j, 2]
        ang = np.arctan2(n2, n1) + 0.5 * np.pi
        while ang >= np.pi:
            ang -= np.pi
        while ang < 0.0:
            ang += np.pi
        angles[e] = ang
    for e in range(1, m):  # insertion sort by angle (m is small)
        a = angles[e]
        x = on_edge[e]
        f = e - 1
        while f >= 0 and angles[f] > a:
            angles[f + 1] = angles[f]
            on_edge[f + 1] = on_edge[f]
            f -= 1
        angles[f + 1] = a
        on_edge[f + 1] = x
    groups = 0
    for e in range(m):
        if e > 0 and angles[e] - angles[e - 1] > ROUND_OFF_RTOL:
            groups += 1
        group[e] = groups
    groups = groups + 1 if m else 0
    if m and groups > 1 and angles[m - 1] - angles[0] > np.pi - ROUND_OFF_RTOL:
        for e in range(m):  # the last angle is the first one, across pi
            if group[e] == groups - 1:
                group[e] = 0
        groups -= 1
    for e in range(m):
        for f in range(e + 1, m):
            p = live[on_edge[e]]
            q = live[on_edge[f]]
            cx = unit[p, 1] * unit[q, 2] - unit[p, 2] * unit[q, 1]
            cy = unit[p, 2] * unit[q, 0] - unit[p, 0] * unit[q, 2]
            cz = unit[p, 0] * unit[q, 1] - unit[p, 1] * unit[q, 0]
            cn = np.sqrt(cx * cx + cy * cy + cz * cz)
            if cn > PLANE_TOL and abs(cx * dx + cy * dy + cz * dz) >= cn * (1.0 - ROUND_OFF_RTOL):
                done[min(on_edge[e], on_edge[f]), max(on_edge[e], on_edge[f])] = True
    return m, groups, t1x, t1y, t1z, t2x, t2y, t2z


@njit
def _scales(lower, upper, gains):
    """The largest input bound [N] and the largest force gain of any basis."""
    scale = 0.0
    for i in range(lower.shape[0]):
        scale = max(scale, abs(lower[i]), abs(upper[i]))
    gscale = 0.0
    for b in range(gains.shape[0]):
        for c in range(3):
            for j in range(gains.shape[2]):
                gscale = max(gscale, abs(gains[b, c, j]))
    return scale, gscale


@njit
def _basis_order(gains):
    """The force gain ``|g_j|`` of every non-basic rotor, which of them move the force, and the
    order of the bases: those whose rotors all move the force first (they set the bound that
    lets the others be skipped, see :func:`_visit_free`)."""
    nb = gains.shape[0]
    k = gains.shape[2]
    gnorm = np.sqrt(gains[:, 0, :] ** 2 + gains[:, 1, :] ** 2 + gains[:, 2, :] ** 2)
    moves = np.empty((nb, k), dtype=np.bool_)
    clean = np.empty(nb, dtype=np.bool_)
    for b in range(nb):
        gmax = 0.0
        for j in range(k):
            gmax = max(gmax, gnorm[b, j])
        clean[b] = True
        for j in range(k):
            moves[b, j] = gnorm[b, j] > GAIN_ZERO_RTOL * gmax and gnorm[b, j] > 0.0
            clean[b] = clean[b] and moves[b, j]
    order = np.concatenate((np.nonzero(clean)[0], np.nonzero(~clean)[0]))
    return gnorm, moves, order


@njit
def _start_basis(
    b, mats, gains, rest, lower, upper, slope, gnorm, moves, unit, live, free, ub0, ub1, f0, f1,
    d0, d1, bits,
):  # fmt: skip
    """Basis ``b`` with every non-basic rotor at its lower bound: the basic inputs ``ub0, ub1``,
    the force ``f0, f1``, each rotor's move to its upper bound ``d0, d1``, the unit gains of the
    rotors that move the force (``live``) and the others (``free``).  Returns their counts."""
    r = ub0.shape[0]
    k = rest.shape[1]
    nlive = 0
    nfree = 0
    for j in range(k):
        if moves[b, j]:
            for c in range(3):
                unit[j, c] = gains[b, c, j] / gnorm[b, j]
            live[nlive] = j
            nlive += 1
        else:
            free[nfree] = j
            nfree += 1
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
    for j in range(k):
        i = rest[b, j]
        d0[j] = upper[i] - lower[i]
        d1[j] = -2.0 * slope[i]
        bits[j] = 0
    return nlive, nfree


@njit
def _walk_every_pattern(
    b, mats, gains, d0, d1, ub0, ub1, f0, f1, bits, basic, rest, lower, upper, slope, pars, st,
    lines,
):  # fmt: skip
    """Every bound pattern of basis ``b``, in Gray-code order (one rotor moves per step)."""
    k = rest.shape[1]
    for g in range(1 << k):
        if g > 0:
            q = 0
            while not (g >> q) & 1:
                q += 1
            sign = 1.0 if bits[q] == 0 else -1.0
            bits[q] = 1 - bits[q]
            _add(b, q, sign, mats, gains, d0, d1, ub0, ub1, f0, f1)
        held = _visit(b, ub0, ub1, f0, f1, basic, lower, upper, slope, pars, st)
        if held:
            _record(held, b, bits, mats, basic, rest, lower, upper, slope, lines, st)
    for q in range(k):
        bits[q] = 0


@njit
def _one_plane(nlive, live, unit):
    """Whether the live rotors' planes ``d . g_j = 0`` are all one plane (no edge)."""
    for x in range(nlive):
        for y in range(x + 1, nlive):
            p = live[x]
            q = live[y]
            cx = unit[p, 1] * unit[q, 2] - unit[p, 2] * unit[q, 1]
            cy = unit[p, 2] * unit[q, 0] - unit[p, 0] * unit[q, 2]
            cz = unit[p, 0] * unit[q, 1] - unit[p, 1] * unit[q, 0]
            if np.sqrt(cx * cx + cy * cy + cz * cz) > PLANE_TOL:
                return False
    return True


@njit
def _records(lower, upper, gains, tmin, tmax, weight, t_at, out, lines):
    """The walk's parameters ``pars = (tmin, tmax, W, t_at, feasibility tolerance, emitting,
    quantum, t tie, norm tie)`` and its running records ``st`` (see :func:`_visit`)."""
    scale, gscale = _scales(lower, upper, gains)
    scale = max(scale, WALK_SCALE_FLOOR)
    emit = 1.0 if lines.shape[0] > 3 else 0.0
    quantum = WALK_QUANTUM_RTOL * scale * max(gscale, WALK_SCALE_FLOOR)  # force points (emitting)
    ties = (WALK_TIE_RTOL * scale, WALK_TIE_RTOL * scale * max(gscale, WALK_SCALE_FLOOR))
    pars = np.array(
        [tmin, tmax, weight, t_at, WALK_FEASIBILITY_RTOL * scale, emit, quantum, ties[0], ties[1]]
    )
    st = np.full(15, -np.inf)  # records (see _visit), then the keys of their vertices
    st[1], st[3], st[4], st[5] = 0.0, np.inf, 0.0, 0.0
    out[5] = 0.0
    return pars, st


@njit
def _report(st, out):
    """The records into ``out`` (see :func:`walk`)."""
    out[0] = st[0]
    out[1] = st[1]
    out[2] = st[2]
    out[3] = st[3]
    out[4] = st[4]
    out[6] = st[5]


@njit(cache=True)
def _walk_patterns(
    mats, gains, basic, rest, lower, upper, slope, tmin, tmax, weight, t_at, out, lines
):
    """:func:`walk` over every bound pattern of each basis, in Gray-code order (bases with at
    most ``gray_max`` non-basic rotors)."""
    r = basic.shape[1]
    k = rest.shape[1]
    pars, st = _records(lower, upper, gains, tmin, tmax, weight, t_at, out, lines)
    ub0, ub1 = np.zeros(r), np.zeros(r)
    f0, f1 = np.zeros(3), np.zeros(3)
    d0 = np.zeros(k)
    d1 = np.zeros(k)
    unit = np.zeros((k, 3))
    live = np.zeros(k, dtype=np.int64)
    free = np.zeros(k, dtype=np.int64)
    bits = np.zeros(k, dtype=np.int8)
    gnorm, moves, order = _basis_order(gains)
    for b in order:
        _, nfree = _start_basis(
            b, mats, gains, rest, lower, upper, slope, gnorm, moves, unit, live, free, ub0, ub1,
            f0, f1, d0, d1, bits,
        )  # fmt: skip
        if nfree > MAX_FREE:
            out[5] = 1.0
        _walk_every_pattern(
            b, mats, gains, d0, d1, ub0, ub1, f0, f1, bits, basic, rest, lower, upper, slope,
            pars, st, lines,
        )  # fmt: skip
    _report(st, out)


@njit(cache=True)
def _walk_cells(
    mats, gains, basic, rest, lower, upper, slope, tmin, tmax, weight, t_at, out, lines
):
    """:func:`walk` over the cells of each basis's arrangement (bases with more than
    ``gray_max`` non-basic rotors).

    Around an edge the cells are walked in angular order, so that one step crosses one line
    (one group of planes): one rotor (or a few) moves per vertex, as in a Gray code.

    The per-basis setup and the Gray-code walk are helpers; the loop over the edges and cells
    stays in this one function: moved into compiled helpers (with their ~45 work arrays passed
    as tuples, since Python packs calls of more than 30 arguments) it ran 10-15 % slower on
    the cell walk (``process_time`` of 12- and 18-rotor rings, best of 15).
    """
    r = basic.shape[1]
    k = rest.shape[1]
    pars, st = _records(lower, upper, gains, tmin, tmax, weight, t_at, out, lines)
    emit = pars[5]
    keys = np.zeros((SEEN_SLOTS, 3), dtype=np.int64)  # the force points emitted, quantised
    used = np.zeros(SEEN_SLOTS, dtype=np.bool_)
    count = np.zeros(1, dtype=np.int64)
    fitc = np.zeros((1 + (MAX_FREE + 3) * (MAX_FREE + 2) // 2, 4))  # per basis: _fit_prepare
    fitcen = np.zeros(3)
    ub0, ub1, v0, v1 = np.zeros(r), np.zeros(r), np.zeros(r), np.zeros(r)
    f0, f1, h0, h1 = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)
    d0 = np.zeros(k)
    d1 = np.zeros(k)
    unit = np.zeros((k, 3))
    live = np.zeros(k, dtype=np.int64)
    free = np.zeros(k, dtype=np.int64)
    bits = np.zeros(k, dtype=np.int8)
    on_edge = np.zeros(k, dtype=np.int64)
    group = np.zeros(k, dtype=np.int64)
    angles = np.zeros(k)
    done = np.zeros((k, k), dtype=np.bool_)
    gnorm, moves, order = _basis_order(gains)
    for b in order:
        nlive, nfree = _start_basis(
            b, mats, gains, rest, lower, upper, slope, gnorm, moves, unit, live, free, ub0, ub1,
            f0, f1, d0, d1, bits,
        )  # fmt: skip
        if nfree > MAX_FREE:
            out[5] = 1.0
            nfree = MAX_FREE
        fitc[0, 0] = -1.0  # the free rotors' zonotope of this basis: not yet built
        if emit > 0.0:  # room for one point per cell it visits
            edges = max(nlive * (nlive - 1) // 2, 1)
            keys, used = _seen_room(keys, used, count, 1 + 2 * edges * max(2 * nlive, 1))
        if nlive == 0:  # no rotor moves the force: one cell
            _visit_free(
                b, bits, free, nfree, ub0, ub1, f0, f1, mats, gains, d0, d1, basic, rest,
                lower, upper, slope, pars, st, lines, keys, used, count, fitc, fitcen,
            )  # fmt: skip
            continue
        # the cells, edge by edge (kept in this function: see the docstring)
        for x in range(nlive):
            for y in range(nlive):
                done[x, y] = False
        # edges d = +-(g_p x g_q) of the arrangement; a single plane has none: then its two
        # sides are the cells (one pass with d = g_p, whose one group is that plane)
        single = _one_plane(nlive, live, unit)
        x = 0
        y = 0
        while True:
            if single:  # one edge: a direction in the plane
                if x > 0:
                    break
                x = 1
                p = live[0]
                ex, ey, ez = (1.0, 0.0, 0.0) if abs(unit[p, 0]) < 0.9 else (0.0, 1.0, 0.0)
                cx = unit[p, 1] * ez - unit[p, 2] * ey
                cy = unit[p, 2] * ex - unit[p, 0] * ez
                cz = unit[p, 0] * ey - unit[p, 1] * ex
            else:  # the next live pair (x, y) not yet walked
                y += 1
                if y >= nlive:
                    x += 1
                    y = x + 1
                if y >= nlive:
                    break
                if done[x, y]:
                    continue
                p = live[x]
                q = live[y]
                cx = unit[p, 1] * unit[q, 2] - unit[p, 2] * unit[q, 1]
                cy = unit[p, 2] * unit[q, 0] - unit[p, 0] * unit[q, 2]
                cz = unit[p, 0] * unit[q, 1] - unit[p, 1] * unit[q, 0]
            cn = np.sqrt(cx * cx + cy * cy + cz * cz)
            if cn <= PLANE_TOL:
                continue
            dx, dy, dz = cx / cn, cy / cn, cz / cn
            m, groups, t1x, t1y, t1z, t2x, t2y, t2z = _edge_patterns(
                dx, dy, dz, nlive, live, unit, on_edge, angles, group, done
            )
            # the first sector starts at the first line; its middle, counterclockwise
            nxt = angles[0] + np.pi
            for e in range(m):
                if group[e] != group[0]:
                    nxt = angles[e]
                    break
            phi = 0.5 * (angles[0] + nxt) if m else 0.0
            wx = np.cos(phi) * t1x + np.sin(phi) * t2x
            wy = np.cos(phi) * t1y + np.sin(phi) * t2y
            wz = np.cos(phi) * t1z + np.sin(phi) * t2z
            for si in range(2):
                sgn = 1.0 - 2.0 * si
                # the planes off the edge take the side of +-d, those through it that of w
                for a in range(r):
                    v0[a] = ub0[a]
                    v1[a] = ub1[a]
                for c in range(3):
                    h0[c] = f0[c]
                    h1[c] = f1[c]
                for xx in range(nlive):
                    j = live[xx]
                    bits[j] = 0
                    s = sgn * (dx * unit[j, 0] + dy * unit[j, 1] + dz * unit[j, 2])
                    if s > PLANE_TOL:
                        bits[j] = 1
                        _add(b, j, 1.0, mats, gains, d0, d1, v0, v1, h0, h1)
                for e in range(m):
                    j = live[on_edge[e]]
                    if wx * unit[j, 0] + wy * unit[j, 1] + wz * unit[j, 2] > 0.0:
                        bits[j] = 1
                        _add(b, j, 1.0, mats, gains, d0, d1, v0, v1, h0, h1)
                # 2 * groups sectors around the edge; each step crosses the next group's line
                nsec = 2 * groups if m else 1
                for sec in range(nsec):
                    if sec > 0:
                        g = sec % groups
                        for e in range(m):
                            if group[e] == g:
                                j = live[on_edge[e]]
                                sign = 1.0 if bits[j] == 0 else -1.0
                                bits[j] = 1 - bits[j]
                                _add(b, j, sign, mats, gains, d0, d1, v0, v1, h0, h1)
                    if nfree:
                        _visit_free(
                            b, bits, free, nfree, v0, v1, h0, h1, mats, gains, d0, d1, basic,
                            rest, lower, upper, slope, pars, st, lines, keys, used, count, fitc,
                            fitcen,
                        )  # fmt: skip
                    else:
                        held = _visit(b, v0, v1, h0, h1, basic, lower, upper, slope, pars, st)
                        if held:
                            _record(
                                held, b, bits, mats, basic, rest, lower, upper, slope, lines, st
                            )
        for xx in range(k):
            bits[xx] = 0
    _report(st, out)


def compiled_walk(cells: bool):
    """The compiled walk over the cells (``cells``) or over every bound pattern, compiled (or
    loaded from the cache) on first use for :data:`WALK_SIGNATURE` alone."""
    return compiled_once(_walk_cells if cells else _walk_patterns, WALK_SIGNATURE)


def walk(
    mats, gains, basic, rest, lower, upper, slope, tmin, tmax, weight, t_at, out, lines, gray_max
):
    """Walk the candidate vertices of every basis (see the module docstring).

    ``out[0]``: the largest ``t`` in ``[tmin, tmax]`` at which a vertex has ``|F1 u| >= W``
    (``-inf``: none), ``out[1] = 1`` when that vertex has ``|F1 u| = W`` there (it is a witness);
    ``out[2], out[3]``: the largest and smallest ``|F1 u|`` [N] over the walked vertices of
    ``P(t_at)`` (the largest is ``max |F1 u|`` over ``P(t_at)``, exactly); ``out[4]`` the
    vertices scored; ``out[5] = 1`` when a basis had more than ``MAX_FREE`` rotors without force
    gain (the walk is then incomplete).  ``lines[q] = (u0, u1)`` is the vertex behind
    ``out[0]``, ``out[2]``, ``out[3]`` for ``q = 0, 1, 2``; with more rows, ``lines[3:]``
    receives the walked vertices of ``P(t_at)`` (every vertex of the force polytope
    ``F1 P(t_at)`` is the image of one of them) and ``out[6]`` their count (which may exceed the
    rows given: then call again with enough).  Bases with at most ``gray_max``
    non-basic rotors walk every bound pattern instead (:data:`GRAY_MAX`; the tests set it to -1
    to check the cells against a brute force).  The two ways are two compiled functions
    (:func:`compiled_walk`), each compiled when first needed: with moment rank 3, vehicles of
    up to 12 rotors never need the cells.
    """
    compiled_walk(rest.shape[1] > gray_max)(
        mats, gains, basic, rest, lower, upper, slope, tmin, tmax, weight, t_at, out, lines
    )
