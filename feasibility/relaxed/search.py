"""The search for relaxed hovers: local minima of the power (7) subject to (15), (17).

Mueller & D'Andrea's problem is solved by a multistart of SLSQP runs (scipy): the static
hover, the best points of a grid over the body rate (:func:`grid_starts`), then seeded random
starts.  With one rotor no freedom is left and the hover is a root of (15), (17) (scipy
``hybr``).  :func:`least_violation` looks for the hover that exceeds its bounds least.  The
variables are the scaled point ``x`` of :mod:`hoverkit.feasibility.relaxed.model`; solutions
are :class:`~hoverkit.feasibility.relaxed.results.RelaxedSolution` (rad/s, N, W, m).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.optimize import minimize, root

from hoverkit.alloc.errors import OptionError, SolverError
from hoverkit.alloc.tolerances import RELAXED_RESIDUAL_TOL
from hoverkit.feasibility.relaxed.model import (
    RelaxedProblem,
    _bounded_jac,
    _bounded_values,
    _equalities,
    _equalities_jac,
    _omega,
    _power,
    _power_grad,
    _scaled_bounds,
    _unpack,
)
from hoverkit.feasibility.relaxed.results import RelaxedSolution, _order, _solution, _x_of


# --- the solver backend ---------------------------------------------------------------------
class _Budget(Exception):
    """Raised inside the objective when a run has used up its evaluations."""


def _slsqp(fun, jac, x0, bounds, constraints, maxiter: int = 60, max_evals: int = 150):
    """One SLSQP run (scipy); backend exceptions re-raised as :class:`SolverError`.

    A run that has not converged after ``max_evals`` objective evaluations (converging runs
    here take 20-60; non-converging ones 300+) is stopped and returns ``None``.
    """
    calls = [0]

    def counted(x):
        calls[0] += 1
        if calls[0] > max_evals:
            raise _Budget
        return fun(x)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return minimize(
                counted,
                x0,
                jac=jac,
                method="SLSQP",
                bounds=bounds,
                constraints=constraints,
                options={"maxiter": maxiter, "ftol": 1e-12},
            )
    except _Budget:
        return None
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"SLSQP failed: {exc}") from exc


def _variable_bounds(pb: RelaxedProblem, bounded: bool):
    lo_w = np.where(pb.reversible, -np.inf, 0.0)
    hi_w = np.full(pb.n, np.inf)
    if bounded and pb.bounds_on == "thrust":
        lo_w = np.maximum(lo_w, np.sign(pb.lower) * np.sqrt(np.abs(pb.lower) / pb.k_f))
        hi_w = np.sign(pb.upper) * np.sqrt(np.abs(pb.upper) / pb.k_f)
    lo_w, hi_w = lo_w / pb.w_ref, hi_w / pb.w_ref
    pairs = [(_none(lo), _none(hi)) for lo, hi in zip(lo_w, hi_w, strict=True)]
    # n . z_B >= 1/sqrt(1 + 2 * 20^2): thrust at most ~28 m g; |omega| <= 100 rate_ref.
    return pairs + [(-20.0, 20.0), (-20.0, 20.0), (-100.0, 100.0)], lo_w, hi_w


def _none(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


def _spin_guess(pb: RelaxedProblem) -> float:
    """Body rate [rad/s] at which the drag torque balances the rotors' net reaction torque."""
    drag_z = float(pb.axis @ pb.drag @ pb.axis)
    yaw = abs(float(np.sum(pb.spin * pb.c))) * pb.weight / pb.n
    return math.sqrt(yaw / drag_z) if drag_z > 0 and yaw > 0 else 2.0 * pb.rate_ref


