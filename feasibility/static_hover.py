"""Static hover of one vehicle (one failure set): verdict, witness, margin, evidence.

Michieletto et al. Sec. III: a vehicle hovers statically when a constant set ``C`` of rotors
(``|C| <= n - 4``, held at ``u_j* in U_j``) and an input ``u`` exist with

    F2 u = 0,   |F1 u| = m g,   u_j in U_j (j in C),   u_i in H_i (i not in C),
    rank F2^C = 3   and   F1^C k != 0 for some k in ker F2^C   (rank [F1; F2]^C >= 4),

``F^C`` being the columns of the controlled rotors.  The attitude is free: the body turns so that
``F1 u`` points up.  The margin ``t`` [N] is the largest common distance of the controlled inputs
from their ``H`` bounds over every hover attitude (computed exactly in :mod:`.hover_polytope`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hoverkit.alloc import OptionError, Vehicle
from hoverkit.alloc.qp_backends import LP_SOLVERS, LPProblem, solve_lp

from .certificates import WitnessCheck, check_witness, farkas_certificate, farkas_value
from .hover_polytope import (
    RANK_TOL,
    MarginSolution,
    build_hover_problem,
    compiled_bases,
    max_margin_hover,
)

REASONS = ("too_few_rotors", "moment_rank", "no_zero_moment_thrust", "thrust_bounds")
DEFAULT_MAX_CONSTANT = 2  # rotors held constant, at most (see static_hover)
MARGIN_TOL = 1e-9  # N: a margin above -MARGIN_TOL counts as hoverable (touching H is allowed)


def matrix_rank(matrix: np.ndarray) -> int:
    """Numerical rank with a relative tolerance of 1e-9."""
    if matrix.size == 0:
        return 0
    s = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(s > RANK_TOL * max(1.0, s[0])))


def null_space(matrix: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of ``ker matrix``."""
    n = matrix.shape[1]
    if matrix.size == 0:
        return np.eye(n)
    _, s, vt = np.linalg.svd(matrix)
    rank = int(np.sum(s > RANK_TOL * max(1.0, s[0] if len(s) else 0.0)))
    return vt[rank:].T


def ranks(force: np.ndarray, moment: np.ndarray) -> tuple[int, int]:
    """``(rank F2, rank [F1; F2])``; the second as ``rank F2 + rank(F1 ker F2)`` so that the
    different units of the rows do not bias the tolerance."""
    r2 = matrix_rank(moment)
    kernel = null_space(moment)
    return r2, r2 + (matrix_rank(force @ kernel) if kernel.size else 0)


@dataclass(frozen=True)
class StaticHoverResult:
    """Static hover verdict of one vehicle with its evidence.

    Attributes
    ----------
    status : str
        ``"feasible"``, ``"infeasible"`` or ``"solver_error"`` (a verdict failed its own check).
    u : dict or None
        Witness thrusts [N] per rotor id, at the max-margin hover.
    direction_body : tuple or None
        Unit hover force direction ``F1 u / |F1 u|`` in the body frame (the preferential
        direction ``d*`` of Michieletto et al. Sec. IV); ``tilt_deg`` its angle from body z.
    constant_set : dict
        ``{id: u_j*}`` [N] of the rotors held constant (empty whenever possible).
    margin_n : float or None
        The max margin [N] for that constant set (negative: how far outside ``H`` a hover would
        have to go; ``None``: no hover within ``U`` at all); ``margin_fraction`` relative to the
        narrowest controlled ``H`` width.
    thrust_to_weight : float or None
        ``max |F1 u|`` over zero-moment inputs within ``H`` (C empty) over ``m g``.
    moment_rank, wrench_rank : int
        ``rank F2`` and ``rank [F1; F2]`` of the (failed) vehicle.
    reason : str or None
        For an infeasible verdict: one of :data:`REASONS`; ``evidence`` says why.
    """

    vehicle: str
    failed: tuple[int, ...]
    ids: tuple[int, ...]
    status: str
    reason: str | None
    u: dict[int, float] | None
    direction_body: tuple[float, float, float] | None
    tilt_deg: float | None
    constant_set: dict[int, float]
    margin_n: float | None
    margin_fraction: float | None
    thrust_to_weight: float | None
    moment_rank: int
    wrench_rank: int
    weight_n: float
    evidence: dict[str, Any] = field(default_factory=dict)
    check: WitnessCheck | None = None
    attempts: tuple[dict[str, Any], ...] = ()
    nominal_tilt: bool = False
    solver: str = "highs"

    @property
    def feasible(self) -> bool:
        return self.status == "feasible"

    @property
    def preferential_direction(self) -> tuple[float, float, float] | None:
        """``d*`` (Michieletto et al. Sec. IV): the witness's force direction."""
        return self.direction_body

    def to_dict(self) -> dict[str, Any]:
        """The ``static_hover`` object of the CLI's JSON (DESIGN.md contract)."""
        return {
            "feasible": self.feasible,
            "status": self.status,
            "reason": self.reason,
            "u": self.u,
            "direction_body": self.direction_body,
            "tilt_deg": self.tilt_deg,
            "margin_n": self.margin_n,
            "margin_fraction": self.margin_fraction,
            "constant_set": self.constant_set,
            "evidence": self.evidence,
            "check": self.check.to_dict() if self.check else None,
            "attempts": list(self.attempts),
            "nominal_tilt": self.nominal_tilt,
        }


