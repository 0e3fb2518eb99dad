"""The thin QP/LP backend layer: same answers from every backend, errors re-raised as ours."""

from __future__ import annotations

import numpy as np
import pytest

from hoverkit.alloc import OptionError, SolverError
from hoverkit.numerics.solvers import problems, solve, warm
from hoverkit.numerics.solvers.problems import LPProblem, QPProblem
from hoverkit.numerics.solvers.solve import solve_lp, solve_qp
from hoverkit.vocabulary import LP_SOLVERS, QP_SOLVERS

# min 1/2 |x - c|^2 over the box [0, 1]^4: the answer is clip(c)
C = np.array([-0.5, 0.25, 0.75, 2.0])
PROJECTION = QPProblem(P=np.eye(4), q=-C, lower=np.zeros(4), upper=np.ones(4))
# ... and with x1 + x2 + x3 + x4 = 1.3: x = clip(c - t) with t chosen for the sum (t = 0.45)
SIMPLEX = QPProblem(
    P=np.eye(4), q=-C, lower=np.zeros(4), upper=np.ones(4), E=np.ones((1, 4)), e=np.array([1.3])
)
SIMPLEX_X = np.clip(C - 0.45, 0, 1)
# max x1 + 2 x2 s.t. x1 + x2 = 1, 0 <= x <= 1: x = (0, 1)
LP = LPProblem(
    c=np.array([-1.0, -2.0]), lower=np.zeros(2), upper=np.ones(2), E=np.ones((1, 2)), e=np.ones(1)
)


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_box_qp(solver):
    sol = solve_qp(PROJECTION, solver=solver, tolerance=1e-10)
    assert sol.status == "optimal" and sol.solver == solver
    np.testing.assert_allclose(sol.x, np.clip(C, 0, 1), atol=1e-7)


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
def test_equality_qp(solver):
    assert SIMPLEX_X.sum() == pytest.approx(1.3)
    sol = solve_qp(SIMPLEX, solver=solver, tolerance=1e-10)
    assert sol.status == "optimal"
    np.testing.assert_allclose(sol.x, SIMPLEX_X, atol=1e-6)


@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_lp(solver):
    sol = solve_lp(LP, solver=solver)
    assert sol.status == "optimal"
    np.testing.assert_allclose(sol.x, [0.0, 1.0], atol=1e-7)


@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_infeasible_lp(solver):
    lp = LPProblem(
        c=np.zeros(2), lower=np.zeros(2), upper=np.ones(2), E=np.ones((1, 2)), e=np.array([3.0])
    )
    assert solve_lp(lp, solver=solver).status == "infeasible"


def test_infeasible_qp():
    qp = QPProblem(
        P=np.eye(2),
        q=np.zeros(2),
        lower=np.zeros(2),
        upper=np.ones(2),
        E=np.ones((1, 2)),
        e=np.array([3.0]),
    )
    sol = solve_qp(qp, solver="clarabel")
    assert sol.status == "infeasible" and sol.x is None


