"""The one solver layer's rule, and forced solver failures at every call site.

An answer counts only when the backend says solved *and* the layer's own residuals pass; a
capped or failing backend gives ``solver_error`` (or :class:`SolverError`), never a verdict such
as "ok", "infeasible", "unreachable" or "no certificate".
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hoverkit import errors, static_hover
from hoverkit.alloc import SolverError, allocate, load_vehicle
from hoverkit.alloc.allocation_data import wrench_reachable
from hoverkit.alloc.tilt_allocation import reachable
from hoverkit.feasibility.force_sets.zero_moment import support_function
from hoverkit.feasibility.static.certificates import farkas_certificate
from hoverkit.feasibility.tiltable.conic import unit_set_problem
from hoverkit.model.tilting import vector_allocation
from hoverkit.numerics.solvers import answers, problems, solve, warm
from hoverkit.numerics.solvers.answers import accept_tolerance, certifies_infeasible, residuals
from hoverkit.numerics.solvers.faults import inject_fault
from hoverkit.numerics.solvers.problems import ConicProblem, LPProblem, QPProblem
from hoverkit.numerics.solvers.solve import solve_conic, solve_lp, solve_qp
from hoverkit.numerics.solvers.warm import ConicSolver
from hoverkit.vocabulary import CONIC_SOLVERS, LP_SOLVERS, QP_SOLVERS

HEX = load_vehicle("tilted-hexarotor")
DUAL = load_vehicle("dual-tilt-trirotor")
FAULTS = [
    pytest.param({"max_iterations": 1}, id="iteration-cap-1"),
    pytest.param({"status": "AlmostSolved"}, id="AlmostSolved"),
    pytest.param({"status": "solved inaccurate"}, id="solved-inaccurate"),
    pytest.param({"perturb": 1e-3}, id="wrong-x"),
]
FORCED_STATUS = [
    pytest.param({"max_iterations": 1}, id="iteration-cap-1"),
    pytest.param({"status": "NumericalError"}, id="NumericalError"),
]

# --- problems with known answers ---------------------------------------------------------------
C = np.array([-0.5, 0.25, 0.75, 2.0])
BOX_QP = QPProblem(P=np.eye(4), q=-C, lower=np.zeros(4), upper=np.ones(4))  # x = clip(C, 0, 1)
SIMPLEX_QP = QPProblem(
    P=np.eye(4), q=-C, lower=np.zeros(4), upper=np.ones(4), E=np.ones((1, 4)), e=np.array([1.3])
)
SIMPLEX_X = np.clip(C - 0.45, 0, 1)
# max x0 + x1  s.t.  x0 + 2 x1 <= 2,  x0 = x1,  0 <= x <= 5   ->   x = (2/3, 2/3)
LP = LPProblem(
    c=np.array([-1.0, -1.0]),
    lower=np.zeros(2),
    upper=np.full(2, 5.0),
    E=np.array([[1.0, -1.0]]),
    e=np.zeros(1),
    A_ub=np.array([[1.0, 2.0]]),
    b_ub=np.array([2.0]),
)
LP_X = np.array([2 / 3, 2 / 3])
# max x0 + x1 over the unit disk  ->  x = (1, 1) / sqrt 2
DISK = ConicProblem(
    q=np.array([-1.0, -1.0]),
    A=np.vstack([np.zeros((1, 2)), -np.eye(2)]),
    b=np.array([1.0, 0.0, 0.0]),
    cones=[("soc", 3)],
)
DISK_X = np.full(2, 1 / np.sqrt(2))


# --- the residual check, table-driven -----------------------------------------------------------
@pytest.mark.parametrize(
    ("problem", "x", "passes"),
    [
        (BOX_QP, np.clip(C, 0, 1), True),
        (BOX_QP, np.clip(C, 0, 1) + [0, 1e-3, 0, 0], False),  # off the optimum, inside the box
        (BOX_QP, np.array([0.0, 0.25, 0.75, 1.001]), False),  # outside the box
        (BOX_QP, np.full(4, 0.5), False),  # feasible, not optimal
        (SIMPLEX_QP, SIMPLEX_X, True),
        (SIMPLEX_QP, SIMPLEX_X + [0, 0, 1e-4, 0], False),  # breaks the equality
        (LP, LP_X, True),
        (LP, np.array([0.5, 0.5]), False),  # feasible, not optimal
        (LP, np.array([0.7, 0.7]), False),  # infeasible
        (DISK, DISK_X, True),
        (DISK, 1.001 * DISK_X, False),  # outside the disk
        (DISK, np.array([1.0, 0.0]), False),  # on the disk, not optimal
    ],
)
def test_the_residual_check_accepts_the_optimum_and_rejects_a_wrong_x(problem, x, passes):
    """Multipliers are fitted to ``x`` (zero/nonnegative rows) or taken from the optimum (the
    disk, whose dual is ``(sqrt 2, -1, -1)``)."""
    z = np.array([np.sqrt(2), -1.0, -1.0]) if problem is DISK else None
    assert residuals(problem, x, z).passes(accept_tolerance(1e-10)) is passes


@pytest.mark.parametrize(
    ("z", "certifies"),
    [
        (np.array([-1.0, 1.0, 1.0, 0.0, 0.0]), True),  # -(x0 + x1 = 3) + (x0 <= 1) + (x1 <= 1)
        (np.array([1.0, 1.0, 1.0, 0.0, 0.0]), False),  # b.z > 0
        (np.array([-1.0, 1.0, 0.0, 0.0, 0.0]), False),  # A^T z != 0
        (np.array([-1.0, 1.0, 1.0, -1.0, 0.0]), False),  # a negative multiplier of a bound
        (np.zeros(5), False),
    ],
)
def test_infeasibility_certificates_are_checked(z, certifies):
    """``x0 + x1 = 3`` in the unit box is empty; only a true Farkas vector certifies it."""
    lp = LPProblem(
        c=np.zeros(2), lower=np.zeros(2), upper=np.ones(2), E=np.ones((1, 2)), e=np.array([3.0])
    )
    assert certifies_infeasible(lp, z, 1e-8) is certifies


# --- the layer under forced faults ---------------------------------------------------------------
@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_qp_layer_faults_are_solver_errors(fault, solver):
    if solver == "active-set" and fault == {"max_iterations": 1}:
        pytest.skip("the active set solves this box QP in its first iteration (exact)")
    problem = BOX_QP if solver == "active-set" else SIMPLEX_QP
    with inject_fault(**fault) as injected:
        sol = solve_qp(problem, solver=solver)
    assert injected.solves == 1
    assert sol.status == "solver_error" and sol.x is None
    assert sol.backend_status in sol.message and "residuals" in sol.message


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_lp_layer_faults_are_solver_errors(fault, solver):
    with inject_fault(**fault):
        sol = solve_lp(LP, solver=solver)
    assert sol.status == "solver_error" and sol.x is None
    assert repr(sol.backend_status) in sol.message


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("solver", CONIC_SOLVERS)
def test_conic_layer_faults_are_solver_errors(fault, solver):
    with inject_fault(**fault):
        sol = solve_conic(DISK, solver=solver)
        again = ConicSolver(DISK, solver=solver).solve()
    assert sol.status == again.status == "solver_error"


@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_the_backends_own_solved_status_still_answers(solver):
    """``status=<solved string>`` leaves the decision to the residual check: still optimal."""
    problem = BOX_QP if solver == "active-set" else SIMPLEX_QP
    with inject_fault(status=solve.STATUS_WORDS[solver][0][0]):
        sol = solve_qp(problem, solver=solver)
    assert sol.status == "optimal"
    assert sol.primal_residual < 1e-8 and sol.dual_residual < 1e-8


def test_faults_stay_inside_the_block():
    with inject_fault(max_iterations=1):
        assert solve_lp(LP).status == "solver_error"
    assert solve_lp(LP).status == "optimal"


@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_a_forced_infeasible_status_without_a_certificate_is_an_error(solver):
    """A feasible LP reported infeasible: its certificate does not check."""
    status = solve.STATUS_WORDS[solver][1][0]
    with inject_fault(status=status):
        sol = solve_lp(LP, solver=solver)
    assert sol.status == "solver_error" and "certificate does not check" in sol.message


def test_solution_carries_status_and_residuals():
    sol = solve_lp(LP)
    assert sol.status == "optimal" and sol.backend_status == "Optimal"
    np.testing.assert_allclose(sol.x, LP_X, atol=1e-9)
    assert sol.primal_residual <= 1e-9 and sol.dual_residual <= 1e-9 and sol.gap <= 1e-9


def test_solve_conic_takes_clarabel_cone_objects():
    """The form of ``hoverkit.feasibility.static.hover_polytope.low_thrust_socp``."""
    import clarabel

    problem = ConicProblem(q=DISK.q, A=DISK.A, b=DISK.b, cones=[clarabel.SecondOrderConeT(3)])
    assert problem.cones == (("soc", 3),)
    sol = solve_conic(problem, tolerance=1e-11)
    assert sol.status == "optimal"
    np.testing.assert_allclose(sol.x, DISK_X, atol=1e-8)


def test_conic_solver_reuses_its_instance_for_new_costs():
    solver = ConicSolver(DISK)
    first = solver.solve()
    second = solver.solve(np.array([-1.0, 0.0]))
    np.testing.assert_allclose(first.x, DISK_X, atol=1e-8)
    np.testing.assert_allclose(second.x, [1.0, 0.0], atol=1e-7)
    assert second.status == "optimal"


# --- call sites ----------------------------------------------------------------------------------
@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize(
    ("method", "solver"),
    [("wls", "clarabel"), ("wls", "osqp"), ("priority", "clarabel"), ("direct", "clarabel")],
)
def test_allocate_reports_solver_error_not_ok(fault, method, solver):
    """With the backend capped at one iteration ``allocate`` once returned "ok" with u = 0."""
    with inject_fault(**fault):
        result = allocate(HEX, [0, 0, 25, 0, 0, 0.5], method=method, solver=solver)
    assert result.status == "solver_error"
    assert "status" in result.message and "residuals" in result.message
    assert np.all(np.isnan(result.thrust)) and result.kkt_residual is None


@pytest.mark.parametrize("fault", FORCED_STATUS)
def test_allocate_with_the_active_set_backend(fault):
    with inject_fault(**fault):
        result = allocate(HEX, [0, 0, 25, 0, 0, 0.5], solver="active-set")
    if fault == {"max_iterations": 1}:
        assert result.status in ("solver_error", "ok")  # an exact first iteration is an answer
    else:
        assert result.status == "solver_error"


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("method", ["wls", "priority", "direct"])
def test_tiltable_allocation_reports_solver_error(fault, method):
    with inject_fault(**fault):
        result = allocate(DUAL, [0, 0, 9.81, 0, 0, 0], method=method)
    assert result.status == "solver_error" and "SOCP" in result.message


@pytest.mark.parametrize("fault", FAULTS)
def test_wrench_reachable_raises_instead_of_unreachable(fault):
    A = np.asarray(HEX.wrench_matrix)
    w = np.array([0, 0, HEX.weight, 0, 0, 0])
    assert wrench_reachable(A, HEX.lower, HEX.upper, w) is True
    with inject_fault(**fault), pytest.raises(SolverError, match="reachable"):
        wrench_reachable(A, HEX.lower, HEX.upper, w)


@pytest.mark.parametrize("fault", FAULTS)
def test_tilt_reachable_raises_instead_of_unreachable(fault):
    va = vector_allocation(DUAL)
    w = np.array([0, 0, 9.81, 0, 0, 0])
    assert reachable(va, w) is True
    with inject_fault(**fault), pytest.raises(SolverError, match="reachable"):
        reachable(va, w)


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_farkas_certificate_raises_instead_of_no_certificate(fault, solver):
    """The certificate is the emptiness LP's checked infeasibility certificate: a capped LP,
    a status that is not the backend's "infeasible", or a moved certificate (``perturb``: it no
    longer checks) is a SolverError, never "no certificate"."""
    moment = np.array([[1.0, -1.0], [0.0, 0.0], [0.0, 0.0]])
    lo, hi = np.array([2.0, 0.0]), np.array([3.0, 1.0])
    assert farkas_certificate(moment, lo, hi, solver=solver) is not None
    with inject_fault(**fault), pytest.raises(SolverError, match="Farkas"):
        farkas_certificate(moment, lo, hi, solver=solver)


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_static_verdict_without_its_certificate_is_a_solver_error(fault, solver):
    """The collinear hexarotor without rotor 2 has no zero-moment input within H; when its
    emptiness LP is not answered the verdict is ``solver_error``, never "infeasible" without
    the certificate it owes."""
    v = load_vehicle("collinear-hexarotor").without({2})
    assert "farkas_certificate" in static_hover(v, solver=solver).evidence
    with inject_fault(**fault):
        s = static_hover(v, solver=solver)
    assert s.status == "solver_error" and s.reason == "solver_failed"
    assert "Farkas" in s.evidence["message"] and "farkas_certificate" not in s.evidence


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("solver", LP_SOLVERS)
def test_support_function_raises_instead_of_an_empty_set(fault, solver):
    exact = support_function(HEX, [0, 0, 1], solver=solver)
    assert exact.status == "optimal"
    try:
        with inject_fault(**fault):
            capped = support_function(HEX, [0, 0, 1], solver=solver)
    except SolverError as exc:
        assert "support" in str(exc)
    else:  # HiGHS may finish this LP within one simplex iteration: then it is the answer
        assert fault == {"max_iterations": 1} and solver == "highs"
        assert capped.status == "optimal" and capped.value == pytest.approx(exact.value)


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("solver", CONIC_SOLVERS)
def test_tiltable_unit_set_socp_raises_instead_of_infeasible(fault, solver):
    va = vector_allocation(DUAL)
    problem = unit_set_problem(va, va.moment_rows, np.zeros(3))
    q = np.zeros(problem.n)
    q[: va.m] = -(va.force_rows.T @ np.array([0.0, 0.0, 1.0]))
    conic = ConicSolver(problem, solver=solver)
    z = conic.solve(q).answer("a tiltable-unit SOCP")
    assert z is not None and z.shape == (problem.n,)
    with inject_fault(**fault), pytest.raises(SolverError, match="tiltable-unit SOCP"):
        conic.solve(q).answer("a tiltable-unit SOCP")


# --- the command line ----------------------------------------------------------------------------
@pytest.mark.parametrize("fault", FORCED_STATUS)
def test_cli_allocate_prints_the_solver_error_and_exits_3(cli, fault):
    with inject_fault(**fault):
        code, out, _ = cli("allocate", "tilted-hexarotor", "--wrench", "0,0,25,0,0,0.5", "--json")
    assert code == 3
    record = json.loads(out)
    assert record["status"] == "solver_error"
    assert "residuals" in record["message"] and set(record["u"].values()) == {None}
    with inject_fault(**fault):
        code, out, _ = cli("allocate", "tilted-hexarotor", "--wrench", "0,0,25,0,0,0.5")
    assert code == 3 and "solver_error" in out and "residuals" in out


def test_cli_allocate_json_with_osqp_is_one_object(capfd):
    """OSQP's C code prints a polishing note on file descriptor 1; it is captured per call."""
    from hoverkit.cli.main import main

    capfd.readouterr()
    code = main(["allocate", "tilted-hexarotor", "--wrench", "hover", "--solver", "osqp", "--json"])
    out, _ = capfd.readouterr()
    assert code == 0
    assert json.loads(out)["status"] == "ok"
    assert "Polishing" not in out


