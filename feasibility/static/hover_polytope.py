"""The zero-moment input polytope and the exact max-margin static hover.

For a constant set ``C`` (Michieletto et al. Sec. III) and a margin ``t`` [N], the inputs that
produce zero moment are the polytope

    P(t) = { u : F2 u = 0,  lo_i + s_i t <= u_i <= hi_i - s_i t }

with ``[lo_i, hi_i] = H_i, s_i = 1`` for a controlled rotor and ``[lo_i, hi_i] = U_i, s_i = 0`` for
a rotor of ``C``.  The attitude is free, so a hover with margin ``t`` exists iff some ``u`` in
``P(t)`` has ``|F1 u| = m g``.  ``P(t)`` is convex (so connected), hence iff

    max_{u in P(t)} |F1 u| >= m g   and   min_{u in P(t)} |F1 u| <= m g.

The maximum of the convex ``|F1 u|`` is attained at a vertex.  A vertex is a basic solution:
``r = rank F2`` basic rotors ``B`` with ``F2_B`` invertible, the others at a bound, so it is
affine in ``t``, ``u(t) = u0 + t u1``, valid on an interval of ``t``.  Enumerating every basis and
bound pattern therefore gives the largest ``t`` with ``max |F1 u| >= m g`` exactly: per vertex a
scalar quadratic in ``t``.  The ``min`` side (all feasible thrust too large, e.g. high lower bounds)
is checked at that ``t`` and, if it binds, solved as an SOCP.  The cost grows as
``C(n, 3) 2^(n-3)`` vertices (112 640 for 12 rotors); the compiled walk of :mod:`.vertex_kernel`
scores only the candidates that can carry the largest force (the tests hold the brute force).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from hoverkit.errors import SolverError
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import numeric_rank, row_space
from hoverkit.numerics.qp_exact import equality_box_qp
from hoverkit.numerics.tolerances import (
    BOUNDS_INCLUDED_RTOL,
    CONIC_TOLERANCE,
    RANK_RTOL,
    STATIC_SOCP_TOLERANCE,
)
from hoverkit.results import Result

#: Vertices the compiled walk may score for one question (about a minute on one core at ~60 ns
#: a vertex); a walk estimated above it is not started (:func:`walk_estimate`).
WALK_BUDGET = 1e9


def walk_estimate(n: int, r: int = 3) -> float:
    """Vertices one walk of ``n`` inputs with ``r`` equations scores, about: ``C(n, r)`` bases
    times ``min(2^k, 8 k^2)`` bound patterns each, ``k = n - r`` (docs/design.md §4)."""
    k = max(n - r, 0)
    return float(math.comb(n, r)) * min(2.0**k, 8.0 * k * k + 1.0)


@dataclass(frozen=True)
class HoverProblem:
    """Built data of one static-hover problem (a vehicle and a constant set ``C``).

    ``lower + slope t <= u <= upper - slope t``; ``slope`` is 1 for controlled rotors, 0 for the
    constant ones.  ``t`` ranges over ``[t_min, t_max]``: ``t_min < 0`` lets a report say how far
    outside ``H`` a hover would need to go while staying in ``U``.
    """

    ids: tuple[int, ...]
    constant: tuple[int, ...]
    force: np.ndarray
    moment: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    slope: np.ndarray
    weight: float
    t_min: float
    t_max: float

    @property
    def n(self) -> int:
        return len(self.ids)

    @property
    def controlled(self) -> np.ndarray:
        """Boolean mask of the controlled rotors."""
        return self.slope > 0

    def bounds_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Input bounds [N] at margin ``t``."""
        return self.lower + self.slope * t, self.upper - self.slope * t

    def box_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``A x <= b`` the box at margin ``t`` over ``x = (u, t)``:
        ``u + s t <= upper``, then ``-u + s t <= -lower`` (2n x (n + 1))."""
        n = self.n
        A = np.zeros((2 * n, n + 1))
        eye = np.arange(n)
        A[eye, eye], A[n + eye, eye] = 1.0, -1.0
        A[:, n] = np.tile(self.slope, 2)
        return A, np.concatenate([self.upper, -np.asarray(self.lower, dtype=float)])


def build_hover_problem(
    vehicle: Vehicle,
    constant: tuple[int, ...] = (),
    *,
    bounds: str = "hover",
    constant_values: dict[int, float] | None = None,
) -> HoverProblem:
    """The static-hover problem of ``vehicle`` with rotors ``constant`` held constant in ``U``.

    ``bounds="hover"`` uses ``H`` for the controlled rotors (the static-hover conditions);
    ``bounds="thrust"`` uses ``U`` for every rotor (what the rotors can do at all).
    ``constant_values`` pins rotors of ``constant`` at given thrusts [N] instead of letting the
    optimum choose ``u_j*`` in ``U_j`` (Michieletto et al. Fig. 3).

    ``t_min`` is where the controlled rotors reach ``U`` (0 for ``bounds="thrust"``), less
    :data:`~hoverkit.numerics.tolerances.BOUNDS_INCLUDED_RTOL` times the widest thrust range: a
    hover on a thrust bound is within ``U`` whatever the round-off of its margin of 0.
    """
    ids = vehicle.ids
    is_constant = np.zeros(len(ids), dtype=bool)
    for rotor_id in constant:
        is_constant[vehicle.index(rotor_id)] = True
    if bounds == "hover":
        lower = np.where(is_constant, vehicle.lower, vehicle.hover_lower)
        upper = np.where(is_constant, vehicle.upper, vehicle.hover_upper)
    else:
        lower, upper = np.array(vehicle.lower), np.array(vehicle.upper)
    for rotor_id, value in (constant_values or {}).items():
        k = vehicle.index(rotor_id)
        if not is_constant[k]:
            raise ValueError(f"rotor {rotor_id} is pinned but not in the constant set")
        lower[k] = upper[k] = value
    ctrl = ~is_constant
    slope = ctrl.astype(float)
    if ctrl.any():
        t_max = float((upper - lower)[ctrl].min()) / 2
    else:
        t_max = 0.0
    t_min = 0.0
    if bounds == "hover" and ctrl.any():
        room = np.minimum(vehicle.hover_lower - vehicle.lower, vehicle.upper - vehicle.hover_upper)
        t_min = -float(room[ctrl].min())
    widest = float(np.max(np.asarray(vehicle.upper) - np.asarray(vehicle.lower), initial=0.0))
    t_min -= BOUNDS_INCLUDED_RTOL * widest
    return HoverProblem(
        ids=ids,
        constant=tuple(sorted(constant)),
        force=vehicle.force_matrix,
        moment=vehicle.moment_matrix,
        lower=lower,
        upper=upper,
        slope=slope,
        weight=vehicle.weight,
        t_min=min(t_min, 0.0),  # a constant-only set (t_max 0) still asks t >= t_min
        t_max=t_max,
    )


@lru_cache(maxsize=64)
def _combinations(n: int, r: int) -> tuple[np.ndarray, np.ndarray]:
    basic = np.array(list(itertools.combinations(range(n), r)), dtype=np.intp).reshape(-1, r)
    full = np.arange(n)
    rest = np.array([np.setdiff1d(full, b) for b in basic], dtype=np.intp).reshape(
        len(basic), n - r
    )
    return basic, rest


def vertex_bases(problem: HoverProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bases of ``P(t)``: ``(M, B, N)`` with ``u_B = -M u_N`` for every ``r``-subset ``B``
    (``r = rank F2``) whose reduced moment block is invertible, ``N`` the other rotors.

    They depend on ``F2`` alone, so they are kept for the last :data:`BASES_KEPT` distinct
    matrices (read-only arrays) of up to :data:`BASES_KEPT_ROTORS` inputs: the constant sets of
    one vehicle, its thrust range and the designs of a sweep that change only the rotors'
    thrusts share them (a larger vehicle's bases take megabytes, and its walk dwarfs them)."""
    moment = np.ascontiguousarray(problem.moment, dtype=float)
    if moment.shape[1] > BASES_KEPT_ROTORS:
        return _bases_of.__wrapped__(moment.shape, moment.tobytes())
    return _bases_of(moment.shape, moment.tobytes())


