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
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hoverkit.alloc import compiled  # noqa: F401  (numba cache folder, before the decorators)

#: A non-basic rotor whose force gain is below this fraction of the basis's largest moves no
#: force: both of its bounds are tried.
GAIN_ZERO_RTOL = 1e-12
#: Unit vectors: ``|d . g| <= PLANE_TOL`` puts the edge ``d`` on the plane of ``g`` (the cells
#: around it are then found in its tangent plane); ``|g_i x g_j| <= PLANE_TOL`` is one plane.
PLANE_TOL = 1e-10
#: Rotors without force gain tried both ways, at most per basis (``2^MAX_FREE`` patterns); more
#: makes the walk report itself incomplete (``out[5] = 1``).
MAX_FREE = 12
#: Relative tolerance on ``|F1 u| >= W``: a vertex with ``|F1 u| >= W (1 - FORCE_RTOL)`` carries
#: the weight (the witness check allows 1e-7 N).
FORCE_RTOL = 1e-12


@njit(cache=True, inline="always")
def _add(b, j, sign, mats, gains, d0, d1, ub0, ub1, f0, f1):
    """Move non-basic rotor ``j`` of basis ``b`` from its lower to its upper bound (``sign`` 1)
    or back (``-1``): ``d0, d1`` are that move's constant and ``t`` parts."""
    for a in range(ub0.shape[0]):
        ub0[a] -= sign * mats[b, a, j] * d0[j]
        ub1[a] -= sign * mats[b, a, j] * d1[j]
    for c in range(3):
        f0[c] += sign * gains[b, c, j] * d0[j]
        f1[c] += sign * gains[b, c, j] * d1[j]


@njit(cache=True)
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


@njit(cache=True)
def _visit(b, bits, ub0, ub1, f0, f1, basic, rest, mats, lower, upper, slope, pars, st, lines):
    """Score one vertex: its ``t``-interval, the largest ``t`` in it with ``|F1 u| >= W``, and
    its force at ``t_at``.  ``pars = (tmin, tmax, W, t_at, feas_tol)``; ``st`` holds the running
    ``(best t, exact, max at t_at, min at t_at, vertices)``; ``lines`` the vertices behind them."""
    tmin, tmax, weight, t_at, feas_tol = pars[0], pars[1], pars[2], pars[3], pars[4]
    st[4] += 1.0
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
            # alpha + beta t >= 0
            if beta > 1e-12:
                t_from = max(t_from, -alpha / beta)
            elif beta < -1e-12:
                t_to = min(t_to, -alpha / beta)
            elif alpha < -feas_tol:
                return
    if t_from > t_to + 1e-12:
        return
    if t_from > t_to:
        t_to = t_from
    if t_from - 1e-12 <= t_at and t_at <= t_to + 1e-12:
        x = f0[0] + t_at * f1[0]
        y = f0[1] + t_at * f1[1]
        z = f0[2] + t_at * f1[2]
        norm = np.sqrt(x * x + y * y + z * z)
        if norm > st[2]:
            st[2] = norm
            _line(b, bits, mats, basic, rest, lower, upper, slope, lines[1, 0], lines[1, 1])
        if norm < st[3]:
            st[3] = norm
            _line(b, bits, mats, basic, rest, lower, upper, slope, lines[2, 0], lines[2, 1])
    # g(t) = |f0 + t f1|^2 - W^2, convex: the largest t in [t_from, t_to] with g >= 0
    qa = f1[0] * f1[0] + f1[1] * f1[1] + f1[2] * f1[2]
    qb = 2.0 * (f0[0] * f1[0] + f0[1] * f1[1] + f0[2] * f1[2])
    qc = f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2] - weight * weight
    gtol = 2.0 * FORCE_RTOL * weight * weight
    g_to = (qa * t_to + qb) * t_to + qc
    exact = False
    if g_to >= -gtol:
        cand = t_to
        exact = g_to <= gtol
    else:
        g_from = (qa * t_from + qb) * t_from + qc
        if g_from < -gtol:
            return
        exact = True
        if g_from <= gtol:
            cand = t_from
        else:  # g(t_from) > 0 > g(t_to): the smaller root, in the stable form, s from t_from
            big_b = 2.0 * qa * t_from + qb  # < 0: g decreases there
            disc = max(big_b * big_b - 4.0 * qa * g_from, 0.0)
            den = -big_b + np.sqrt(disc)
            s = 2.0 * g_from / den if den > 0.0 else 0.0
            cand = min(max(t_from + s, t_from), t_to)
    if cand > st[0] or (cand == st[0] and exact and st[1] == 0.0):
        st[0] = cand
        st[1] = 1.0 if exact else 0.0
        _line(b, bits, mats, basic, rest, lower, upper, slope, lines[0, 0], lines[0, 1])