def test_infinite_bounds_are_dropped():
    qp = QPProblem(
        P=np.eye(2),
        q=np.array([-3.0, 1.0]),
        lower=np.array([-np.inf, 0.0]),
        upper=np.array([1.0, np.inf]),
    )
    np.testing.assert_allclose(solve_qp(qp).x, [1.0, 0.0], atol=1e-8)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: solve_qp(PROJECTION, solver="cplex"), OptionError, "unknown QP solver 'cplex'"),
        (lambda: solve_lp(LP, solver="glpk"), OptionError, "unknown LP solver 'glpk'"),
        (lambda: solve_qp(SIMPLEX, solver="active-set"), OptionError, "box constraints only"),
    ],
)
def test_misuse(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_backend_failure_is_a_solver_error(monkeypatch):
    def broken(problem, tolerance, max_iterations):
        raise RuntimeError("boom")

    monkeypatch.setitem(solve.QP_BACKENDS, "clarabel", broken)
    with pytest.raises(SolverError, match="clarabel failed: RuntimeError: boom") as info:
        solve_qp(PROJECTION)
    assert isinstance(info.value.__cause__, RuntimeError)


def test_a_backend_that_is_not_installed_is_a_usage_error(monkeypatch):
    """Choosing a solver whose module is missing is the caller's to fix (another solver, or
    the install command), not a question left unanswered."""

    def missing(problem, tolerance, max_iterations):
        raise ImportError("No module named 'osqp'", name="osqp")

    monkeypatch.setitem(solve.QP_BACKENDS, "osqp", missing)
    with pytest.raises(OptionError, match=r"QP solver 'osqp' needs osqp \(not installed\)"):
        solve_qp(PROJECTION, solver="osqp")


def test_problem_helpers():
    assert PROJECTION.n == 4 and PROJECTION.m == 0 and SIMPLEX.m == 1 and LP.n == 2
    x = np.array([0.0, 0.25, 0.75, 1.0])
    assert PROJECTION.objective(x) == pytest.approx(0.5 * x @ x - C @ x)


@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_lp_with_inequality_rows(solver):
    """min -x0 - x1  s.t.  x0 + 2 x1 <= 2,  x0 - x1 = 0,  0 <= x <= 5  ->  x = (2/3, 2/3)."""
    lp = LPProblem(
        c=np.array([-1.0, -1.0]),
        lower=np.zeros(2),
        upper=np.full(2, 5.0),
        E=np.array([[1.0, -1.0]]),
        e=np.zeros(1),
        A_ub=np.array([[1.0, 2.0]]),
        b_ub=np.array([2.0]),
    )
    sol = solve_lp(lp, solver=solver)
    assert sol.status == "optimal" and np.allclose(sol.x, [2 / 3, 2 / 3], atol=1e-8)
    infeasible = LPProblem(
        c=np.zeros(2),
        lower=np.zeros(2),
        upper=np.ones(2),
        A_ub=-np.ones((1, 2)),
        b_ub=np.array([-3.0]),
    )
    assert solve_lp(infeasible, solver=solver).status == "infeasible"


# --- the caller's iteration cap reaches the backend (no floor overrides it) ----------------------
_RNG = np.random.default_rng(3)
_M = _RNG.normal(size=(12, 12))
_P, _Q = _M.T @ _M + np.eye(12), 10.0 * _RNG.normal(size=12)
BOX12 = QPProblem(P=_P, q=_Q, lower=-np.ones(12), upper=np.ones(12))
EQ12 = QPProblem(
    P=_P, q=_Q, lower=-np.ones(12), upper=np.ones(12), E=_RNG.normal(size=(2, 12)), e=np.zeros(2)
)
LP12 = LPProblem(
    c=_RNG.normal(size=12),
    lower=np.full(12, -5.0),
    upper=np.full(12, 5.0),
    A_ub=_RNG.normal(size=(20, 12)),
    b_ub=_RNG.uniform(1.0, 2.0, size=20),
)
DISK = problems.ConicProblem(
    q=np.array([-1.0, -1.0]),
    A=np.vstack([np.zeros((1, 2)), -np.eye(2)]),
    b=np.array([1.0, 0.0, 0.0]),
    cones=[("soc", 3)],
)
CAPPED = [
    pytest.param(lambda **kw: solve_qp(EQ12, solver="clarabel", **kw), id="qp-clarabel"),
    pytest.param(lambda **kw: solve_qp(EQ12, solver="osqp", **kw), id="qp-osqp"),
    pytest.param(lambda **kw: solve_qp(BOX12, solver="active-set", **kw), id="qp-active-set"),
    pytest.param(lambda **kw: solve_lp(LP12, solver="highs", **kw), id="lp-highs"),
    pytest.param(lambda **kw: solve_lp(LP12, solver="clarabel", **kw), id="lp-clarabel"),
    pytest.param(lambda **kw: warm.LPSolver(LP12, **kw).solve(), id="lp-solver"),
    pytest.param(lambda **kw: solve.solve_conic(DISK, **kw), id="conic-clarabel"),
    pytest.param(lambda **kw: solve.solve_conic(DISK, solver="cvxpy", **kw), id="conic-cvxpy"),
    pytest.param(lambda **kw: warm.ConicSolver(DISK, **kw).solve(), id="conic-solver"),
]


@pytest.mark.parametrize("solve", CAPPED)
def test_the_callers_iteration_cap_reaches_the_backend(solve):
    """``max_iterations`` is the caller's: a backend stops there (OSQP once had a floor of 4000
    iterations under any cap), and without a cap it runs past it to the optimum."""
    free = solve()
    assert free.status == "optimal" and free.iterations > 2
    capped = solve(max_iterations=2)
    assert capped.iterations <= 2
    assert capped.status == "solver_error" and capped.x is None


def test_an_optional_backend_that_is_not_installed_is_a_usage_error(monkeypatch):
    """cvxpy is in the bench extra: choosing it without it installed names the fix."""
    import sys

    from hoverkit.errors import OptionError
    from hoverkit.numerics.solvers.problems import ConicProblem
    from hoverkit.numerics.solvers.solve import solve_conic

    monkeypatch.setitem(sys.modules, "cvxpy", None)  # import cvxpy -> ImportError
    problem = ConicProblem(
        q=np.array([1.0]), A=np.array([[-1.0]]), b=np.array([0.0]), cones=(("nonneg", 1),)
    )
    with pytest.raises(OptionError, match=r"needs cvxpy .*hoverkit\[bench\]"):
        solve_conic(problem, solver="cvxpy")


def _random_lps(count: int, seed: int) -> list[LPProblem]:
    """Small LPs like the static verdict's: box bounds, equality rows, some inequality rows;
    every fourth one infeasible (its equality asks for more than the box gives)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        n = int(rng.integers(3, 9))
        E = rng.normal(size=(int(rng.integers(1, 4)), n))
        inside = rng.uniform(0.0, 10.0, size=n)
        e = E @ inside if k % 4 else E @ inside + 1e3 * np.sign(E[:, 0])
        A_ub = rng.normal(size=(int(rng.integers(0, 5)), n))
        out.append(
            LPProblem(
                c=rng.normal(size=n),
                lower=np.zeros(n),
                upper=np.full(n, 10.0),
                E=E,
                e=e,
                A_ub=A_ub if len(A_ub) else None,
                b_ub=A_ub @ inside + 1.0 if len(A_ub) else None,
            )
        )
    return out


def test_the_reused_highs_instance_answers_as_a_fresh_one():
    """HiGHS solves reuse one instance per thread: whatever was solved before (in any order,
    with an iteration cap or not), each answer (status, point, duals, certificates) is bit for
    bit a fresh instance's."""
    from hoverkit.numerics.solvers.highs import highs_answer, highs_model

    lps = _random_lps(40, seed=3)

    def fresh(p):
        h, R = highs_model(p, 1e-9, None)
        h.run()
        return highs_answer(h, p.canonical, R)

    expected = [fresh(p) for p in lps]
    assert {a.status for a in expected} == {"Optimal", "Infeasible"}
    for order in (range(len(lps)), np.random.default_rng(5).permutation(len(lps))):
        for j, k in enumerate(order):
            if j % 3 == 0:  # a capped solve first: its cap must not stay
                capped = solve.LP_BACKENDS["highs"](lps[(k + 1) % len(lps)], 1e-6, 1)
                assert capped.status in ("Iteration limit reached", "Optimal", "Infeasible")
            got = solve.LP_BACKENDS["highs"](lps[k], 1e-9, None)
            want = expected[k]
            assert got.status == want.status
            for a, b in ((got.x, want.x), (got.z, want.z)):
                assert (a is None and b is None) or np.array_equal(a, b)
            assert len(got.certificates) == len(want.certificates)
            for a, b in zip(got.certificates, want.certificates, strict=True):
                assert np.array_equal(a, b)