def forget_vertex_bases() -> None:
    """Drop the bases :func:`vertex_bases` keeps (a benchmark that times one vehicle twice
    starts each time from none, as a new design does)."""
    _bases_of.cache_clear()


#: distinct moment matrices whose bases :func:`vertex_bases` keeps
BASES_KEPT = 256
#: inputs of the largest moment matrix whose bases are kept (13: 286 bases of 30 numbers)
BASES_KEPT_ROTORS = 13


@lru_cache(maxsize=BASES_KEPT)
def _bases_of(shape: tuple[int, int], data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    moment = np.frombuffer(data, dtype=float).reshape(shape)
    n = shape[1]
    reduced = row_space(moment)
    r = len(reduced)
    if r == 0:  # no moment constraint: the box vertices
        found = np.zeros((1, 0, n)), np.zeros((1, 0), dtype=np.intp), np.arange(n)[None, :]
    else:
        basic, rest = _combinations(n, r)
        sub = np.transpose(reduced[:, basic], (1, 0, 2))  # (nb, r, r)
        # a basis: the block is nonsingular by the one rank rule, against the scale 1 of the
        # orthonormal rows (docs/design.md §5); a 1 x 1 block's singular value is its size,
        # its solve a division
        sizes = np.abs(sub[:, 0]) if r == 1 else np.linalg.svd(sub, compute_uv=False)
        keep = sizes[:, -1] > RANK_RTOL
        basic, rest, sub = basic[keep], rest[keep], sub[keep]
        rhs = np.transpose(reduced[:, rest], (1, 0, 2))  # (nb, r, k)
        found = (rhs / sub if r == 1 else np.linalg.solve(sub, rhs)), basic, rest
    for array in found:
        array.setflags(write=False)
    return found


def point_on_segment_with_norm(
    force: np.ndarray, u_low: np.ndarray, u_high: np.ndarray, weight: float
) -> np.ndarray:
    """``u`` on the segment with ``|F1 u| = weight``, given ``|F1 u_low| <= W <= |F1 u_high|``."""
    f_low, f_high = force @ u_low, force @ u_high
    d = f_high - f_low
    a, b, c = d @ d, 2 * f_low @ d, f_low @ f_low - weight**2
    if a <= 0:
        return u_high
    s = (-b + np.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a)
    s = min(max(s, 0.0), 1.0)
    return u_low + s * (u_high - u_low)


def low_thrust_socp(problem: HoverProblem) -> tuple[np.ndarray, np.ndarray, list, np.ndarray]:
    """Build ``max t  s.t.  F2 u = 0,  box(t),  |F1 u| <= W,  t_min <= t <= t_max`` in
    conic form ``min q^T x, b - A x in K`` with ``x = (u, t)`` (cones as
    :class:`hoverkit.numerics.solvers.ConicProblem` lists them)."""
    n = problem.n
    q = np.zeros(n + 1)
    q[-1] = -1.0
    A = np.zeros((2 * n + 9, n + 1))  # rows: F2 u = 0 | upper | lower | t range | cone
    b = np.zeros(2 * n + 9)
    A[:3, :n] = problem.moment
    A[3 : 3 + 2 * n], b[3 : 3 + 2 * n] = problem.box_rows()
    A[3 + 2 * n, n], A[4 + 2 * n, n] = 1.0, -1.0
    A[6 + 2 * n :, :n] = -problem.force  # (W, F1 u) in the cone: |F1 u| <= W
    b[3 + 2 * n], b[4 + 2 * n], b[5 + 2 * n] = problem.t_max, -problem.t_min, problem.weight
    cones = (("zero", 3), ("nonneg", 2 * n + 2), ("soc", 4))
    return q, A, cones, b


def largest_margin_with_low_thrust(problem: HoverProblem) -> tuple[float, np.ndarray | None]:
    """``max t`` with some ``u`` in ``P(t)`` having ``|F1 u| <= W`` (the SOCP of
    :func:`low_thrust_socp`); ``(-inf, None)`` when the solver proves it infeasible.  An answer
    that fails at :data:`STATIC_SOCP_TOLERANCE` (Clarabel's ``AlmostSolved``, seen with residuals
    of 1e-9 on PX4's 24001 dodecacopter) is solved once more at :data:`CONIC_TOLERANCE`, where
    Clarabel reaches ``Solved``, and checked at that tolerance's acceptance.

    Raises
    ------
    SolverError
        The solver did not say solved, or its answer fails the residual check (never read as
        "no hover").
    """
    from hoverkit.numerics.solvers.problems import ConicProblem
    from hoverkit.numerics.solvers.solve import solve_conic

    q, A, cones, b = low_thrust_socp(problem)
    problem_data = ConicProblem(q=q, A=A, b=b, cones=cones)
    sol = solve_conic(problem_data, tolerance=STATIC_SOCP_TOLERANCE)
    if sol.status == "solver_error":
        sol = solve_conic(problem_data, tolerance=CONIC_TOLERANCE)
    if sol.status == "infeasible":
        return -np.inf, None
    if sol.status != "optimal":
        raise SolverError(f"low-thrust SOCP: {sol.message or sol.status}")
    x = np.asarray(sol.x, dtype=float)
    return float(x[-1]), x[:-1]


def compiled_bases(problem: HoverProblem) -> tuple[np.ndarray, ...]:
    """:func:`vertex_bases` with the force gains ``F1_N - F1_B M`` per basis, laid out for the
    compiled walk: ``(M, gains, B, N)``."""
    mats, basic, rest = vertex_bases(problem)
    force = np.asarray(problem.force, dtype=float)
    gains = force[:, rest].transpose(1, 0, 2) - np.einsum("cbr,brk->bck", force[:, basic], mats)
    return (
        np.ascontiguousarray(mats),
        np.ascontiguousarray(gains),
        np.ascontiguousarray(basic.astype(np.int64)),
        np.ascontiguousarray(rest.astype(np.int64)),
    )


@dataclass(frozen=True, kw_only=True)
class MarginSolution(Result):
    """The max-margin hover of one :class:`HoverProblem`.

    ``margin`` [N] is ``-inf`` when no hover exists even at ``t_min``; ``u`` is a hover input at
    that margin (``None`` when there is none); ``max_force_at_zero`` [N] is ``max |F1 u|`` over
    ``P(0)`` (exact; ``-inf`` when ``P(0)`` is empty); ``vertices`` the vertices the walk scored;
    ``complete`` is ``False`` when the walk could not try every candidate (see
    :data:`.vertex_kernel.MAX_FREE`): the margin is then only a lower bound.  ``exact`` is
    ``False`` when ``stop_below`` cut the question short: ``margin`` is then the high-thrust
    side's ``t_high``, an upper bound of the margin (the low side was not solved).
    """

    margin: float
    u: np.ndarray | None
    max_force_at_zero: float
    vertices: int = 0
    complete: bool = True
    exact: bool = True


def _walk(
    problem: HoverProblem, bases: tuple, t_at: float, gray_max: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """One compiled walk (:func:`.vertex_kernel.walk`): its ``out`` and ``lines``."""
    from hoverkit.feasibility.static.vertex_kernel import GRAY_MAX, walk

    mats, gains, basic, rest = bases
    out = np.empty(7)
    lines = np.zeros((3, 2, problem.n))
    walk(
        mats,
        gains,
        basic,
        rest,
        np.asarray(problem.lower, float),
        np.asarray(problem.upper, float),
        np.asarray(problem.slope, float),
        float(problem.t_min),
        float(problem.t_max),
        float(problem.weight),
        float(t_at),
        out,
        lines,
        GRAY_MAX if gray_max is None else int(gray_max),
    )
    return out, lines


def min_force_at(problem: HoverProblem, t: float) -> float | None:
    """``min |F1 u|`` [N] over ``P(t)`` (an SOCP: ``min s  s.t.  |F1 u| <= s, u in P(t)``);
    ``None`` when ``P(t)`` is empty.

    Raises
    ------
    SolverError
        The SOCP did not solve.
    """
    from hoverkit.numerics.solvers.problems import ConicProblem
    from hoverkit.numerics.solvers.solve import solve_conic

    n = problem.n
    lo, hi = problem.bounds_at(t)
    q = np.zeros(n + 1)
    q[-1] = 1.0
    eye = np.hstack([np.eye(n), np.zeros((n, 1))])
    soc = np.vstack([-np.eye(1, n + 1, n), -np.hstack([problem.force, np.zeros((3, 1))])])
    A = np.vstack([np.hstack([problem.moment, np.zeros((3, 1))]), eye, -eye, soc])
    b = np.concatenate([np.zeros(3), hi, -lo, np.zeros(4)])
    cones = (("zero", 3), ("nonneg", 2 * n), ("soc", 4))
    sol = solve_conic(
        ConicProblem(q=q, A=A, b=b, cones=cones),
        tolerance=STATIC_SOCP_TOLERANCE,
    )
    if sol.status == "infeasible":
        return None
    if sol.status != "optimal":
        raise SolverError(f"smallest zero-moment force SOCP: {sol.message or sol.status}")
    return float(np.linalg.norm(problem.force @ np.asarray(sol.x)[:-1]))


def polytope_vertex_candidates(
    force: np.ndarray,
    moment: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rhs: np.ndarray | None = None,
    *,
    gray_max: int | None = None,
) -> np.ndarray | None:
    """Inputs (rows) of ``{u : E u = b, lower <= u <= upper}`` (``E = moment``, ``b = rhs``,
    default 0) whose images include every vertex of the polytope ``{G u}`` (``G = force``,
    3 rows): the candidates of the compiled walk (:mod:`.vertex_kernel`), far fewer than the
    slice's own vertices for many rotors.  ``None`` when the walk could not be complete or is
    estimated above :data:`WALK_BUDGET` (the question is then left unanswered).  This is the
    library's one vertex enumeration of such slices (the brute force lives in the tests).

    ``gray_max`` as in :func:`.vertex_kernel.walk`.  A right-hand side ``b`` is folded in as
    one more input fixed at 1 with column ``-b``.
    """
    G = np.asarray(force, dtype=float)
    E = np.atleast_2d(np.asarray(moment, dtype=float))
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    n = len(lo)
    if rhs is not None and np.any(rhs):
        E = np.hstack([E, -np.asarray(rhs, dtype=float).reshape(-1, 1)])
        G = np.hstack([G, np.zeros((G.shape[0], 1))])
        lo, hi = np.append(lo, 1.0), np.append(hi, 1.0)
    m = len(lo)
    problem = HoverProblem(
        ids=tuple(range(m)),
        constant=(),
        force=G,
        moment=E,
        lower=lo,
        upper=hi,
        slope=np.zeros(m),
        weight=0.0,
        t_min=0.0,
        t_max=0.0,
    )
    from hoverkit.feasibility.static.vertex_kernel import GRAY_MAX, walk

    ranks_possible = range(min(len(E), m) + 1)
    if max(walk_estimate(m, r) for r in ranks_possible) > WALK_BUDGET:  # then the rank decides
        if walk_estimate(m, numeric_rank(E)) > WALK_BUDGET:
            return None  # too large to answer exactly
    bases = compiled_bases(problem)
    rows = 256  # grown to the count when the walk emits more
    while True:
        out = np.empty(7)
        lines = np.empty((3 + rows, 2, m))  # the walk writes every row it reports
        gray = GRAY_MAX if gray_max is None else int(gray_max)
        walk(*bases, lo, hi, problem.slope, 0.0, 0.0, 0.0, 0.0, out, lines, gray)
        if out[5]:
            return None
        count = int(out[6])
        if count <= rows:
            return lines[3 : 3 + count, 0, :n].copy()
        rows = count


def hover_exists(problem: HoverProblem, bases: tuple | None = None) -> tuple[bool, bool]:
    """Whether ``P(t_min)`` holds a hover (some ``u`` with ``|F1 u| = W``), and whether the walk
    was complete: the question :func:`max_margin_hover` answers on the way to its margin, when
    only the answer is wanted (e.g. a hover with every rotor anywhere in ``U``).

    Exact by the same two sides (module docstring): ``max |F1 u|`` over ``P(t_min)`` is at least
    ``W`` iff the walk finds some ``t >= t_min`` with a vertex at ``|F1 u| >= W`` (the sets are
    nested); ``min |F1 u| <= W`` holds when a walked vertex of ``P(t_min)`` already has it, and
    is otherwise the low-thrust SOCP's feasibility (it asks ``t >= t_min``).  The SOCP, the one
    costly step, is so needed only when every vertex of ``P(t_min)`` has too much thrust.

    Raises
    ------
    SolverError
        The low-thrust SOCP was needed and did not solve.
    """
    bases = bases if bases is not None else compiled_bases(problem)
    out, _ = _walk(problem, bases, problem.t_min)
    complete = bool(out[5] == 0)
    if not np.isfinite(out[0]):
        return False, complete
    if out[3] <= problem.weight:
        return True, complete
    _, u_low = largest_margin_with_low_thrust(problem)
    return u_low is not None, complete


def last_margin(problem: HoverProblem, bases: tuple | None = None) -> tuple[float, bool]:
    """``(max t with P(t) not empty, complete)``: the largest margin any zero-moment input
    has (``-inf`` when ``P(t)`` is empty on all of ``[t_min, t_max]``), and whether the walk
    was complete (else that ``t`` is only a lower bound).

    The walk of :func:`max_margin_hover` with no weight to carry (``W = 0``): every vertex
    then counts over the whole interval of ``t`` where it is valid, and for each ``t`` with
    ``P(t)`` not empty the maximiser of a generic ``d . F1 u`` over ``P(t)`` is a vertex of one
    of the bound patterns the walk visits (:mod:`.vertex_kernel`), so the largest ``t`` it
    reaches is the last one."""
    bases = bases if bases is not None else compiled_bases(problem)
    out, _ = _walk(replace(problem, weight=0.0), bases, problem.t_min)
    return float(out[0]), bool(out[5] == 0)


def max_margin_hover(
    problem: HoverProblem, bases: tuple | None = None, *, stop_below: float = -np.inf
) -> MarginSolution:
    """Exact max-margin static hover of ``problem``: ``t* = min(t_high, t_low)`` with
    ``t_high`` from the vertex walk and ``t_low`` from the SOCP when no vertex of ``P(t_high)``
    has ``|F1 u| <= W`` (see the module docstring); the witness lies on the segment between a
    vertex with ``|F1 u| >= W`` and a point with ``|F1 u| <= W``, both in ``P(t*)``.

    ``bases`` (from :func:`compiled_bases`) depend only on ``F1, F2``: pass them to reuse them
    across constant sets of one vehicle.  With ``stop_below``, a ``t_high <= stop_below`` is
    returned as the margin (with no witness) without solving the low side: the margin is at most
    that, which is all a search for a margin above ``stop_below`` needs.

    Raises
    ------
    SolverError
        The low-thrust SOCP was needed and did not solve.
    """
    bases = bases if bases is not None else compiled_bases(problem)
    out, lines = _walk(problem, bases, 0.0)  # the margin, and the largest force at t = 0
    t_high, hi0 = float(out[0]), float(out[2])
    common = {"max_force_at_zero": hi0, "vertices": int(out[4]), "complete": out[5] == 0}
    if not np.isfinite(t_high):
        return MarginSolution(margin=-np.inf, u=None, **common)
    if t_high <= stop_below:
        return MarginSolution(margin=t_high, u=None, exact=False, **common)
    u_high = lines[0, 0] + t_high * lines[0, 1]
    if out[1]:  # that vertex has |F1 u| = W there: it is the witness
        lo, hi = problem.bounds_at(t_high)
        return MarginSolution(margin=t_high, u=np.clip(u_high, lo, hi), **common)
    at, at_lines = _walk(problem, bases, t_high)  # a vertex of P(t_high) with |F1 u| <= W?
    t_star = t_high
    if at[3] <= problem.weight:
        u_low = at_lines[2, 0] + t_high * at_lines[2, 1]
    else:
        t_low, u_low = largest_margin_with_low_thrust(problem)
        if u_low is None:
            return MarginSolution(margin=-np.inf, u=None, **common)
        if t_low < t_high:
            t_star = max(t_low, problem.t_min)
            at, at_lines = _walk(problem, bases, t_star)
            u_high = at_lines[1, 0] + t_star * at_lines[1, 1]
    lo, hi = problem.bounds_at(t_star)
    u_low = np.clip(u_low, lo, hi)
    u = point_on_segment_with_norm(problem.force, u_low, u_high, problem.weight)
    return MarginSolution(margin=t_star, u=np.clip(u, lo, hi), **common)


def central_witness(problem: HoverProblem, u: np.ndarray, t: float) -> np.ndarray:
    """The hover of ``P(t)`` with the force of ``u`` that lies nearest the middle of the bounds:
    ``argmin sum ((x_i - m_i) / r_i)^2`` over ``x in P(t)`` with ``F1 x = F1 u`` (``m``, ``r``
    the middle and half-width of each rotor's box at ``t``), by the exact primal active-set
    method :func:`hoverkit.numerics.qp_exact.equality_box_qp` started from ``u``; skipped when
    ``[F1; F2]`` has full column rank and the force fixes the thrusts.

    The force of the witness is decided by the walk's tie rule; the thrusts behind one force
    can be many (a collinear hexarotor after a failure holds the weight with rotors 1 and 4, or
    1, 2, 4 and 5, or anything between), and which vertex or segment point the walk reaches
    first follows its path and the round-off.  This objective is strictly convex, so its
    optimum is one point, the same whatever ``u`` it starts from (docs/design.md §4 step 5).
    ``u`` itself when the method stops at its iteration cap (``u`` is a hover of that force).
    """
    lo, hi = problem.bounds_at(t)
    half = np.maximum(0.5 * (hi - lo), 0.0)
    movable = half > 0
    if not movable.any():
        return u
    rows = row_space(np.vstack([problem.force, problem.moment]))
    if len(rows) == len(u):  # [F1; F2] is one-to-one: the force fixes the thrusts
        return u
    scale = np.where(movable, half, 1.0)
    weights = 1.0 / scale**2
    x, status, _ = equality_box_qp(
        np.diag(weights), -(0.5 * (lo + hi)) * weights, rows, rows @ u, lo, hi, u
    )
    return x if status == "optimal" else u
