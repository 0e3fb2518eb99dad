"""The best-hover search's parts against brute force: the basic solutions of a slice and the
support of a cap of directions (feasibility/authority/best_hover.py)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hoverkit.feasibility.authority.best_hover import BasicSolutions, _cap_support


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
