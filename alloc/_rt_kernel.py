"""The compiled kernel of :class:`hoverkit.alloc.realtime.RealtimeAllocator` (numba, cached).

Imported only when the first allocator is built, so ``import hoverkit.alloc`` does not load
numba.  All state lives in one flat float64 buffer ``d`` laid out by :mod:`.realtime`; its header
holds the offsets and the working set as bit masks (floats holding small integers).  The kernel
allocates nothing: every vector is a slice of ``d`` addressed by index arithmetic.

The algorithm is the primal active-set method for ``min 1/2 u^T H u + f^T u``,
``lo <= u <= hi`` with ``H`` positive definite (Nocedal & Wright, Algorithm 16.3, specialised to
bounds): on the working set (inputs held at a bound) the free inputs solve
``H_FF u_F = -(f_F + H_FB u_B)`` through the precomputed inverse of ``H_FF``; a step that leaves
the box stops at the first bound and holds it; at a stationary point, the held bound with the
most negative multiplier is released; none negative means optimal.  Each iterate is feasible and
no worse than the last, so on the iteration cap the current iterate is the best one.

At the optimum the status says what the command achieves, with the words and the tolerance of
:func:`hoverkit.alloc.allocation.allocate`: ``UNREACHABLE`` when the wrench has a component
above the tolerance ``WTOL`` [N or N m] in the left null space of ``A`` (``NK`` orthonormal rows
``NL``, from the one rank rule), else ``SATURATED`` when the bounds keep the wrench out of reach
(the residual ``w - A u`` has a part above ``WTOL`` that the free rotors cannot make), else
``OK`` (:func:`_classify`).  It costs nothing when ``A`` has full rank and every movable rotor
is free (the all-free set ``FULLM`` spans the range of ``A``), else ``6 NK`` multiply-adds, plus
one 6 x 6 product with a precomputed projector when the residual exceeds ``WTOL``.
"""

from __future__ import annotations

import numpy as np
from numba import carray, float64, int64, njit, types
from numba.core.extending import intrinsic

from . import compiled  # noqa: F401  (numba cache folder, before the decorators)

# header slots
N, G, C0, HM, LO, HI, AM, INV = range(8)  # sizes and offsets of the data blocks
WS, U, X, R, F, ACH, UN = range(8, 15)
MAXIT, ITER, STATUS, DTOL, HSCALE, FREEM, LOWM, UPM = range(15, 23)  # settings, state, results
REFINE, IDX, SIZE = 23, 24, 25  # refine flag (ill-conditioned H), index scratch, len(d)
FASTM, KF, K0, FIXNZ = 26, 27, 28, 29  # the all-free shortcut; inputs held at a nonzero value
NL, NK, WTOL = 30, 31, 32  # left null space of A (offset, rows), wrench tolerance [N, N m]
PA, WV, PF = 33, 34, 35  # projector onto range(W A), weights W, projectors onto range(W A_F)
FULLM = 36  # the all-free set when its rotors span the range of A (then OK needs no test), or -1
HEADER = 40

OK, SATURATED, ITERATION_LIMIT, INVALID_INPUT, UNREACHABLE = 0, 1, 2, 3, 4
BAD_SHAPE = -1