def grid_starts(pb: RelaxedProblem, count: int) -> list[np.ndarray]:
    """The ``count`` most promising starts of a grid over the body rate (deterministic).

    For each body rate on a grid of ``(a, b, rate)`` the thrusts solving the linear part of
    (15), (17) -- ``[1^T; F2] f = [m g rho; omega x J omega + |omega| K_d omega]`` -- are
    found by least squares (one pseudo-inverse for the whole grid), clipped to ``f >= 0`` for
    uni-directional rotors, and scored by the full residual (gyroscopic term included) plus a
    little power; the best grid points, at least two grid steps apart, are returned.
    """
    n = pb.n
    spin = _spin_guess(pb)
    tilt = np.linspace(-2.4, 2.4, 9)
    rates = spin * np.array([-2.0, -1.4, -1.0, -0.7, -0.4, 0.4, 0.7, 1.0, 1.4, 2.0])
    a, b, rate = (g.ravel() for g in np.meshgrid(tilt, tilt, rates, indexing="ij"))
    a, b, rate = np.append(a, 0.0), np.append(b, 0.0), np.append(rate, 0.0)
    e1, e2, z = pb.frame
    rho = np.sqrt(1.0 + a * a + b * b)
    omega = (np.outer(a, e1) + np.outer(b, e2) + z) * (rate / rho)[:, None]
    norm = np.linalg.norm(omega, axis=1)
    rhs = np.column_stack(
        [
            pb.weight * rho,
            np.cross(omega, omega @ pb.inertia.T) + norm[:, None] * (omega @ pb.drag.T),
        ]
    )
    lhs = np.vstack([np.ones(n), pb.moment])
    f = rhs @ np.linalg.pinv(lhs).T
    f = np.where(pb.reversible, f, np.maximum(f, 0.0))
    w = np.sign(f) * np.sqrt(np.abs(f) / pb.k_f)
    h = w @ (-pb.spin * pb.i_p)
    res = f @ lhs.T - rhs
    res[:, 1:] += np.cross(omega, np.outer(h, z))
    scale = np.array([pb.weight] + [pb.moment_ref] * 3)
    sigma = rate / rho
    power = np.sum(pb.c * f * (w + np.outer(sigma, pb.spin)), axis=1) / pb.power_ref
    score = np.linalg.norm(res / scale, axis=1) + 1e-3 * power
    out: list[np.ndarray] = []
    taken: list[np.ndarray] = []
    step = np.array([tilt[1] - tilt[0], tilt[1] - tilt[0], 0.3 * spin])
    for k in np.argsort(score, kind="stable"):
        key = np.array([a[k], b[k], rate[k]])
        if any(np.all(np.abs(key - t) < 2.01 * step) for t in taken):
            continue
        taken.append(key)
        out.append(np.concatenate([w[k] / pb.w_ref, [a[k], b[k], rate[k] / pb.rate_ref]]))
        if len(out) >= count:
            break
    return out


def _starts(pb: RelaxedProblem, count: int, seed: int) -> list[np.ndarray]:
    """The static start, the best grid starts, then (for ``count`` > 8) seeded random ones."""
    n = pb.n
    rng = np.random.default_rng(seed)
    spin = _spin_guess(pb)
    out = [np.concatenate([np.ones(n), [0.0, 0.0, 0.0]])]
    out += grid_starts(pb, max(0, min(count, 8) - 1))
    while len(out) < count:
        w = rng.uniform(0.2, 2.0, n)
        ab = rng.normal(0.0, 0.8, 2)
        rate = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 2.0) * spin / pb.rate_ref
        out.append(np.concatenate([w, ab, [rate]]))
    return out[:count]