@njit(cache=True)
def _largest_reach(f0, f1, weight, tmin, tmax):
    """The largest ``t`` in ``[tmin, tmax]`` with ``|f0 + t f1| >= W`` when ``|f(tmax)| < W``
    (``-inf``: none): below the smaller root of the convex ``|f|^2 - W^2``."""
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
    return min(tmin + 2.0 * max(g_min, 0.0) / den * (1.0 + 1e-9) + 1e-12, tmax)


@njit(cache=True)
def _visit_free(
    b, bits, free, nfree, ub0, ub1, f0, f1, mats, gains, d0, d1, basic, rest, lower, upper,
    slope, pars, st, lines,
):  # fmt: skip
    """Visit a cell's vertex with every bound combination of the rotors without force gain."""
    if nfree == 0:
        _visit(b, bits, ub0, ub1, f0, f1, basic, rest, mats, lower, upper, slope, pars, st, lines)
        return
    # the force does not depend on the free rotors: skip them all when even the best interval
    # [tmin, tmax] could not beat what is known
    tmin, tmax, weight, t_at = pars[0], pars[1], pars[2], pars[3]
    x = f0[0] + t_at * f1[0]
    y = f0[1] + t_at * f1[1]
    z = f0[2] + t_at * f1[2]
    norm = np.sqrt(x * x + y * y + z * z)
    if st[3] <= norm <= st[2]:
        x = f0[0] + tmax * f1[0]
        y = f0[1] + tmax * f1[1]
        z = f0[2] + tmax * f1[2]
        if np.sqrt(x * x + y * y + z * z) >= weight * (1.0 - FORCE_RTOL):
            reach = tmax
        else:  # the largest t <= tmax with |f| >= W is below the root, which a visit finds
            reach = _largest_reach(f0, f1, weight, tmin, tmax)
        if reach < st[0] or (reach == st[0] and st[1] == 1.0):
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
        _visit(b, bits, w0, w1, g0, g1, basic, rest, mats, lower, upper, slope, pars, st, lines)
    for q in range(nfree):
        bits[free[q]] = 0


