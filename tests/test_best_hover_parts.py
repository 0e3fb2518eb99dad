"""The best-hover search's parts against brute force: the basic solutions of a slice, the
support of a cap of directions (feasibility/authority/best_hover.py) and the compiled pass over
cells against the row-by-row envelope (feasibility/authority/band_kernel.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hoverkit.feasibility.authority.band_kernel import cell_reaches, envelope_max
from hoverkit.feasibility.authority.best_hover import BasicSolutions, _cap_support
from hoverkit.numerics.linalg import null_space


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


@pytest.mark.parametrize("seed", range(6))
def test_basic_solutions_read_what_brute_force_finds(seed):
    rng = np.random.default_rng(seed)
    n, m, R, q = int(rng.integers(4, 7)), 2, 3, 4
    A = rng.normal(size=(R, m, n))
    Y = rng.normal(size=(R, q, n))
    lower = rng.uniform(-1.0, 0.5, size=(4, n))
    upper = lower + rng.uniform(0.5, 2.0, size=(4, n))
    readings, valid = BasicSolutions(A, Y)(lower, upper)
    assert readings.shape[:3] == valid.shape and readings.shape[3] == q
    for b in range(len(lower)):
        for r in range(R):
            xs = _naive_basic_solutions(A[r], lower[b], upper[b])
            inside = np.all((xs >= lower[b] - 1e-9) & (xs <= upper[b] + 1e-9), axis=1)
            want = xs[inside] @ Y[r].T
            got = readings[b, r][valid[b, r]]
            assert len(got) == len(want)  # the same solutions within the bounds, in order
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_cap_support_is_the_most_any_direction_of_the_cap_reaches(seed):
    rng = np.random.default_rng(seed)
    B, K = 5, 7
    g = rng.normal(size=(B, K, 3)) * rng.uniform(0.1, 5.0, size=(B, K, 1))
    c = rng.normal(size=(B, 3))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    delta = np.array([0.0, 0.05, 0.4, 1.2, 1.9])  # chords: a point, small to near-opposite caps
    bound = _cap_support(g, c, delta)
    np.testing.assert_allclose(bound[0], g[0] @ c[0], rtol=1e-14, atol=1e-14)  # a point: c . g
    for b in range(1, B):
        # unit directions of the cap: |d - c| <= delta, sampled densely, and its rim
        d = rng.normal(size=(20000, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        d = d[np.linalg.norm(d - c[b], axis=1) <= delta[b]]
        reached = (d @ g[b].T).max(axis=0)
        assert np.all(bound[b] >= reached - 1e-12)  # an upper bound over the cap
        np.testing.assert_allclose(bound[b], reached, rtol=0.0, atol=0.05 * np.abs(g[b]).max())


def _reaches_by_rows(slices, lower, upper, c, delta, mg):
    """The reference of cell_reaches: the readings of the slices' basic solutions, the band
    of c . f over each cell, and envelope_max row by row."""
    readings, ok = slices(lower, upper)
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
    want = _reaches_by_rows(slices, lower, upper, c, delta, mg)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(np.isfinite(g), np.isfinite(w))
        assert np.isfinite(w).any()
        np.testing.assert_allclose(g[np.isfinite(w)], w[np.isfinite(w)], rtol=1e-12, atol=1e-12)