# --- tiltable hover: the direction search and the unit sets ---------------------------------------
@pytest.mark.parametrize("fault", FORCED_STATUS[:1] + [pytest.param({"status": "AlmostSolved"})])
def test_tiltable_hover_is_a_solver_error_not_infeasible(fault):
    """Every SOCP capped: the hover through A' is ``solver_error``, never "does not hover"."""
    from hoverkit.feasibility.tiltable.hover import tiltable_static_hover

    with inject_fault(**fault):
        res = tiltable_static_hover(DUAL.without((3,)))
    assert res.status == "solver_error" and not res.feasible
    assert "status" in res.reason and "residuals" in res.reason


def _failing_search(monkeypatch, fault):
    """Faults in the direction search only: the witness along body z is still answered."""
    from hoverkit.feasibility.tiltable import hover as tiltable

    class FailingOracle(tiltable.SupportOracle):
        def __call__(self, d):
            with inject_fault(**fault):
                return super().__call__(d)

    monkeypatch.setattr(tiltable, "SupportOracle", FailingOracle)


@pytest.mark.parametrize("fault", [{"max_iterations": 1}, {"status": "AlmostSolved"}])
def test_tiltable_direction_search_failure_is_not_no_direction(monkeypatch, fault):
    """With rotor 3 failed the weight does not fit along body z (2.38 N < 9.81 N): the search
    decides, and a search that was not answered once gave "infeasible"."""
    from hoverkit.feasibility.tiltable.hover import tiltable_static_hover

    vehicle = DUAL.without((3,))
    assert tiltable_static_hover(vehicle).feasible
    _failing_search(monkeypatch, fault)
    res = tiltable_static_hover(vehicle)
    assert res.status == "solver_error", res.reason
    assert "SOCP" in res.reason