@njit(cache=True)
def walk(mats, gains, basic, rest, lower, upper, slope, tmin, tmax, weight, t_at, out, lines):
    """Walk the candidate vertices of every basis (see the module docstring).

    ``out[0]``: the largest ``t`` in ``[tmin, tmax]`` at which a vertex has ``|F1 u| >= W``
    (``-inf``: none), ``out[1] = 1`` when that vertex has ``|F1 u| = W`` there (it is a witness);
    ``out[2], out[3]``: the largest and smallest ``|F1 u|`` [N] over the walked vertices of
    ``P(t_at)`` (the largest is ``max |F1 u|`` over ``P(t_at)``, exactly); ``out[4]`` the
    vertices scored; ``out[5] = 1`` when a basis had more than ``MAX_FREE`` rotors without force
    gain (the walk is then incomplete).  ``lines[q] = (u0, u1)`` is the vertex behind
    ``out[0]``, ``out[2]``, ``out[3]`` for ``q = 0, 1, 2``.
    """
    nb = basic.shape[0]
    r = basic.shape[1]
    k = rest.shape[1]
    scale = 0.0
    for i in range(lower.shape[0]):
        scale = max(scale, abs(lower[i]), abs(upper[i]))
    pars = np.array([tmin, tmax, weight, t_at, 1e-10 * max(scale, 1e-300)])
    st = np.array([-np.inf, 0.0, -np.inf, np.inf, 0.0])
    out[5] = 0.0
    ub0 = np.zeros(r)
    ub1 = np.zeros(r)
    f0 = np.zeros(3)
    f1 = np.zeros(3)
    v0 = np.zeros(r)
    v1 = np.zeros(r)
    h0 = np.zeros(3)
    h1 = np.zeros(3)
    c0 = np.zeros(r)
    c1 = np.zeros(r)
    e0 = np.zeros(3)
    e1f = np.zeros(3)
    d0 = np.zeros(k)
    d1 = np.zeros(k)
    unit = np.zeros((k, 3))
    live = np.zeros(k, dtype=np.int64)
    free = np.zeros(k, dtype=np.int64)
    bits = np.zeros(k, dtype=np.int8)
    on_edge = np.zeros(k, dtype=np.int64)
    angles = np.zeros(k)
    done = np.zeros((k, k), dtype=np.bool_)
    for b_pass in range(2 * nb):  # bases whose rotors all move the force first: they set the
        b = b_pass % nb  # bound that lets the others be skipped (see _visit_free)
        gmax = 0.0
        for j in range(k):
            gmax = max(
                gmax, np.sqrt(gains[b, 0, j] ** 2 + gains[b, 1, j] ** 2 + gains[b, 2, j] ** 2)
            )
        nfree = 0
        for j in range(k):
            norm = np.sqrt(gains[b, 0, j] ** 2 + gains[b, 1, j] ** 2 + gains[b, 2, j] ** 2)
            if not (norm > GAIN_ZERO_RTOL * gmax and norm > 0.0):
                nfree += 1
        if (nfree == 0) != (b_pass < nb):
            continue
        # every non-basic rotor at its lower bound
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
        nlive = 0
        nfree = 0
        for j in range(k):
            norm = np.sqrt(gains[b, 0, j] ** 2 + gains[b, 1, j] ** 2 + gains[b, 2, j] ** 2)
            if norm > GAIN_ZERO_RTOL * gmax and norm > 0.0:
                for c in range(3):
                    unit[j, c] = gains[b, c, j] / norm
                live[nlive] = j
                nlive += 1
            else:
                free[nfree] = j
                nfree += 1
        if nfree > MAX_FREE:
            out[5] = 1.0
            nfree = MAX_FREE
        if nlive == 0:  # no rotor moves the force: one cell
            _visit_free(
                b, bits, free, nfree, ub0, ub1, f0, f1, mats, gains, d0, d1, basic, rest,
                lower, upper, slope, pars, st, lines,
            )  # fmt: skip
            continue
        # edges of the arrangement: d = +-(g_p x g_q); none when every plane is the same one
        any_edge = False
        for x in range(nlive):
            for y in range(nlive):
                done[x, y] = False
        for x in range(nlive):
            for y in range(x + 1, nlive):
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
                any_edge = True
                dx, dy, dz = cx / cn, cy / cn, cz / cn
                _edge_cells(
                    b, dx, dy, dz, x, nlive, live, unit, bits, free, nfree, on_edge, angles,
                    done, ub0, ub1, f0, f1, v0, v1, h0, h1, c0, c1, e0, e1f, mats, gains, d0,
                    d1, basic, rest, lower, upper, slope, pars, st, lines,
                )  # fmt: skip
        if not any_edge:  # one plane (all gains parallel): the two half-spaces
            p = live[0]
            for sgn in (1.0, -1.0):
                _edge_cells(
                    b, sgn * unit[p, 0], sgn * unit[p, 1], sgn * unit[p, 2], -1, nlive, live,
                    unit, bits, free, nfree, on_edge, angles, done, ub0, ub1, f0, f1, v0, v1,
                    h0, h1, c0, c1, e0, e1f, mats, gains, d0, d1, basic, rest, lower, upper,
                    slope, pars, st, lines,
                )  # fmt: skip
    out[0] = st[0]
    out[1] = st[1]
    out[2] = st[2]
    out[3] = st[3]
    out[4] = st[4]