@njit(cache=True)
def _classify(d, free, r0, r1, r2, r3, r4, r5):
    """``OK``, ``SATURATED`` or ``UNREACHABLE`` for the optimum with free set ``free`` and
    residual ``r = w - A u`` (module docstring).

    ``UNREACHABLE``: ``|N w| = |N r|`` above ``WTOL`` (``N`` the left null space of ``A``).  Else a
    residual within ``WTOL`` is ``OK``; a larger one is either the regularization's bias, which
    the free rotors can absorb (``W r`` in the range of ``W A_F``), or the bounds' doing: the
    part of ``W r`` in the range of ``W A`` but outside that of ``W A_F``, above ``WTOL``
    (unweighted), is ``SATURATED``.  At ``eps -> 0`` that part is the exact shortfall, since
    stationarity makes ``W r`` orthogonal to the range of ``W A_F``.
    """
    wtol = d[WTOL]
    nk = int(d[NK])
    if nk:
        onl = int(d[NL])
        for j in range(nk):
            b = onl + 6 * j
            # N w = N r, as N A = 0 (to rounding: 1e-16 of |A u|)
            q = d[b] * r0 + d[b + 1] * r1 + d[b + 2] * r2 + d[b + 3] * r3 + d[b + 4] * r4
            if abs(q + d[b + 5] * r5) > wtol:
                return UNREACHABLE
    if (
        abs(r0) <= wtol
        and abs(r1) <= wtol
        and abs(r2) <= wtol
        and abs(r3) <= wtol
        and abs(r4) <= wtol
        and abs(r5) <= wtol
    ):
        return OK
    ow = int(d[WV])
    s0 = d[ow] * r0
    s1 = d[ow + 1] * r1
    s2 = d[ow + 2] * r2
    s3 = d[ow + 3] * r3
    s4 = d[ow + 4] * r4
    s5 = d[ow + 5] * r5
    opa = int(d[PA])
    opf = int(d[PF]) + 36 * free
    for i in range(6):
        a = opa + 6 * i
        b = opf + 6 * i
        t = (
            (d[a] - d[b]) * s0
            + (d[a + 1] - d[b + 1]) * s1
            + (d[a + 2] - d[b + 2]) * s2
            + (d[a + 3] - d[b + 3]) * s3
            + (d[a + 4] - d[b + 4]) * s4
            + (d[a + 5] - d[b + 5]) * s5
        )
        if abs(t) > wtol * d[ow + i]:
            return SATURATED
    return OK


@njit(cache=True)
def _finish(d, n, w, status, iterations, valid, free, low, up):
    """Write ``A u``, ``w - A u``, the working set, the iteration count and the status.

    ``status`` ``OK`` (the optimum) becomes ``OK``, ``SATURATED`` or ``UNREACHABLE`` by the
    residual (module docstring).
    """
    ou = int(d[U])
    oa = int(d[AM])  # A stored rotor-major: A[r, i] at oa + 6 i + r
    ows = int(d[WS])
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    a4 = 0.0
    a5 = 0.0
    for i in range(n):
        ui = d[ou + i]
        b = oa + 6 * i
        a0 += d[b] * ui
        a1 += d[b + 1] * ui
        a2 += d[b + 2] * ui
        a3 += d[b + 3] * ui
        a4 += d[b + 4] * ui
        a5 += d[b + 5] * ui
        bit = 1 << i
        if free & bit:
            d[ows + i] = 0.0
        elif low & bit:
            d[ows + i] = -1.0
        elif up & bit:
            d[ows + i] = 1.0
        else:
            d[ows + i] = 2.0
    och = int(d[ACH])
    oun = int(d[UN])
    d[och] = a0
    d[och + 1] = a1
    d[och + 2] = a2
    d[och + 3] = a3
    d[och + 4] = a4
    d[och + 5] = a5
    if valid:
        r0 = w[0] - a0
        r1 = w[1] - a1
        r2 = w[2] - a2
        r3 = w[3] - a3
        r4 = w[4] - a4
        r5 = w[5] - a5
        d[oun] = r0
        d[oun + 1] = r1
        d[oun + 2] = r2
        d[oun + 3] = r3
        d[oun + 4] = r4
        d[oun + 5] = r5
        # nothing to test when A has full rank and the free rotors span its range: then the
        # optimum produces the wrench up to the regularization's bias
        if status == OK and (d[NK] != 0.0 or free != int(d[FULLM])):
            status = _classify(d, free, r0, r1, r2, r3, r4, r5)
    else:
        for r in range(6):
            d[oun + r] = 0.0
    d[FREEM] = free
    d[LOWM] = low
    d[UPM] = up
    d[ITER] = iterations
    d[STATUS] = status
    return status