def test_tiltable_search_failure_is_unanswered_in_audit_and_check(monkeypatch, cli):
    from hoverkit.feasibility.audit import check_case
    from hoverkit.feasibility.authority.classes import critically_statically_hoverable

    _failing_search(monkeypatch, {"max_iterations": 1})
    vehicle = DUAL.without((3,))
    case = check_case(vehicle)
    assert case.tiltable.status == "solver_error"
    assert not case.answered and case.status == "solver_error" and case.verdict == "solver_error"
    assert "SOCP" in case.message
    assert critically_statically_hoverable(vehicle).csh is None
    code, out, _ = cli("check", "dual-tilt-trirotor", "--failed", "3", "--json")
    assert code == 3
    record = json.loads(out)
    assert record["status"] == "solver_error"
    code, out, _ = cli("check", "dual-tilt-trirotor", "--failed", "3")
    assert code == 3 and "tilting NOT ANSWERED" in out and "even tilting" not in out


def _hull_unit():
    from hoverkit.model.vehicle import Rotor, Vehicle

    rotor = Rotor(
        id=1,
        position=(0.2, 0.0, 0.0),
        axis=(0.0, 0.0, 1.0),
        spin=1,
        drag_to_thrust=0.01,
        thrust=(0.0, 5.0),
        hover=(0.0, 5.0),
        tilt_axes=("radial", "tangential"),
        tilt_range=((-0.5, 0.5), (-0.5, 0.5)),
    )
    unit = vector_allocation(
        Vehicle(name="unit", mass=1.0, inertia=(0.01, 0.01, 0.01), rotors=(rotor,))
    ).units[0]
    assert unit.set_kind == "points"
    return unit


