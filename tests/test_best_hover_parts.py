"""The best-hover search's parts against brute force: the basic solutions of a slice, the
support of a cap of directions (feasibility/authority/best_hover.py) and the compiled pass over
cells against the row-by-row envelope (feasibility/authority/band_kernel.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hoverkit.feasibility.authority.band_kernel import cell_reaches, envelope_max
from hoverkit.feasibility.authority.best_hover import BasicSolutions
from hoverkit.numerics.linalg import null_space
from hoverkit.numerics.tolerances import WALK_FEASIBILITY_RTOL


def _naive_basic_solutions(A, lower, upper):
    """Every basic solution of A x = 0 (A m x n) at bound pattern of the non-basic inputs."""
    m, n = A.shape
    out = []
    for basis in itertools.combinations(range(n), m):
        rest = [j for j in range(n) if j not in basis]
        AB = A[:, basis]
        if np.linalg.svd(AB, compute_uv=False)[-1] < 1e-9 * np.linalg.norm(AB, 2):
            continue
        for bits in itertools.product((0, 1), repeat=n - m):
            x = np.zeros(n)
            x[rest] = [upper[j] if b else lower[j] for j, b in zip(rest, bits, strict=True)]
            x[list(basis)] = np.linalg.solve(AB, -A[:, rest] @ x[rest])
            out.append(x)
    return np.array(out)


def _readings(solutions: BasicSolutions, lower, upper):
    """The reference reading of ``solutions`` (numpy, as the compiled pass reads them):
    ``(Y x, valid)`` for bounds (B, n), (B, R, K, q) readings and (B, R, K) whether each
    solution lies within its cell's bounds to ``WALK_FEASIBILITY_RTOL`` of the cell's largest
    bound (and has a basis)."""
    B, n = lower.shape
    R, K = solutions.shape
    x, readings = solutions.flat(lower, upper)
    X = x.reshape(B, n, R * K)
    scale = np.maximum(np.maximum(np.abs(lower).max(axis=1), np.abs(upper).max(axis=1)), 1.0)
    tol = WALK_FEASIBILITY_RTOL * scale[:, None]
    lo, hi = lower - tol, upper + tol
    valid = np.all((X >= lo[:, :, None]) & (X <= hi[:, :, None]), axis=1) & solutions.keep_flat
    out = readings.reshape(B, solutions.q, R, K)
    return np.moveaxis(out, 1, -1), valid.reshape(B, R, K)


@pytest.mark.parametrize("seed", range(6))
def test_basic_solutions_read_what_brute_force_finds(seed):
    rng = np.random.default_rng(seed)
    n, m, R, q = int(rng.integers(4, 7)), 2, 3, 4
    A = rng.normal(size=(R, m, n))
    Y = rng.normal(size=(R, q, n))
    lower = rng.uniform(-1.0, 0.5, size=(4, n))
    upper = lower + rng.uniform(0.5, 2.0, size=(4, n))
    readings, valid = _readings(BasicSolutions(A, Y), lower, upper)
    assert readings.shape[:3] == valid.shape and readings.shape[3] == q
    for b in range(len(lower)):
        for r in range(R):
            xs = _naive_basic_solutions(A[r], lower[b], upper[b])
            inside = np.all((xs >= lower[b] - 1e-9) & (xs <= upper[b] + 1e-9), axis=1)
            want = xs[inside] @ Y[r].T
            got = readings[b, r][valid[b, r]]
            assert len(got) == len(want)  # the same solutions within the bounds, in order
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def _cap_support(g, c, delta):
    """The reference of the compiled cap support, in numpy: ``max d . g`` over the unit ``d``
    within chord ``delta`` of ``c``, ``g`` (B, K, 3), ``c`` (B, 3), ``delta`` (B,) -> (B, K);
    ``a cos ρ + p sin ρ`` where ``a < |g| cos ρ``, ``|g|`` elsewhere, ``a`` at a point."""
    dot = lambda x, y: x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] + x[..., 2] * y[..., 2]  # noqa: E731
    norm = np.sqrt(dot(g, g))
    along = dot(g, c[:, None, :])
    across = np.sqrt(np.maximum(norm * norm - along * along, 0.0))
    half = np.minimum(0.5 * delta, 1.0)[:, None]
    cos_rho = 1.0 - 2.0 * half * half
    sin_rho = 2.0 * half * np.sqrt(1.0 - half * half)
    tipped = np.where(along < norm * cos_rho, along * cos_rho + across * sin_rho, norm)
    return np.where(delta[:, None] > 0, tipped, along)


def _compiled_cap(g, c, delta):
    """The compiled pass's cap support of each force ``g[b, k]`` alone (one solution per call,
    inside its bounds)."""
    B, K, _ = g.shape
    out = np.empty((B, K))
    bounds = np.zeros((B, 1)), np.ones((B, 1))
    for k in range(K):
        zero = (np.full((B, 1), 0.5), np.ascontiguousarray(g[:, k, :]), np.ones(1, dtype=bool))
        out[:, k] = cell_reaches(*bounds, None, None, None, 0, c, delta, 1.0, zero)[2]
    return out


@pytest.mark.parametrize("seed", range(4))
def test_cap_support_is_the_most_any_direction_of_the_cap_reaches(seed):
    rng = np.random.default_rng(seed)
    B, K = 5, 7
    g = rng.normal(size=(B, K, 3)) * rng.uniform(0.1, 5.0, size=(B, K, 1))
    c = rng.normal(size=(B, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    delta = np.array([0.0, 0.05, 0.4, 1.2, 1.9])  # chords: a point, small to near-opposite caps
    bound = _compiled_cap(g, c, delta)
    assert np.array_equal(bound, _cap_support(g, c, delta))  # the same operations
    np.testing.assert_allclose(bound[0], g[0] @ c[0], rtol=1e-14, atol=1e-14)  # a point: c . g
    for b in range(1, B):
        # unit directions of the cap: |d - c| <= delta, sampled densely, and its rim
        d = rng.normal(size=(20000, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        d = d[np.linalg.norm(d - c[b], axis=1) <= delta[b]]
        reached = (d @ g[b].T).max(axis=0)
        assert np.all(bound[b] >= reached - 1e-12)  # an upper bound over the cap
        np.testing.assert_allclose(bound[b], reached, rtol=0.0, atol=0.05 * np.abs(g[b]).max())


@pytest.mark.parametrize("seed", range(4))
def test_compiled_headroom_is_the_cap_support_of_the_solutions_within_bounds(seed):
    """The pass's ``most``: the largest cap support over the zero-moment basic solutions that
    lie within each cell's bounds, bit for bit as the numpy readings give it (``-inf`` where
    none does)."""
    rng = np.random.default_rng(seed)
    n, B = int(rng.integers(4, 7)), 24
    F1 = rng.normal(size=(3, n)) + np.array([[0.0], [0.0], [1.0]])
    F2 = rng.normal(size=(3, n)) * 0.2
    F2 -= F2.mean(axis=1, keepdims=True)  # equal thrusts give no moment: P is not empty
    zero = BasicSolutions(F2[None], F1[None])
    lower = rng.uniform(0.0, 0.8, size=(B, n)) * (rng.uniform(size=(B, n)) < 0.5)
    upper = np.full((B, n), 4.0) - rng.uniform(0.0, 3.0, size=(B, n)) * (
        rng.uniform(size=(B, n)) < 0.5
    )
    upper[0] = lower[0] + 1e-3  # a cell with hardly any room: no solution within it
    c = rng.normal(size=(B, 3)) + np.array([0.0, 0.0, 2.0])
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    delta = np.where(rng.uniform(size=B) < 0.3, 0.0, rng.uniform(0.0, 1.6, size=B))
    x, readings = zero.flat(lower, upper)
    got = cell_reaches(
        lower, upper, None, None, None, 0, c, delta, 1.0, (x, readings, zero.keep_flat)
    )
    g, ok = _readings(zero, lower, upper)
    want = np.where(ok[:, 0], _cap_support(g[:, 0], c, delta), -np.inf).max(axis=1)
    assert got[0].shape == got[1].shape == (B, 0)
    assert np.array_equal(got[2], want)
    assert np.isinf(want).any() and np.isfinite(want).any()


def _reaches_by_rows(slices, lower, upper, c, delta, mg):
    """The reference of cell_reaches: the readings of the slices' basic solutions, the band
    of c . f over each cell, and envelope_max row by row."""
    readings, ok = _readings(slices, lower, upper)
    B, R, K, _ = readings.shape
    pos, neg = np.full((B, R), -np.inf), np.full((B, R), -np.inf)
    for b in range(B):
        for r in range(R):
            f, t = readings[b, r, ok[b, r], :3], readings[b, r, ok[b, r], 3]
            a = f @ c[b]
            side = np.sqrt(np.maximum(np.sum(f * f, axis=1) - a * a, 0.0)).max(initial=0.0)
            d = delta[b]
            den = 1.0 - 0.5 * d * d
            if den > 0:
                lo = min(mg - d * side, (mg - d * side) / den)
                hi = max(mg + d * side, (mg + d * side) / den)
                target, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            else:
                target, half = mg, np.inf
            scratch = [np.empty(max(len(a), 1)) for _ in range(3)]
            for sign, out in ((1.0, pos), (-1.0, neg)):
                ys = np.ascontiguousarray(sign * t)
                out[b, r] = envelope_max(
                    np.ascontiguousarray(a), ys, len(a), target, half, *scratch
                )
    return pos, neg


@pytest.mark.parametrize("seed", range(4))
def test_cell_reaches_is_the_row_by_row_envelope(seed):
    """The compiled pass over cells gives, bit for bit in the finite entries and exactly in
    the empty ones, what the readings and envelope_max give row by row."""
    rng = np.random.default_rng(seed)
    n, R, B = int(rng.integers(4, 7)), 3, 24
    F1 = rng.normal(size=(3, n)) + np.array([[0.0], [0.0], [1.0]])
    F2 = rng.normal(size=(3, n)) * 0.2
    rays = [w / np.linalg.norm(w) for w in rng.normal(size=(R, 3))]
    slices = BasicSolutions(
        np.array([null_space(w[None, :]).T @ F2 for w in rays]),
        np.concatenate(
            [np.broadcast_to(F1, (R, 3, n)), np.array([F2.T @ w for w in rays])[:, None]], axis=1
        ),
    )
    lower = np.zeros((B, n)) + rng.uniform(0.0, 0.5, size=(B, n)) * (rng.uniform(size=(B, n)) < 0.3)
    upper = np.full((B, n), 4.0) - rng.uniform(0.0, 1.0, size=(B, n)) * (
        rng.uniform(size=(B, n)) < 0.3
    )
    c = rng.normal(size=(B, 3)) + np.array([0.0, 0.0, 2.0])
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    delta = np.where(rng.uniform(size=B) < 0.3, 0.0, rng.uniform(0.0, 1.6, size=B))
    mg = 0.5 * float(np.linalg.norm(F1 @ np.full(n, 4.0)))
    x, readings = slices.flat(lower, upper)
    got = cell_reaches(lower, upper, x, readings, slices.keep_flat, R, c, delta, mg)
    assert got[2] is None  # no zero-moment solutions asked for
    got = got[:2]
    want = _reaches_by_rows(slices, lower, upper, c, delta, mg)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(np.isfinite(g), np.isfinite(w))
        assert np.isfinite(w).any()
        np.testing.assert_allclose(g[np.isfinite(w)], w[np.isfinite(w)], rtol=1e-12, atol=1e-12)