def _snap_to_bounds(u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Round inputs within 1e-12 N of a thrust bound onto it (``1e-15`` -> ``0`` for a rotor
    switched off)."""
    u = np.where(np.abs(u - lower) < 1e-12, lower, u)
    return np.where(np.abs(u - upper) < 1e-12, upper, u)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _controlled_conditions(vehicle: Vehicle, constant: tuple[int, ...]) -> str | None:
    """The rank conditions of the SHCs for the controlled rotors; the failing reason or None."""
    mask = np.array([i not in constant for i in vehicle.ids])
    f1, f2 = vehicle.force_matrix[:, mask], vehicle.moment_matrix[:, mask]
    if mask.sum() < 4:
        return "too_few_rotors"
    r2, rw = ranks(f1, f2)
    if r2 < 3:
        return "moment_rank"
    if rw < 4:
        return "no_zero_moment_thrust"
    return None


def static_hover(
    vehicle: Vehicle, *, solver: str = "highs", max_constant: int | None = None
) -> StaticHoverResult:
    """Static hover of ``vehicle`` (already ``without`` its failed rotors).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle; tiltable units are taken at their nominal axes (``nominal_tilt``).
    solver : str
        LP backend for the certificates (``"highs"`` or ``"clarabel"``, see
        :mod:`hoverkit.alloc.qp_backends`).
    max_constant : int, optional
        Largest constant set tried.  Michieletto et al. (Prop. 1) allow ``|C| <= n - 4``; the
        search over sets grows as ``C(n, |C|)``, so the default is ``min(n - 4, 2)`` and a
        vehicle that would need more rotors held constant is reported as not hovering, with
        ``evidence["constant_sets_tried_up_to"]`` saying so.

    Returns
    -------
    StaticHoverResult
        The smallest constant set that admits a hover (empty whenever possible), among those
        of that size the one with the largest margin (ties: lowest ids); the witness, margin
        and checked evidence.
    """
    if solver not in LP_SOLVERS:
        raise OptionError(f"unknown solver {solver!r}; choose one of {', '.join(LP_SOLVERS)}")
    n = vehicle.n
    if max_constant is not None and (
        isinstance(max_constant, bool) or not isinstance(max_constant, int) or max_constant < 0
    ):
        raise OptionError(f"max_constant {max_constant!r} must be an integer >= 0")
    limit = min(n - 4, DEFAULT_MAX_CONSTANT if max_constant is None else max_constant)
    r2, rw = ranks(vehicle.force_matrix, vehicle.moment_matrix)
    base = dict(
        vehicle=vehicle.name,
        failed=tuple(sorted(vehicle.failed)),
        ids=vehicle.ids,
        moment_rank=r2,
        wrench_rank=rw,
        weight_n=vehicle.weight,
        nominal_tilt=vehicle.tiltable,
        solver=solver,
    )

    empty_problem = build_hover_problem(vehicle)
    bases = compiled_bases(empty_problem)  # F2 is the same for every constant set
    empty = max_margin_hover(empty_problem, bases)
    twr = empty.max_force_at_zero / vehicle.weight if np.isfinite(empty.max_force_at_zero) else None
    base["thrust_to_weight"] = twr

    def infeasible(reason: str, evidence: dict, attempts=(), margin=None) -> StaticHoverResult:
        return StaticHoverResult(
            status="infeasible",
            reason=reason,
            u=None,
            direction_body=None,
            tilt_deg=None,
            constant_set={},
            margin_n=margin,
            margin_fraction=None,
            evidence=evidence,
            attempts=tuple(attempts),
            **base,
        )

    if n < 4:
        return infeasible(
            "too_few_rotors",
            {"rotors": n, "needed": 4, "note": "static hover needs n - |C| >= 4 (Prop. 1)"},
        )
    if r2 < 3:
        s = np.linalg.svd(vehicle.moment_matrix, compute_uv=False)
        return infeasible(
            "moment_rank",
            {
                "moment_rank": r2,
                "singular_values": s.tolist(),
                "note": "rank F2 < 3: some moment cannot be produced",
            },
        )
    if rw < 4:
        kernel = null_space(vehicle.moment_matrix)
        return infeasible(
            "no_zero_moment_thrust",
            {
                "wrench_rank": rw,
                "largest_force_per_unit_zero_moment_input": float(
                    np.linalg.norm(vehicle.force_matrix @ kernel, 2)
                )
                if kernel.size
                else 0.0,
                "note": "every zero-moment input produces zero force",
            },
        )

    attempts: list[dict] = []
    best: tuple[float, tuple[int, ...], MarginSolution] | None = None
    possible = True
    if empty.margin >= -MARGIN_TOL:
        best = (empty.margin, (), empty)
    else:
        attempts.append(_attempt((), "thrust_bounds", empty.margin))
        in_u = max_margin_hover(build_hover_problem(vehicle, bounds="thrust"), bases)
        possible = in_u.u is not None
        for size in range(1, limit + 1) if possible else ():
            for constant in itertools.combinations(vehicle.ids, size):
                failing = _controlled_conditions(vehicle, constant)
                if failing:
                    attempts.append(_attempt(constant, failing, None))
                    continue
                sol = max_margin_hover(build_hover_problem(vehicle, constant), bases)
                if sol.margin >= -MARGIN_TOL:
                    if best is None or sol.margin > best[0] + 1e-9:
                        best = (sol.margin, constant, sol)
                else:
                    attempts.append(_attempt(constant, "thrust_bounds", sol.margin))
            if best is not None:
                break
    if best is None:
        return infeasible(
            "thrust_bounds",
            _bounds_evidence(vehicle, empty, solver),
            attempts,
            margin=empty.margin if np.isfinite(empty.margin) else None,
        )
    return _feasible_result(vehicle, best, base, attempts)


def _attempt(constant: tuple[int, ...], reason: str, margin: float | None) -> dict[str, Any]:
    finite = margin is not None and np.isfinite(margin)
    return {
        "constant_set": list(constant),
        "reason": reason,
        "margin_n": float(margin) if finite else None,
    }


def _bounds_evidence(vehicle: Vehicle, empty: MarginSolution, solver: str) -> dict[str, Any]:
    """Why no hover fits the bounds: a checked Farkas certificate when no zero-moment input lies
    within ``H``, else the exact largest (or smallest) zero-moment force against ``m g``."""
    evidence: dict[str, Any] = {"weight_n": vehicle.weight}
    y = farkas_certificate(
        vehicle.moment_matrix,
        np.array(vehicle.hover_lower),
        np.array(vehicle.hover_upper),
        solver=solver,
    )
    if y is not None:
        evidence["farkas_certificate"] = {
            "y": y.tolist(),
            "value": farkas_value(
                y,
                vehicle.moment_matrix,
                np.array(vehicle.hover_lower),
                np.array(vehicle.hover_upper),
            ),
            "meaning": "y^T F2 u > 0 for every u within H: no zero-moment input lies within H",
        }
    else:
        evidence["max_zero_moment_force_n"] = empty.max_force_at_zero
        evidence["min_zero_moment_force_n"] = empty.min_force_at_zero
        if empty.max_force_at_zero < vehicle.weight:
            evidence["thrust_needed_factor"] = vehicle.weight / empty.max_force_at_zero
    if np.isfinite(empty.margin):
        evidence["outside_hover_bounds_n"] = -empty.margin
    if y is not None:  # no zero-moment input within H: say which rotor zero moment forces out
        forced = forced_rotors(vehicle, solver=solver)
        if forced:
            evidence["forced_rotors"] = forced
    return evidence


def build_rotor_range_lp(vehicle: Vehicle, rotor_id: int, sense: float) -> LPProblem:
    """LP ``min sense * u_k  s.t.  F2 u = 0, u_k in U_k, u_j in H_j (j != k)``."""
    k = vehicle.index(rotor_id)
    c = np.zeros(vehicle.n)
    c[k] = sense
    lb, ub = np.array(vehicle.hover_lower), np.array(vehicle.hover_upper)
    lb[k], ub[k] = vehicle.lower[k], vehicle.upper[k]
    return LPProblem(c=c, lower=lb, upper=ub, E=np.array(vehicle.moment_matrix), e=np.zeros(3))


def forced_rotors(vehicle: Vehicle, *, solver: str = "highs") -> dict[int, list[float]]:
    """Rotors that zero moment forces outside their hover bounds while every other rotor stays
    within its own: ``{id: [min, max]}`` [N] of what that rotor can then take (Michieletto et
    al. Prop. 2: the collinear hexarotor's rotor opposite the failed one is forced to 0)."""
    out = {}
    for rotor in vehicle.rotors:
        k = vehicle.index(rotor.id)
        lo = solve_lp(build_rotor_range_lp(vehicle, rotor.id, 1.0), solver=solver)
        hi = solve_lp(build_rotor_range_lp(vehicle, rotor.id, -1.0), solver=solver)
        if lo.status != "optimal" or hi.status != "optimal":
            continue
        span = [float(lo.x[k]), float(hi.x[k])]
        span = [0.0 if abs(x) < 1e-9 else x for x in span]
        if span[1] < rotor.hover[0] - 1e-9 or span[0] > rotor.hover[1] + 1e-9:
            out[rotor.id] = span
    return out


def _feasible_result(vehicle: Vehicle, best, base: dict, attempts) -> StaticHoverResult:
    margin, constant, sol = best
    problem = build_hover_problem(vehicle, constant)
    u = _snap_to_bounds(sol.u, np.array(vehicle.lower), np.array(vehicle.upper))
    check = check_witness(
        u, vehicle.force_matrix, vehicle.moment_matrix, problem.lower, problem.upper, vehicle.weight
    )
    direction = _unit(vehicle.force_matrix @ u)
    ctrl = problem.controlled
    width = float(np.min((problem.upper - problem.lower)[ctrl]))
    status = "feasible" if check.passed else "solver_error"
    constant_set = {rid: float(u[vehicle.index(rid)]) for rid in constant}
    return StaticHoverResult(
        status=status,
        reason=None if check.passed else "witness_check_failed",
        u=vehicle.by_id(u),
        direction_body=tuple(float(x) for x in direction),
        tilt_deg=math.degrees(math.acos(max(-1.0, min(1.0, direction[2])))),
        constant_set=constant_set,
        margin_n=float(margin),
        margin_fraction=float(margin / width) if width > 0 else None,
        evidence={},
        check=check,
        attempts=tuple(attempts),
        **base,
    )