def test_sampled_hull_membership_is_an_lp_of_the_layer():
    """The distance [N] to the hull of a ``points`` unit: 0 inside, the gap outside."""
    from hoverkit.model.tilting import hull_distance

    unit = _hull_unit()
    p = unit.points
    far = p[np.argmax(np.linalg.norm(p, axis=1))]
    assert unit.contains(p.mean(axis=0)) and unit.contains(far)
    assert unit.contains(far * (1 + 1e-9)) and not unit.contains(far * 1.01)
    assert hull_distance(p, p.mean(axis=0)) == pytest.approx(0.0, abs=1e-9)
    assert hull_distance(p, p[0] + [10.0, 0.0, 0.0]) >= 10.0 - np.ptp(p[:, 0]) - 1e-9


@pytest.mark.parametrize("fault", FAULTS)
def test_sampled_hull_membership_raises_instead_of_not_contained(fault):
    unit = _hull_unit()
    inside = unit.points.mean(axis=0)
    with inject_fault(**fault), pytest.raises(SolverError, match="hull"):
        unit.contains(inside)


# --- LPSolver, the direction search, the default hover direction ----------------------------------
def test_lp_solver_updates_cost_and_rhs_and_answers_as_solve_lp():
    solver = warm.LPSolver(LP)
    np.testing.assert_allclose(solver.solve().x, LP_X, atol=1e-9)
    # x0 = x1 + 0.3: max x0 + x1 s.t. x0 + 2 x1 <= 2 -> x1 = 1.7 / 3
    moved = solver.solve(e=np.array([0.3]))
    np.testing.assert_allclose(moved.x, [2.0 / 3 + 0.2, 1.7 / 3], atol=1e-9)
    cost = solver.solve(c=np.array([-1.0, 0.0]))  # the last e is kept
    assert cost.status == "optimal" and cost.x[0] == pytest.approx(2.0 / 3 + 0.2)
    empty = solver.solve(e=np.array([10.0]))  # x0 - x1 = 10 with x in [0, 5]
    assert empty.status == "infeasible"
    with pytest.raises(errors.OptionError, match="LPSolver"):
        solver.solve(e=np.zeros(2))