@njit(cache=True)
def _edge_cells(
    b, dx, dy, dz, first, nlive, live, unit, bits, free, nfree, on_edge, angles, done, ub0, ub1,
    f0, f1, v0, v1, h0, h1, c0, c1, e0, e1f, mats, gains, d0, d1, basic, rest, lower, upper,
    slope, pars, st, lines,
):  # fmt: skip
    """Visit the cells around the edge ``+-d`` of basis ``b``'s arrangement (``first >= 0``: the
    edge of live pair ``first, .``; both signs), or around the single direction ``d``
    (``first < 0``: the arrangement is one plane)."""
    nsign = 2 if first >= 0 else 1
    # the planes through the edge, and a basis of its tangent plane
    nk = 0
    for x in range(nlive):
        j = live[x]
        if abs(dx * unit[j, 0] + dy * unit[j, 1] + dz * unit[j, 2]) <= PLANE_TOL:
            on_edge[nk] = x
            nk += 1
    if abs(dx) < 0.9:
        ax, ay, az = 1.0, 0.0, 0.0
    else:
        ax, ay, az = 0.0, 1.0, 0.0
    # t1 = normalise(a - (a.d) d), t2 = d x t1
    ad = ax * dx + ay * dy + az * dz
    t1x, t1y, t1z = ax - ad * dx, ay - ad * dy, az - ad * dz
    tn = np.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
    t1x, t1y, t1z = t1x / tn, t1y / tn, t1z / tn
    t2x = dy * t1z - dz * t1y
    t2y = dz * t1x - dx * t1z
    t2z = dx * t1y - dy * t1x
    # each plane through the edge is a line in the tangent plane; its direction angle in [0, pi)
    for e in range(nk):
        j = live[on_edge[e]]
        n1 = t1x * unit[j, 0] + t1y * unit[j, 1] + t1z * unit[j, 2]
        n2 = t2x * unit[j, 0] + t2y * unit[j, 1] + t2z * unit[j, 2]
        ang = np.arctan2(n2, n1) + 0.5 * np.pi
        while ang >= np.pi:
            ang -= np.pi
        while ang < 0.0:
            ang += np.pi
        angles[e] = ang
    order = np.argsort(angles[:nk])
    # mark the live pairs whose edge is this one, so that it is walked once
    for e in range(nk):
        x = on_edge[e]
        for f in range(e + 1, nk):
            y = on_edge[f]
            p = live[x]
            q = live[y]
            cx = unit[p, 1] * unit[q, 2] - unit[p, 2] * unit[q, 1]
            cy = unit[p, 2] * unit[q, 0] - unit[p, 0] * unit[q, 2]
            cz = unit[p, 0] * unit[q, 1] - unit[p, 1] * unit[q, 0]
            cn = np.sqrt(cx * cx + cy * cy + cz * cz)
            if cn > PLANE_TOL and abs(cx * dx + cy * dy + cz * dz) >= cn * (1.0 - 1e-12):
                lo_i = min(x, y)
                hi_i = max(x, y)
                done[lo_i, hi_i] = True
    for sign_index in range(nsign):
        sgn = 1.0 - 2.0 * sign_index
        sx, sy, sz = sgn * dx, sgn * dy, sgn * dz
        # the pattern of the planes not through the edge
        for a in range(ub0.shape[0]):
            v0[a] = ub0[a]
            v1[a] = ub1[a]
        for c in range(3):
            h0[c] = f0[c]
            h1[c] = f1[c]
        for x in range(nlive):
            j = live[x]
            s = sx * unit[j, 0] + sy * unit[j, 1] + sz * unit[j, 2]
            if abs(s) > PLANE_TOL and s > 0.0:
                bits[j] = 1
                _add(b, j, 1.0, mats, gains, d0, d1, v0, v1, h0, h1)
            else:
                bits[j] = 0
        # the cells around the edge: one per sector between consecutive lines
        nsec = 2 * nk if nk > 0 else 1
        for sec in range(nsec):
            for a in range(ub0.shape[0]):
                c0[a] = v0[a]
                c1[a] = v1[a]
            for c in range(3):
                e0[c] = h0[c]
                e1f[c] = h1[c]
            if nk > 0:
                half = sec % nk
                lo_a = angles[order[half]]
                if half + 1 < nk:
                    hi_a = angles[order[half + 1]]
                else:
                    hi_a = angles[order[0]] + np.pi
                phi = 0.5 * (lo_a + hi_a) + (np.pi if sec >= nk else 0.0)
                # the tangent direction of this sector (the edge's sign flips its orientation)
                cph = np.cos(phi)
                sph = np.sin(phi)
                wx = cph * t1x + sph * t2x
                wy = cph * t1y + sph * t2y
                wz = cph * t1z + sph * t2z
                for e in range(nk):
                    j = live[on_edge[e]]
                    if wx * unit[j, 0] + wy * unit[j, 1] + wz * unit[j, 2] > 0.0:
                        bits[j] = 1
                        _add(b, j, 1.0, mats, gains, d0, d1, c0, c1, e0, e1f)
                    else:
                        bits[j] = 0
            _visit_free(
                b, bits, free, nfree, c0, c1, e0, e1f, mats, gains, d0, d1, basic, rest, lower,
                upper, slope, pars, st, lines,
            )  # fmt: skip
        for x in range(nlive):
            bits[live[x]] = 0