@njit(cache=True)
def _core(w, d):
    if w.shape[0] != 6 or w.strides[0] != 8:
        return BAD_SHAPE
    n = int(d[N])
    free = int(d[FREEM])
    low = int(d[LOWM])
    up = int(d[UPM])
    w0 = w[0]
    w1 = w[1]
    w2 = w[2]
    w3 = w[3]
    w4 = w[4]
    w5 = w[5]
    if not np.isfinite(w0 + w1 + w2 + w3 + w4 + w5):
        return _finish(d, n, w, INVALID_INPUT, 0, False, free, low, up)
    ox = int(d[X])
    refine = d[REFINE] != 0.0
    if free == int(d[FASTM]) and not refine:
        # every movable input free: try x = K w + k0 (K = inv(H_FF) G_F, k0 = -inv(H_FF) c0_F)
        # first; inside the box it is the optimum (no bound held, so no multiplier to check)
        ok = int(d[KF])
        o0 = int(d[K0])
        olo = int(d[LO])
        ohi = int(d[HI])
        inside = True
        a = 0
        for i in range(n):
            if free >> i & 1:
                b = ok + 6 * a
                x = d[o0 + a] + (
                    d[b] * w0
                    + d[b + 1] * w1
                    + d[b + 2] * w2
                    + d[b + 3] * w3
                    + d[b + 4] * w4
                    + d[b + 5] * w5
                )
                if not (d[olo + i] <= x <= d[ohi + i]):
                    inside = False
                    break
                d[ox + a] = x
                a += 1
        if inside:
            ou = int(d[U])
            a = 0
            for i in range(n):
                if free >> i & 1:
                    d[ou + i] = d[ox + a]
                    a += 1
            return _finish(d, n, w, OK, 1, True, free, low, up)
    og = int(d[G])
    oc = int(d[C0])
    of = int(d[F])
    # f = c0 - G w
    fmax = 0.0
    for i in range(n):
        b = og + 6 * i
        s = d[oc + i] - (
            d[b] * w0
            + d[b + 1] * w1
            + d[b + 2] * w2
            + d[b + 3] * w3
            + d[b + 4] * w4
            + d[b + 5] * w5
        )
        d[of + i] = s
        a = abs(s)
        if a > fmax:
            fmax = a
    if not np.isfinite(fmax):
        return _finish(d, n, w, INVALID_INPUT, 0, False, free, low, up)
    oh = int(d[HM])
    olo = int(d[LO])
    ohi = int(d[HI])
    oinv = int(d[INV])
    ou = int(d[U])
    orr = int(d[R])
    maxit = int(d[MAXIT])
    oidx = int(d[IDX])
    fixnz = int(d[FIXNZ])
    tol = d[DTOL] * (fmax + d[HSCALE])
    held = low | up
    freed = -1
    it = 0
    status = OK
    while True:
        if it >= maxit:
            status = ITERATION_LIMIT
            break
        it += 1
        # right-hand side r_F = -(f_F + H_FB u_B) on the free set
        k = 0
        dep = held | fixnz  # the inputs away from 0 that are not free
        for i in range(n):
            if free >> i & 1:
                s = -d[of + i]
                if dep:
                    row = oh + i * n
                    for j in range(n):
                        if dep >> j & 1:
                            s -= d[row + j] * d[ou + j]
                d[orr + k] = s
                d[oidx + k] = i
                k += 1
        base = int(d[oinv + free])
        for a in range(k):
            s = 0.0
            row = base + a * k
            for b in range(k):
                s += d[row + b] * d[orr + b]
            d[ox + a] = s
        if refine:
            # one step of iterative refinement, x += inv(H_FF) (r - H_FF x): the explicit
            # inverse alone loses cond(H) digits in the residual
            for a in range(k):
                row = oh + int(d[oidx + a]) * n
                s = d[orr + a]
                for b in range(k):
                    s -= d[row + int(d[oidx + b])] * d[ox + b]
                d[orr + a] = s
            for a in range(k):
                s = d[ox + a]
                row = base + a * k
                for b in range(k):
                    s += d[row + b] * d[orr + b]
                d[ox + a] = s
        # ratio test from u towards x
        tbest = 1.0
        block = -1
        to_low = False
        a = 0
        for i in range(n):
            if free >> i & 1:
                xi = d[ox + a]
                a += 1
                if xi < d[olo + i]:
                    t = (d[olo + i] - d[ou + i]) / (xi - d[ou + i])
                    if t < tbest:
                        tbest = t
                        block = i
                        to_low = True
                elif xi > d[ohi + i]:
                    t = (d[ohi + i] - d[ou + i]) / (xi - d[ou + i])
                    if t < tbest:
                        tbest = t
                        block = i
                        to_low = False
        if block < 0:
            a = 0
            for i in range(n):
                if free >> i & 1:
                    d[ou + i] = d[ox + a]
                    a += 1
            # multipliers of the held bounds
            worst = -tol
            release = -1
            if held:
                for i in range(n):
                    if held >> i & 1:
                        g = d[of + i]
                        row = oh + i * n
                        for j in range(n):
                            g += d[row + j] * d[ou + j]
                        lam = g if low >> i & 1 else -g
                        if lam < worst:
                            worst = lam
                            release = i
            if release < 0:
                break
            bit = 1 << release
            free |= bit
            low &= ~bit
            up &= ~bit
            held &= ~bit
            freed = release
            continue
        bit = 1 << block
        if block == freed and tbest <= 0.0:
            # a bound released on a round-off multiplier comes straight back: optimal
            free &= ~bit
            held |= bit
            if to_low:
                low |= bit
            else:
                up |= bit
            break
        a = 0
        for i in range(n):
            if free >> i & 1:
                v = d[ou + i] + tbest * (d[ox + a] - d[ou + i])
                a += 1
                if v < d[olo + i]:
                    v = d[olo + i]
                elif v > d[ohi + i]:
                    v = d[ohi + i]
                d[ou + i] = v
        free &= ~bit
        held |= bit
        if to_low:
            d[ou + block] = d[olo + block]
            low |= bit
        else:
            d[ou + block] = d[ohi + block]
            up |= bit
        freed = -1
    return _finish(d, n, w, status, it, True, free, low, up)