@pytest.mark.parametrize("fault", FAULTS)
def test_lp_solver_faults_are_solver_errors(fault):
    solver = warm.LPSolver(LP)
    assert solver.solve().optimal
    with inject_fault(**fault):
        sol = solver.solve(e=np.array([0.1]))
    assert sol.status == "solver_error" and sol.x is None
    assert solver.solve(e=np.array([0.1])).optimal  # outside the block: answered again


@pytest.mark.parametrize("fault", FAULTS[:2])
def test_direction_search_raises_instead_of_no_hover(fault):
    """A directional LP that was not answered once read as "no hover along d" (-inf)."""
    from hoverkit.feasibility.static.direction_search import (
        DirectionalMarginLP,
        SupportPointLP,
        search_directions,
    )
    from hoverkit.feasibility.static.hover_polytope import build_hover_problem

    problem = build_hover_problem(HEX)
    lp, support = DirectionalMarginLP(problem), SupportPointLP(problem)
    up = np.array([0.0, 0.0, 1.0])
    exact = support.point(up)
    assert np.isfinite(lp.margin(up)[0]) and exact is not None
    with inject_fault(**fault):
        with pytest.raises(SolverError, match="hover direction"):
            lp.margin(up)
        with pytest.raises(SolverError, match="hover direction"):
            lp.penalized(up)
        with pytest.raises(SolverError):
            search_directions(problem, samples=20)
        try:
            capped = support.point(up)
        except SolverError as exc:
            assert "support point" in str(exc)
        else:  # HiGHS may finish this LP within one simplex iteration: then it is the answer
            assert fault == {"max_iterations": 1}
            np.testing.assert_allclose(capped, exact, atol=1e-9)