def _root(pb: RelaxedProblem, x0: np.ndarray):
    """One rotor: (15), (17) are 4 equations in 4 unknowns, so Newton (scipy ``hybr``)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = root(
                lambda x: (_equalities(pb, x), _equalities_jac(pb, x)),
                x0,
                jac=True,
                method="hybr",
                options={"xtol": 1e-13, "maxfev": 200},
            )
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"hybr failed: {exc}") from exc
    return np.asarray(res.x, dtype=float)


def _run(pb: RelaxedProblem, x0: np.ndarray, *, bounded: bool, minmax: bool = False):
    """One local solve; returns the optimum ``x`` (or None when it did not converge)."""
    var_bounds, lo_w, hi_w = _variable_bounds(pb, bounded)
    x0 = np.array(x0, dtype=float)
    x0[: pb.n] = np.clip(
        x0[: pb.n], np.nan_to_num(lo_w, neginf=-1e9), np.nan_to_num(hi_w, posinf=1e9)
    )
    if pb.n == 1:  # no freedom left: the hover is a root; minmax and bounds only judge it
        x = _root(pb, x0[:4])
        if not np.all(np.isfinite(x)) or np.max(np.abs(_equalities(pb, x))) > RELAXED_RESIDUAL_TOL:
            return None
        if not pb.reversible[0] and x[0] < 0:
            return None
        if minmax:
            v = _bounded_values(pb, x)
            lo_s, hi_s = _scaled_bounds(pb)
            return np.concatenate([x, [float(np.max([v - hi_s, lo_s - v]))]])
        return x
    cons = [
        {
            "type": "eq",
            "fun": lambda x: _equalities(pb, x[: pb.n + 3]),
            "jac": lambda x: _pad(_equalities_jac(pb, x[: pb.n + 3]), x.size),
        },
    ]
    lo_s, hi_s = _scaled_bounds(pb)
    if minmax:
        fin_lo, fin_hi = np.isfinite(lo_s), np.isfinite(hi_s)

        def viol(x):
            v = _bounded_values(pb, x[:-1])
            return np.concatenate([x[-1] - (v - hi_s)[fin_hi], x[-1] - (lo_s - v)[fin_lo]])

        def viol_jac(x):
            jv = _bounded_jac(pb, x[:-1])
            rows = np.vstack([-jv[fin_hi], jv[fin_lo]])
            return np.hstack([rows, np.ones((rows.shape[0], 1))])

        cons.append({"type": "ineq", "fun": viol, "jac": viol_jac})
        v0 = _bounded_values(pb, x0)
        t0 = float(np.max(np.concatenate([(v0 - hi_s)[fin_hi], (lo_s - v0)[fin_lo], [0.0]])))
        x0 = np.concatenate([x0, [t0]])
        var_bounds = var_bounds + [(None, None)]

        def fun(x):
            return float(x[-1])

        def jac(x):
            g = np.zeros(x.size)
            g[-1] = 1.0
            return g
    else:
        if bounded and pb.bounds_on == "speed":
            fin_lo, fin_hi = np.isfinite(lo_s), np.isfinite(hi_s)
            cons.append(
                {
                    "type": "ineq",
                    "fun": lambda x: np.concatenate(
                        [
                            (hi_s - _bounded_values(pb, x))[fin_hi],
                            (_bounded_values(pb, x) - lo_s)[fin_lo],
                        ]
                    ),
                    "jac": lambda x: np.vstack(
                        [-_bounded_jac(pb, x)[fin_hi], _bounded_jac(pb, x)[fin_lo]]
                    ),
                }
            )

        def fun(x):
            return _power(pb, x)

        def jac(x):
            return _power_grad(pb, x)

    res = _slsqp(fun, jac, x0, var_bounds, cons)
    if res is None:
        return None
    x = np.asarray(res.x, dtype=float)
    xs = x[: pb.n + 3]
    if not np.all(np.isfinite(x)) or np.max(np.abs(_equalities(pb, xs))) > RELAXED_RESIDUAL_TOL:
        return None
    if abs(xs[-1]) > 99.0 or max(abs(xs[-3]), abs(xs[-2])) > 19.9:  # stuck on the search box
        return None
    return x


def _pad(jac: np.ndarray, size: int) -> np.ndarray:
    if jac.shape[1] == size:
        return jac
    return np.hstack([jac, np.zeros((jac.shape[0], size - jac.shape[1]))])


def _distinct(pb: RelaxedProblem, xs: list[np.ndarray]) -> list[np.ndarray]:
    """Drop repeats (same speeds within 1e-4 w_ref and body rate within 1e-4 rate_ref)."""
    out: list[np.ndarray] = []
    keys: list[np.ndarray] = []
    for x in xs:
        w, a, b, rate = _unpack(pb, x)
        omega = _omega(pb, a, b, rate)[0]
        key = np.concatenate([w / pb.w_ref, omega / pb.rate_ref])
        if all(np.max(np.abs(key - k)) > 1e-4 for k in keys):
            keys.append(key)
            out.append(x)
    return out


def solve_relaxed(
    pb: RelaxedProblem, *, bounded: bool = True, starts: int = 8, seed: int = 0
) -> list[RelaxedSolution]:
    """All distinct local minima of power (7) subject to (15), (17) found from ``starts``.

    ``bounded=False`` lifts the bounds (thrust >= 0 kept for uni-directional rotors).
    Returns solutions by increasing power (empty when no start converged).
    """
    if not pb.applicable:
        raise OptionError(f"the relaxed hover does not apply to {pb.vehicle}: {pb.reason}")
    xs = [x for x0 in _starts(pb, starts, seed) if (x := _run(pb, x0, bounded=bounded)) is not None]
    sols = [_solution(pb, x) for x in _distinct(pb, xs)]
    if bounded:
        sols = [s for s in sols if s.within_bounds]
    return _order(sols)


def least_violation(pb: RelaxedProblem, starts: list[RelaxedSolution]) -> RelaxedSolution | None:
    """The hover that exceeds its bounds least (min over hovers of the worst scaled excess)."""
    best = None
    for sol in starts:
        x0 = _x_of(pb, sol)
        x = _run(pb, x0, bounded=False, minmax=True)
        if x is None:
            continue
        cand = _solution(pb, x[: pb.n + 3])
        if best is None or cand.bound_violation < best.bound_violation - 1e-9:
            best = cand
    return best
