"""Allocation problem data: the options checked, and the QPs and LPs built (no solver here).

The allocation methods of :mod:`hoverkit.alloc.allocation` build their problems with these
functions, which a test can call without any solver; :mod:`hoverkit.numerics.solvers` solves
them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from hoverkit.arguments import positive_finite, real_vector
from hoverkit.errors import OptionError, RotorIdError
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import RankDecision, rank_decision, row_space
from hoverkit.numerics.solvers.problems import LPProblem, QPProblem
from hoverkit.numerics.solvers.solve import solve_lp
from hoverkit.numerics.tolerances import RANK_RTOL, ROUND_OFF_RTOL, SOLVED_RTOL

AXES = ("fx", "fy", "fz", "mx", "my", "mz")
DEFAULT_GROUPS = (("moment",), ("hover",), ("lateral",))
GROUP_TOKENS = ("moment", "force", "hover", "lateral") + AXES


# --- scale ---------------------------------------------------------------------------------------
def thrust_unit(lower: np.ndarray, upper: np.ndarray) -> float:
    """The unit [N] every allocation is solved in: the largest thrust bound magnitude.  Thrusts
    and wrenches divided by it give the solvers' absolute tolerances the same meaning for a 1 N
    and a 1e9 N vehicle; a tolerance is floored at ``round_off x unit x n`` by
    :func:`tolerance_at_scale`."""
    return float(max(np.max(np.abs(lower)), np.max(np.abs(upper)), np.finfo(float).tiny))


def tolerance_at_scale(tolerance: float, unit: float, n: int, round_off: float) -> float:
    """``tolerance`` [N, N m], raised to the round-off of a solve at the vehicle's scale
    (``round_off`` relative, times ``unit`` [N] and the ``n`` inputs): that much left over is
    not a wrench left unallocated."""
    return max(tolerance, round_off * unit * n)


# --- options ------------------------------------------------------------------------------------
def wrench_vector(wrench: Sequence[float] | np.ndarray, name: str = "wrench") -> np.ndarray:
    """``(fx, fy, fz, mx, my, mz)`` [N, N m] as a float array; OptionError unless 6 finite real
    numbers (:func:`hoverkit.arguments.real_vector`: no strings, booleans or flattening)."""
    return real_vector(wrench, name=name)


def wrench_weights(weights: Sequence[float] | None) -> np.ndarray:
    """The 6 wrench weights ``W`` (default all 1); each finite and > 0."""
    if weights is None:
        return np.ones(6)
    w = real_vector(weights, name="weights")
    if np.any(w <= 0):
        raise OptionError(
            f"weights {w.tolist()!r} must be 6 finite numbers > 0, one per wrench axis "
            "(fx, fy, fz, mx, my, mz)"
        )
    return w


def check_regularization(regularization: float) -> float:
    """``eps`` of the wls objective: finite and > 0 (it makes the optimum unique)."""
    return positive_finite(
        "regularization",
        regularization,
        fix="give e.g. 1e-6; it keeps the QP strictly convex",
    )


def preferred_input(
    vehicle: Vehicle, preferred: Sequence[float] | Mapping[int, float] | np.ndarray | None
) -> np.ndarray:
    """``u_pref`` [N] in column order: the mid-range input by default.

    ``preferred`` may be an array (one value per healthy rotor, column order) or ``{id: N}``
    naming every healthy rotor (ids of failed rotors are ignored).
    """
    if preferred is None:
        return 0.5 * (vehicle.lower + vehicle.upper)
    if isinstance(preferred, Mapping):
        known = set(vehicle.ids) | set(vehicle.failed)
        unknown = sorted(k for k in preferred if k not in known)
        if unknown:
            raise RotorIdError(
                f"preferred names rotor(s) {unknown} that {vehicle.name} does not have "
                f"(ids: {','.join(map(str, vehicle.ids))})"
            )
        missing = [rid for rid in vehicle.ids if rid not in preferred]
        if missing:
            raise OptionError(f"preferred has no value for rotor(s) {missing}; give one per rotor")
        values = [preferred[rid] for rid in vehicle.ids]
    else:
        values = preferred
    try:
        u = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise OptionError(f"preferred {preferred!r} is not a list of thrusts in N") from None
    if u.shape != (vehicle.n,) or not np.all(np.isfinite(u)):
        raise OptionError(
            f"preferred must give {vehicle.n} finite thrusts in N (one per rotor of "
            f"{vehicle.name}, ids {','.join(map(str, vehicle.ids))}); got {np.asarray(u).tolist()}"
        )
    return u


def priority_groups(
    groups: Sequence[Sequence[str | Sequence[float]]] | None,
    hover_direction: Sequence[float] = (0.0, 0.0, 1.0),
) -> list[np.ndarray]:
    """The priority groups as matrices ``S_k`` (rows: wrench directions), highest first.

    A group is a list of tokens: an axis name (``fx`` ... ``mz``), ``moment`` (mx, my, mz),
    ``force`` (fx, fy, fz), ``hover`` (the force along ``hover_direction``), ``lateral`` (the two
    force directions orthogonal to it) or a 6-vector.  Default :data:`DEFAULT_GROUPS`: the
    moment, then the force along the hover direction, then the rest of the force.
    """
    d = np.array(hover_direction, dtype=float).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < ROUND_OFF_RTOL:
        raise OptionError(
            f"hover_direction {list(np.atleast_1d(hover_direction))!r} must be a nonzero 3-vector"
        )
    d /= np.linalg.norm(d)
    # two unit vectors orthogonal to d
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    eye = np.eye(6)
    named = {axis: [eye[k]] for k, axis in enumerate(AXES)}
    named["moment"] = [eye[3], eye[4], eye[5]]
    named["force"] = [eye[0], eye[1], eye[2]]
    named["hover"] = [np.concatenate([d, np.zeros(3)])]
    named["lateral"] = [np.concatenate([e1, np.zeros(3)]), np.concatenate([e2, np.zeros(3)])]
    out = []
    for group in DEFAULT_GROUPS if groups is None else groups:
        if isinstance(group, str):
            group = (group,)
        rows = []
        for token in group:
            if isinstance(token, str):
                if token not in named:
                    raise OptionError(
                        f"priority group entry {token!r} is unknown; use one of "
                        f"{', '.join(GROUP_TOKENS)} or a 6-vector"
                    )
                rows += named[token]
            else:
                row = np.array(token, dtype=float).reshape(-1)
                if row.shape != (6,) or not np.all(np.isfinite(row)) or not row.any():
                    raise OptionError(f"priority group entry {token!r} is not a nonzero 6-vector")
                rows.append(row / np.linalg.norm(row))
        if not rows:
            raise OptionError("a priority group is empty; give at least one axis per group")
        out.append(np.array(rows))
    if not out:
        raise OptionError("groups is empty; give at least one priority group")
    return out


# --- problem data (no solver) -------------------------------------------------------------------
def wls_problem(
    A: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    wrench: np.ndarray,
    *,
    weights: np.ndarray,
    regularization: float,
    preferred: np.ndarray,
) -> QPProblem:
    """The wls QP ``min ||W (A u - w)||^2 + eps ||u - u_pref||^2``, ``lower <= u <= upper``.

    As ``1/2 u^T H u + f^T u`` with ``H = A^T W^2 A + eps I`` and
    ``f = -(A^T W^2 w + eps u_pref)`` (half the objective, same minimiser).
    """
    w2 = np.asarray(weights, dtype=float) ** 2
    n = A.shape[1]
    H = A.T @ (w2[:, None] * A) + regularization * np.eye(n)
    f = -(A.T @ (w2 * wrench) + regularization * preferred)
    return QPProblem(
        P=H, q=f, lower=np.asarray(lower, dtype=float), upper=np.asarray(upper, dtype=float)
    )


def stage_problem(
    A: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    wrench: np.ndarray,
    rows: np.ndarray,
    weights: np.ndarray,
    held: tuple[np.ndarray, np.ndarray] | None,
) -> QPProblem:
    """One priority stage: ``min ||S W (A u - w)||^2`` s.t. the box and ``E u = e`` (``held``).

    ``S = rows`` (k x 6); ``held = (E, e)`` keeps the earlier groups at their optima.
    """
    M = rows * np.asarray(weights, dtype=float)[None, :]
    MA = M @ A
    E, e = held if held is not None else (None, None)
    return QPProblem(P=MA.T @ MA, q=-(MA.T @ (M @ wrench)), lower=lower, upper=upper, E=E, e=e)


def tie_break_problem(
    lower: np.ndarray,
    upper: np.ndarray,
    preferred: np.ndarray,
    held: tuple[np.ndarray, np.ndarray] | None,
) -> QPProblem:
    """``min ||u - u_pref||^2`` s.t. the box and ``E u = e``: one input among the optimal ones."""
    n = len(preferred)
    E, e = held if held is not None else (None, None)
    q = -np.asarray(preferred, dtype=float)
    return QPProblem(P=np.eye(n), q=q, lower=lower, upper=upper, E=E, e=e)


def direct_lp(A: np.ndarray, lower: np.ndarray, upper: np.ndarray, wrench: np.ndarray) -> LPProblem:
    """Direct allocation's LP over ``(u, lambda)``: ``max lambda`` s.t. ``A u - lambda w = 0``,
    ``lower <= u <= upper``, ``0 <= lambda <= 1``."""
    n = A.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    E = np.hstack([A, -np.asarray(wrench, dtype=float).reshape(6, 1)])
    lower, upper = np.append(lower, 0.0), np.append(upper, 1.0)
    return LPProblem(c=c, lower=lower, upper=upper, E=E, e=np.zeros(6))


def independent_rows(E: np.ndarray, point: np.ndarray) -> tuple | None:
    """``(E', E' point)`` with ``E'`` an orthonormal basis of the row space of ``E``.

    The row space is that of :func:`hoverkit.numerics.linalg.row_space` (the one rank rule).
    Keeps held equalities independent (redundant rows make interior-point KKT systems singular)
    and consistent (their right-hand side is that of a feasible ``point``); None when ``E`` has
    rank 0.
    """
    if E.size == 0:
        return None
    rows = row_space(E)
    if not len(rows):
        return None
    return rows, rows @ point


def wrench_null_space(A: np.ndarray) -> tuple[RankDecision, np.ndarray]:
    """``(decision, N)``: the rank of ``A`` (6 x n) by the rule of :mod:`hoverkit.numerics.linalg`
    with the singular values behind it, and ``N`` (k x 6, ``k = 6 - rank``) an orthonormal basis
    of the wrenches ``A`` cannot produce (its left null space).

    A wrench matrix ``[F1; F2]`` (forces [N per N], moments [N m per N]) is decided block by
    block, as ``check`` decides it (``feasibility.static.verdict.ranks``): ``rank F2`` by the
    rule on ``F2``, plus the rank of ``F1`` on ``ker F2`` against ``|F1|_F`` -- so the two units
    never meet in one tolerance (a yaw moment 1e-6 of the roll moment is a moment whether the
    thrust is 2 N or 200 N) and ``allocate`` reaches what ``check`` calls reachable.  The
    decision's singular values are relative, each block's to its own reference (threshold
    ``RANK_RTOL``).  A matrix of another height takes the plain rule.

    Where the left null space contains coordinate axes (``fx``, ``fy`` of a flat vehicle) they
    are basis rows of their own, first; the rest of the basis is orthogonal to them.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.shape[0] != 6 or A.shape[1] == 0:
        decision = rank_decision(A)
        return decision, _left_null_basis(A, decision.rank)
    F1, F2 = A[:3], A[3:]
    _, s2, v2t = np.linalg.svd(F2, full_matrices=True)
    top2 = float(s2[0]) if s2.size else 0.0
    r2 = int(np.sum(s2 > RANK_RTOL * top2)) if top2 > 0 else 0
    kernel = v2t[r2:].T  # n x (n - r2): inputs giving no moment (to the rule)
    scale = float(np.linalg.norm(F1))  # Frobenius: within sqrt(3) of s_max(F1), as ranks()
    if kernel.size and scale > 0:
        uf, sf, _ = np.linalg.svd(F1 @ kernel, full_matrices=True)
        rf = int(np.sum(sf > RANK_RTOL * scale))
    else:
        uf, sf, rf = np.eye(3), np.zeros(0), 0
    # the wrenches produced, to the rule: each kept moment direction with the force its inputs
    # bring, and the kept forces of moment-free inputs
    # (a moment column scaled by 1 / its singular value: its moment part is orthonormal)
    kept = v2t[:r2].T / s2[:r2]
    moment_cols = np.vstack([F1 @ kept, F2 @ kept]) if r2 else np.zeros((6, 0))
    force_cols = np.vstack([uf[:, :rf], np.zeros((3, rf))])
    produced = np.hstack([moment_cols, force_cols])
    rank = r2 + rf
    if rank:
        q, _ = np.linalg.qr(produced, mode="complete")  # independent columns by construction
        basis = q[:, rank:].T
    else:
        basis = np.eye(6)
    relative = [max(0.0, float(x / top2)) for x in s2] if top2 > 0 else [0.0] * len(s2)
    relative += [max(0.0, float(x / scale)) for x in sf] if scale > 0 else []
    relative.sort(reverse=True)
    decision = RankDecision(
        rank=rank,
        singular_values=tuple(relative),
        threshold=RANK_RTOL,
        smallest_kept=relative[rank - 1] if rank else None,
        largest_dropped=relative[rank] if rank < len(relative) else None,
    )
    return decision, _prefer_axes(basis, 6)