@njit(int64(float64[::1], float64[::1]), cache=True)
def solve(w, d):
    """Allocate wrench ``w`` (6) with state ``d``; ``u`` is left in ``d``. Returns the status."""
    return _core(w, d)


@intrinsic
def _as_pointer(typingctx, address):
    """An integer address as a ``float64*`` (for :func:`carray`)."""
    sig = types.CPointer(types.float64)(address)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@njit(int64(float64[::1], int64), cache=True)
def solve_at(w, address):
    """As :func:`solve` with the state given by its address: unboxing an integer allocates
    nothing, unboxing an array allocates (and frees) a small record per call."""
    head = carray(_as_pointer(address), (HEADER,))
    d = carray(_as_pointer(address), (int(head[SIZE]),))
    return _core(w, d)


@njit(int64(float64[::1], int64, int64), cache=True)
def solve_into(w, address, out_address):
    """As :func:`solve_at`, then copy ``u`` to the float64 array at ``out_address`` (length n)."""
    head = carray(_as_pointer(address), (HEADER,))
    d = carray(_as_pointer(address), (int(head[SIZE]),))
    status = _core(w, d)
    if status >= 0:
        n = int(d[N])
        out = carray(_as_pointer(out_address), (n,))
        ou = int(d[U])
        for i in range(n):
            out[i] = d[ou + i]
    return status