def test_direction_search_no_hover_is_certified():
    """Sideways the hexarotor cannot hold its weight: a certified infeasible LP, -inf."""
    from hoverkit.feasibility.static.direction_search import DirectionalMarginLP
    from hoverkit.feasibility.static.hover_polytope import build_hover_problem

    lp = DirectionalMarginLP(build_hover_problem(load_vehicle("hummingbird")))
    assert lp.margin(np.array([1.0, 0.0, 0.0])) == (-np.inf, None)


@pytest.mark.parametrize("fault", FAULTS[:2])
def test_default_hover_direction_raises_instead_of_stopping(fault):
    from hoverkit.feasibility.authority.moment_set import default_hover_direction

    d = default_hover_direction(HEX)
    assert np.linalg.norm(d) == pytest.approx(1.0)
    with inject_fault(**fault), pytest.raises(SolverError, match="centred"):
        default_hover_direction(HEX)


# --- the compiled residual check against its numpy form -------------------------------------------
def test_compiled_residuals_equal_the_projection_form():
    """Random cones, points and duals (some slacks inside ``K``): the compiled check, its
    numpy fallback and the definition (projections onto ``K`` and ``K*``) agree."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        kinds = rng.choice(["zero", "nonneg", "soc"], size=int(rng.integers(1, 5)))
        cones = tuple(
            (str(k), int(rng.integers(2, 5)) if k == "soc" else int(rng.integers(1, 4)))
            for k in kinds
        )
        m, n = sum(k for _, k in cones), int(rng.integers(1, 6))
        A, x, z = rng.normal(size=(m, n)), rng.normal(size=n), rng.normal(size=m)
        b = rng.normal(size=m)
        if rng.uniform() < 0.4:
            b = A @ x + answers.project(rng.normal(size=m), cones)
        L = rng.normal(size=(n, n))
        P = L @ L.T if rng.uniform() < 0.5 else None
        c = problems.Canonical(P=P, q=rng.normal(size=n), A=A, b=b, cones=cones)
        r = b - A @ x
        s = answers.project(r, cones)
        grad = c.q + A.T @ z + (P @ x if P is not None else 0.0)
        gap = 0.0
        for kind, block in answers.cone_blocks(
            cones
        ):  # per nonnegative row, per second-order block
            if kind == "nonneg":
                gap += float(np.abs(s[block] * z[block]).sum())
            elif kind == "soc":
                gap += abs(float(s[block] @ z[block]))
        expected = (
            np.abs(r - s).max(),
            max(np.abs(grad).max(), np.abs(z - answers.project(z, cones, dual=True)).max()),
            gap,
        )
        for res in (answers.canonical_residuals(c, x, z), answers.numpy_residuals(c, x, z)):
            np.testing.assert_allclose((res.primal, res.dual, res.gap), expected, atol=1e-12)
