"""Force set, ODL and static hover of vehicles with tiltable units, through A' (Hamandi et al.).

With the vector allocation matrix ``A'`` (:func:`hoverkit.alloc.tilting.vector_allocation`) the
wrench is linear in the stacked unit coordinates ``x`` (``V'``), each in a set ``C_i``: a segment,
a disk or wedge, a ball, or a sampled hull.  The zero-moment force set (eq. 12)

    F = {A'_f x : A'_m x = 0, x_i in C_i}

is convex when every ``C_i`` is (thrust lower bound 0 and tilt ranges of at most 180 deg, or a
full circle / sphere); otherwise the sets used are convex hulls and so is the answer (``exact``
is then False).  Its support function ``h(d)`` is an SOCP, solved through clarabel's own API with
one factorisation pattern reused for every direction (``solver="clarabel"``) or through cvxpy
(``solver="cvxpy"``, slower, for cross-checks).  The ODL is ``min_{|d|=1} h(d)``, bounded from
both sides by :func:`hoverkit.feasibility.force_set.radius_from_support`.

Static hover (eq. 15-17): ``rank A'_m = 3`` and the weight fits in ``F``: some ``x`` with
``A'_f x = m g d``, ``A'_m x = 0``; the witness minimises the largest unit thrust and is checked
against the nonlinear model (eq. 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from hoverkit.alloc import OptionError, SolverError, Vehicle
from hoverkit.alloc.tilting import VectorAllocation, unit_wrench, vector_allocation

from .force_set import RadiusBound, _row_reduce, bounded_vehicle, radius_from_support

CONIC_SOLVERS = ("clarabel", "cvxpy")
RANK_TOL = 1e-9


def numeric_rank(matrix: np.ndarray, tol: float = RANK_TOL) -> int:
    """Rank with singular values below ``tol * max(1, s_max)`` counted as zero."""
    matrix = np.atleast_2d(matrix)
    if matrix.size == 0:
        return 0
    s = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(s > tol * max(1.0, s[0])))


def force_span_rank(alloc: VectorAllocation) -> int:
    """``rank(A'_f B'_m)`` with ``B'_m`` a basis of ``ker A'_m`` (Hamandi eq. 17, Prop. 1): the
    dimension of the span of the zero-moment forces (< 3: the force set is flat, ODL 0)."""
    from scipy.linalg import null_space

    basis = null_space(alloc.moment_rows, rcond=RANK_TOL)
    return numeric_rank(alloc.force_rows @ basis) if basis.size else 0


# --- the conic data: build, then solve ---------------------------------------------------------


@dataclass(frozen=True)
class ConicData:
    """``min q . z  s.t.  A z + s = b, s in cones`` over ``z = [x; lambdas; (tau)]`` (clarabel's
    standard form), built from ``E x = e``, ``x_i in C_i``.

    ``cones`` lists ``("zero", k)``, ``("nonneg", k)`` and ``("soc", k)`` row blocks in order.
    ``n_x`` is the length of ``x``; ``tau`` the index of the min-max variable (or None).
    """

    A: sp.csc_matrix
    b: np.ndarray
    cones: tuple[tuple[str, int], ...]
    n_var: int
    n_x: int
    tau: int | None


def build_conic(
    alloc: VectorAllocation, E: np.ndarray, e: np.ndarray, *, minmax: bool = False
) -> ConicData | None:
    """Constraints ``E x = e``, ``x_i in C_i`` in clarabel's form; None if ``E x = e`` is
    inconsistent.  With ``minmax`` a variable ``tau >= ||x_i||`` (``|x_i|`` for fixed units) is
    appended, to minimise the largest unit thrust."""
    reduced = _row_reduce(E, e)
    if reduced is None:
        return None
    Er, er = reduced
    m = alloc.m
    n_lam = sum(len(u.points) for u in alloc.units if u.points is not None)
    n_var = m + n_lam + (1 if minmax else 0)
    tau = m + n_lam if minmax else None
    zero_rows, zero_b, nn_rows, nn_b, soc_blocks = [], [], [], [], []

    def row(cols: dict[int, float]) -> np.ndarray:
        r = np.zeros(n_var)
        for k, v in cols.items():
            r[k] += v
        return r

    for k in range(Er.shape[0]):
        zero_rows.append(np.concatenate([Er[k], np.zeros(n_var - m)]))
        zero_b.append(er[k])
    lam = m
    for unit, sl in zip(alloc.units, alloc.slices, strict=True):
        idx = list(range(sl.start, sl.stop))
        G, h = unit.inequalities
        for gi, hi in zip(G, h, strict=True):
            nn_rows.append(row(dict(zip(idx, gi, strict=True))))
            nn_b.append(hi)
        if unit.points is not None:
            P = unit.points
            lam_idx = list(range(lam, lam + len(P)))
            lam += len(P)
            for c in range(unit.width):  # x_i - P^T lambda = 0
                cols = {idx[c]: 1.0}
                cols.update({j: -P[q, c] for q, j in enumerate(lam_idx)})
                zero_rows.append(row(cols))
                zero_b.append(0.0)
            zero_rows.append(row({j: 1.0 for j in lam_idx}))
            zero_b.append(1.0)
            for j in lam_idx:
                nn_rows.append(row({j: -1.0}))
                nn_b.append(0.0)
        if unit.norm_bound is not None:
            block = [row({}), *[row({i: -1.0}) for i in idx]]
            soc_blocks.append((block, [unit.norm_bound] + [0.0] * len(idx)))
        if minmax:
            if unit.kind == "fixed":
                nn_rows += [row({idx[0]: 1.0, tau: -1.0}), row({idx[0]: -1.0, tau: -1.0})]
                nn_b += [0.0, 0.0]
            else:
                block = [row({tau: -1.0}), *[row({i: -1.0}) for i in idx]]
                soc_blocks.append((block, [0.0] * (len(idx) + 1)))
    rows = zero_rows + nn_rows + [r for blk, _ in soc_blocks for r in blk]
    rhs = zero_b + nn_b + [v for _, bb in soc_blocks for v in bb]
    cones = []
    if zero_rows:
        cones.append(("zero", len(zero_rows)))
    if nn_rows:
        cones.append(("nonneg", len(nn_rows)))
    cones += [("soc", len(blk)) for blk, _ in soc_blocks]
    A = sp.csc_matrix(np.array(rows).reshape(len(rows), n_var))
    return ConicData(A, np.array(rhs, dtype=float), tuple(cones), n_var, m, tau)


def _clarabel_cones(cones):
    import clarabel

    make = {
        "zero": clarabel.ZeroConeT,
        "nonneg": clarabel.NonnegativeConeT,
        "soc": clarabel.SecondOrderConeT,
    }
    return [make[kind](k) for kind, k in cones]


class _ClarabelBackend:
    """One clarabel solver per problem; ``solve(q)`` updates the cost and re-solves."""

    def __init__(self, data: ConicData):
        import clarabel

        self._status_ok = ("Solved", "AlmostSolved")
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False
        settings.tol_gap_abs = settings.tol_gap_rel = 1e-9
        settings.tol_feas = 1e-9
        self._data = data
        self._solver = None
        self._settings = settings
        self._clarabel = clarabel

    def solve(self, q: np.ndarray) -> tuple[str, np.ndarray | None]:
        try:
            if self._solver is None:
                d = self._data
                self._solver = self._clarabel.DefaultSolver(
                    sp.csc_matrix((d.n_var, d.n_var)),
                    q,
                    d.A,
                    d.b,
                    _clarabel_cones(d.cones),
                    self._settings,
                )
            else:
                self._solver.update(q=q)
            sol = self._solver.solve()
        except Exception as exc:  # the backend's own error, chained
            raise SolverError(f"clarabel: {exc}") from exc
        status = str(sol.status)
        if "Infeasible" in status:
            return "infeasible", None
        if status not in self._status_ok:
            raise SolverError(f"clarabel: status {status}")
        return "optimal", np.array(sol.x)


class _CvxpyBackend:
    """The same problem through cvxpy (clarabel underneath), with ``q`` a parameter."""

    def __init__(self, data: ConicData):
        import cvxpy as cp

        self._cp = cp
        z = cp.Variable(data.n_var)
        self._q = cp.Parameter(data.n_var)
        cons, start = [], 0
        A = data.A.toarray()
        for kind, k in data.cones:
            Ab, bb = A[start : start + k], data.b[start : start + k]
            s = bb - Ab @ z
            if kind == "zero":
                cons.append(s == 0)
            elif kind == "nonneg":
                cons.append(s >= 0)
            else:
                cons.append(cp.SOC(s[0], s[1:]))
            start += k
        self._z = z
        self._problem = cp.Problem(cp.Minimize(self._q @ z), cons)

    def solve(self, q: np.ndarray) -> tuple[str, np.ndarray | None]:
        self._q.value = np.asarray(q, dtype=float)
        try:
            self._problem.solve(solver=self._cp.CLARABEL)
        except self._cp.error.SolverError as exc:
            raise SolverError(f"cvxpy: {exc}") from exc
        status = self._problem.status
        if status in ("infeasible", "infeasible_inaccurate"):
            return "infeasible", None
        if status not in ("optimal", "optimal_inaccurate"):
            raise SolverError(f"cvxpy: status {status}")
        return "optimal", np.array(self._z.value)


_BACKENDS = {"clarabel": _ClarabelBackend, "cvxpy": _CvxpyBackend}


def conic_backend(data: ConicData, solver: str):
    """The backend object for ``solver`` (``"clarabel"`` or ``"cvxpy"``)."""
    if solver not in _BACKENDS:
        raise OptionError(f"solver {solver!r} is unknown; use one of {', '.join(CONIC_SOLVERS)}")
    return _BACKENDS[solver](data)


class SupportOracle:
    """``h(d) = max {d . G x : E x = e, x_i in C_i}`` and its maximiser, one SOCP per call.

    ``oracle(d) -> (h, G x*)``; ``last_x`` holds the last maximiser.  ``G`` is 3 x m.
    """

    def __init__(
        self,
        alloc: VectorAllocation,
        G: np.ndarray,
        E: np.ndarray,
        e: np.ndarray,
        *,
        solver: str = "clarabel",
    ):
        self.alloc = alloc
        self.G = np.asarray(G, dtype=float)
        self.data = build_conic(alloc, E, e)
        self.feasible = self.data is not None
        self._backend = conic_backend(self.data, solver) if self.feasible else None
        self.last_x: np.ndarray | None = None
        self.calls = 0

    def __call__(self, d: np.ndarray) -> tuple[float, np.ndarray]:
        if not self.feasible:
            raise SolverError("the constraints E x = e are inconsistent")
        q = np.zeros(self.data.n_var)
        q[: self.data.n_x] = -(self.G.T @ np.asarray(d, dtype=float))
        status, z = self._backend.solve(q)
        self.calls += 1
        if z is None:
            self.feasible = False
            raise SolverError("the set is empty (no input satisfies the constraints)")
        x = z[: self.data.n_x]
        self.last_x = x
        y = self.G @ x
        return float(np.asarray(d, dtype=float) @ y), y


def force_oracle(
    vehicle: Vehicle, *, bounds: str = "thrust", solver: str = "clarabel"
) -> SupportOracle:
    """The support oracle of the zero-moment force set ``{A'_f x : A'_m x = 0}``."""
    alloc = vector_allocation(bounded_vehicle(vehicle, bounds))
    return SupportOracle(alloc, alloc.force_rows, alloc.moment_rows, np.zeros(3), solver=solver)


def support_value(
    vehicle: Vehicle, direction, *, bounds: str = "thrust", solver: str = "clarabel"
) -> float:
    """``h(d)`` of the zero-moment force set of any vehicle (fixed or tiltable) [N]."""
    return force_oracle(vehicle, bounds=bounds, solver=solver)(np.asarray(direction, float))[0]


# --- the force set and its ODL -----------------------------------------------------------------


@dataclass(frozen=True)
class TiltableForceSet:
    """The zero-moment force set of a vehicle through A', with certified ODL bounds.

    Attributes
    ----------
    status : str
        ``"ok"`` or ``"empty"`` (no input gives zero moment).
    odl_n : float
        The ODL [N] (the upper bound: attained within ``gap_n`` by direction ``direction``).
    lower_n, upper_n, gap_n : float
        Certified bounds ``lower <= ODL <= upper`` [N] and their difference.
    direction : (3,) array
        The worst direction found (unit, body frame).
    exact : bool
        False when a unit's set is not convex: the numbers are then for the convex hull.
    points : (p, 3) array
        Support points of ``F`` (an inner polytope; for plots) [N].
    radius_n : float
        ``max |f|`` over the support points (how far ``F`` reaches) [N].
    evaluations : int
        Support-function SOCPs solved.
    """

    status: str
    odl_n: float
    lower_n: float
    upper_n: float
    gap_n: float
    direction: np.ndarray
    exact: bool
    points: np.ndarray
    radius_n: float
    weight_n: float
    evaluations: int
    bound: RadiusBound | None = field(default=None, repr=False)

    @property
    def odl_over_weight(self) -> float:
        """``ODL / (m g)``."""
        return self.odl_n / self.weight_n

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "status": self.status,
            "odl_n": self.odl_n,
            "odl_lower_n": self.lower_n,
            "odl_upper_n": self.upper_n,
            "odl_gap_n": self.gap_n,
            "odl_over_weight": self.odl_over_weight,
            "weight_n": self.weight_n,
            "direction": self.direction.tolist(),
            "exact": self.exact,
            "max_force_n": self.radius_n,
            "evaluations": self.evaluations,
        }


def unit_thrust_sum(vehicle: Vehicle) -> float:
    """``sum_i max |u_i|``: a bound on ``|f|`` over the force set (for the Lipschitz bound)."""
    return float(sum(max(abs(r.thrust[0]), abs(r.thrust[1])) for r in vehicle.rotors))


def tiltable_force_set(
    vehicle: Vehicle,
    *,
    tol: float | None = None,
    bounds: str = "thrust",
    solver: str = "clarabel",
    initial: int = 98,
    max_evaluations: int = 3000,
) -> TiltableForceSet:
    """The zero-moment force set through A' and its ODL with a certified gap.

    Parameters
    ----------
    tol : float, optional
        Target gap ``upper - lower`` [N]; default ``1e-4 u_max`` (largest unit thrust).
    bounds : {"thrust", "hover"}
        Input bounds used for the thrust of each unit.
    solver : {"clarabel", "cvxpy"}
        The SOCP backend.
    initial : int
        Fibonacci directions sampled before the local refinement.
    """
    veh = bounded_vehicle(vehicle, bounds)
    u_max = max(max(abs(r.thrust[0]), abs(r.thrust[1])) for r in veh.rotors)
    tol = 1e-4 * u_max if tol is None else float(tol)
    if tol <= 0:
        raise OptionError(f"tol {tol!r} N must be > 0")
    oracle = force_oracle(vehicle, bounds=bounds, solver=solver)
    exact = oracle.alloc.exact
    nothing = np.zeros((0, 3))
    if not oracle.feasible:
        return TiltableForceSet(
            "empty",
            0.0,
            0.0,
            0.0,
            0.0,
            np.array([0.0, 0.0, 1.0]),
            exact,
            nothing,
            0.0,
            vehicle.weight,
            0,
        )
    flat = force_span_rank(oracle.alloc) < 3
    if flat:  # F lies in a plane or a line (rank A'_f B'_m < 3): the ODL is 0 exactly
        tol = math.inf
    try:
        bound = radius_from_support(
            oracle,
            radius_bound=unit_thrust_sum(veh),
            tol=tol,
            initial=initial,
            max_evaluations=max_evaluations,
        )
    except SolverError:
        if oracle.feasible:
            raise
        return TiltableForceSet(
            "empty",
            0.0,
            0.0,
            0.0,
            0.0,
            np.array([0.0, 0.0, 1.0]),
            exact,
            nothing,
            0.0,
            vehicle.weight,
            oracle.calls,
        )
    radius = float(np.linalg.norm(bound.points, axis=1).max())
    if flat:
        return TiltableForceSet(
            "ok",
            0.0,
            0.0,
            0.0,
            0.0,
            bound.direction,
            exact,
            bound.points,
            radius,
            vehicle.weight,
            bound.evaluations,
            bound,
        )
    return TiltableForceSet(
        "ok",
        bound.value,
        bound.lower,
        bound.upper,
        bound.gap,
        bound.direction,
        exact,
        bound.points,
        radius,
        vehicle.weight,
        bound.evaluations,
        bound,
    )


# --- static hover through A' (eq. 15-17) -------------------------------------------------------


def orientation_of(direction: np.ndarray) -> tuple[float, float]:
    """Roll and pitch ``(phi, theta)`` [rad] that put body ``direction`` up (ZYX, yaw 0):
    ``R^T e3 = (-sin theta, cos theta sin phi, cos theta cos phi)``."""
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return math.atan2(d[1], d[2]), math.asin(max(-1.0, min(1.0, -d[0])))


def hover_direction(roll: float, pitch: float) -> np.ndarray:
    """Body-frame direction of world up at roll ``phi``, pitch ``theta`` [rad] (ZYX, yaw 0)."""
    return np.array(
        [-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll)]
    )


@dataclass(frozen=True)
class TiltableHoverResult:
    """Static hover of a vehicle through A' (Hamandi eq. 15-17), with its witness.

    ``thrust`` ``{id: N}`` and ``angles`` ``{id: (alpha, beta)}`` [rad] realise force ``m g
    direction`` (body frame) with zero moment; ``residual_force_n``/``residual_moment_nm`` are
    those of the nonlinear model (eq. 2) at the witness.  ``roll``/``pitch`` [rad] is an attitude
    that puts ``direction`` up.  ``max_thrust_n`` is the largest unit thrust (minimised).
    """

    status: str
    direction: np.ndarray | None
    thrust: dict[int, float]
    angles: dict[int, tuple[float, float]]
    x: np.ndarray | None
    max_thrust_n: float
    residual_force_n: float
    residual_moment_nm: float
    rank_moment: int
    exact: bool
    reason: str
    weight_n: float

    @property
    def feasible(self) -> bool:
        """Whether the vehicle can hover statically."""
        return self.status == "feasible"

    @property
    def orientation(self) -> tuple[float, float] | None:
        """``(roll, pitch)`` [rad] of a hover attitude (None when not hoverable)."""
        return None if self.direction is None else orientation_of(self.direction)

    def to_dict(self) -> dict:
        """JSON-ready summary (angles in degrees where the key says ``_deg``)."""
        ori = self.orientation
        return {
            "status": self.status,
            "reason": self.reason,
            "exact": self.exact,
            "direction": None if self.direction is None else self.direction.tolist(),
            "roll_deg": None if ori is None else math.degrees(ori[0]),
            "pitch_deg": None if ori is None else math.degrees(ori[1]),
            "thrust_n": {str(k): v for k, v in self.thrust.items()},
            "alpha_deg": {str(k): math.degrees(a) for k, (a, _) in self.angles.items()},
            "beta_deg": {str(k): math.degrees(b) for k, (_, b) in self.angles.items()},
            "max_thrust_n": self.max_thrust_n,
            "residual_force_n": self.residual_force_n,
            "residual_moment_nm": self.residual_moment_nm,
            "rank_moment": self.rank_moment,
            "weight_n": self.weight_n,
        }


def hover_witness(
    vehicle: Vehicle, direction, *, alloc: VectorAllocation | None = None, solver: str = "clarabel"
) -> tuple[str, np.ndarray | None]:
    """``x`` with ``A' x = (m g d, 0)``, ``x_i in C_i``, minimising the largest unit thrust
    (one SOCP); ``("infeasible", None)`` when the weight does not fit in that direction."""
    alloc = alloc or vector_allocation(vehicle)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    data = build_conic(
        alloc, alloc.matrix, np.concatenate([vehicle.weight * d, np.zeros(3)]), minmax=True
    )
    if data is None:
        return "infeasible", None
    q = np.zeros(data.n_var)
    q[data.tau] = 1.0
    status, z = conic_backend(data, solver).solve(q)
    return status, None if z is None else z[: data.n_x]


def tiltable_static_hover(
    vehicle: Vehicle,
    *,
    direction=None,
    bounds: str = "thrust",
    solver: str = "clarabel",
    tol: float = 1e-6,
) -> TiltableHoverResult:
    """Static hover through A' (eq. 15-17): ``rank A'_m = 3`` and the weight in the force set.

    Parameters
    ----------
    direction : (3,), optional
        Body-frame direction to hold up.  Default: body z if the weight fits there, else the
        sampled direction in which the force set reaches farthest.
    tol : float
        Accepted residual of the witness in the nonlinear model [N, N m].
    """
    veh = bounded_vehicle(vehicle, bounds)
    alloc = vector_allocation(veh)
    rank_m = numeric_rank(alloc.moment_rows)
    empty = TiltableHoverResult(
        "infeasible",
        None,
        {},
        {},
        None,
        math.nan,
        math.nan,
        math.nan,
        rank_m,
        alloc.exact,
        "",
        vehicle.weight,
    )
    if rank_m < 3:
        return _replace(
            empty,
            reason=f"rank(A'_m) = {rank_m} < 3 (eq. 15): the moment cannot be set about every axis",
        )
    if direction is not None:
        candidates = [np.asarray(direction, dtype=float)]
        if candidates[0].shape != (3,) or np.linalg.norm(candidates[0]) < 1e-12:
            raise OptionError(f"direction {direction!r} must be a nonzero 3-vector")
    else:
        candidates = [np.array([0.0, 0.0, 1.0])]
    status, x = hover_witness(veh, candidates[0], alloc=alloc, solver=solver)
    d = candidates[0] / np.linalg.norm(candidates[0])
    if x is None and direction is None:
        oracle = SupportOracle(
            alloc, alloc.force_rows, alloc.moment_rows, np.zeros(3), solver=solver
        )
        from .force_set import fibonacci_sphere

        best, best_y = -math.inf, None
        try:
            for dd in fibonacci_sphere(200):
                h, y = oracle(dd)
                if np.linalg.norm(y) > best:
                    best, best_y = float(np.linalg.norm(y)), y
        except SolverError:
            best_y = None
        if best_y is not None and best >= vehicle.weight * (1 - 1e-9):
            d = best_y / np.linalg.norm(best_y)
            status, x = hover_witness(veh, d, alloc=alloc, solver=solver)
    if x is None:
        where = (
            "along body z or any sampled direction"
            if direction is None
            else "along the given direction"
        )
        return _replace(
            empty,
            reason=f"the weight {vehicle.weight:.4g} N does not fit in the "
            f"zero-moment force set {where} (eq. 16)",
        )
    thrust, angles = alloc.unit_commands(x)
    w = unit_wrench(veh, thrust, angles)
    res_f = float(np.linalg.norm(w[:3] - vehicle.weight * d))
    res_m = float(np.linalg.norm(w[3:]))
    ok = res_f <= tol * max(1.0, vehicle.weight) and res_m <= tol * max(1.0, vehicle.weight)
    if not ok:
        reason = (
            f"the SOCP witness is not realisable by the units (residual {res_f:.2e} N, "
            f"{res_m:.2e} N m): the convex-hull answer does not carry over"
        )
        return TiltableHoverResult(
            "infeasible",
            d,
            thrust,
            angles,
            x,
            max(thrust.values()),
            res_f,
            res_m,
            rank_m,
            alloc.exact,
            reason,
            vehicle.weight,
        )
    return TiltableHoverResult(
        "feasible",
        d,
        thrust,
        angles,
        x,
        max(abs(t) for t in thrust.values()),
        res_f,
        res_m,
        rank_m,
        alloc.exact,
        "the weight fits in the zero-moment force set",
        vehicle.weight,
    )


def _replace(result: TiltableHoverResult, **changes) -> TiltableHoverResult:
    from dataclasses import replace

    return replace(result, **changes)