def left_null_space(A: np.ndarray, rank_tolerance: float = RANK_RTOL) -> tuple[int, np.ndarray]:
    """``(rank, N)``: ``N`` (k x 6) is an orthonormal basis of the wrenches ``A`` cannot produce.

    Singular values at or below ``rank_tolerance * sigma_max`` count as zero; the default is
    the project's one rule, :data:`hoverkit.numerics.linalg.RANK_RTOL` (see
    :func:`wrench_null_space`, which also gives the deciding singular value).
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if rank_tolerance == RANK_RTOL:
        decision, basis = wrench_null_space(A)
        return decision.rank, basis
    s = np.linalg.svd(A, compute_uv=False) if A.size else np.zeros(0)
    rank = int(np.sum(s > rank_tolerance * (float(s[0]) if s.size else 0.0)))
    return rank, _left_null_basis(A, rank)


def _left_null_basis(A: np.ndarray, rank: int) -> np.ndarray:
    """The last ``m - rank`` left singular vectors of ``A`` as rows, coordinate axes first."""
    m = A.shape[0]
    if A.size == 0:
        basis = np.eye(m)
    else:
        U, _, _ = np.linalg.svd(A, full_matrices=True)
        basis = U[:, rank:].T
    return _prefer_axes(basis, m)


def _prefer_axes(basis: np.ndarray, m: int) -> np.ndarray:
    """An orthonormal basis (rows) of the same space, coordinate axes it contains first."""
    if not len(basis):
        return basis.reshape(0, m)
    # prefer coordinate axes (fx, fy of a flat vehicle) where the null space contains them
    # (a geometric test on a unit vector, not a rank decision)
    axes = [
        np.eye(m)[k] for k in range(m) if np.linalg.norm(basis @ np.eye(m)[k]) > 1 - SOLVED_RTOL
    ]
    if not axes:
        return basis
    C = np.array(axes)
    rest = basis - (basis @ C.T) @ C  # the complement of the axes inside the null space
    # its dimension is known: len(basis) - len(axes); no tolerance decides it
    _, _, vt = np.linalg.svd(rest, full_matrices=False)
    return np.vstack(axes + [vt[: len(basis) - len(axes)]]).reshape(-1, m)


def wrench_reachable(
    A: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    wrench: np.ndarray,
    *,
    solver="highs",
    null: np.ndarray | None = None,
) -> bool:
    """Whether ``A u = wrench`` has a solution with ``lower <= u <= upper`` (an LP).

    True when the LP layer finds such a ``u``, False when it certifies that none exists.  The
    LP's equality rows are ``R A u = R w`` with ``R`` (``rank A x 6``) orthonormal rows spanning
    the range of ``A`` -- the orthogonal complement of :func:`wrench_null_space`'s ``N``, so the
    range is decided block by block as every other rank answer (a weak yaw moment is in it):
    with ``rank A < 6`` (four rotors, a planar vehicle) the six rows of ``A u = w`` are
    dependent, and a wrench in the range up to round-off made HiGHS answer "infeasible" with a
    certificate that does not check (a random four-rotor vehicle: ``solver_error`` where the
    real-time allocator said ``ok``).  A wrench whose part outside the range exceeds
    ``SOLVED_RTOL (1 + max |w|)`` is unreachable without an LP (no ``u`` makes that part).
    ``null``: that ``N`` when the caller has it already (an allocation's, by its rank rule).

    Raises
    ------
    SolverError
        The LP was not answered (the layer's ``solver_error``): never read as "unreachable".
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    wrench = np.asarray(wrench, dtype=float)
    if null is None:
        _, null = wrench_null_space(A)  # k x 6: the wrenches A cannot produce
    if len(null):
        basis = np.linalg.svd(null, full_matrices=True)[2][len(null) :]  # rank x 6: the range
    else:
        basis = np.eye(A.shape[0])
    outside = null.T @ (null @ wrench)
    if float(np.max(np.abs(outside), initial=0.0)) > SOLVED_RTOL * (
        1.0 + float(np.max(np.abs(wrench), initial=0.0))
    ):
        return False
    lp = LPProblem(c=np.zeros(A.shape[1]), lower=lower, upper=upper, E=basis @ A, e=basis @ wrench)
    sol = solve_lp(lp, solver=solver)
    return sol.answer("whether a wrench is reachable (LP)") is not None
