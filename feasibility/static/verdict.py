"""Static hover of one vehicle (one failure set): verdict, witness, margin, evidence.

Michieletto et al. Sec. III: a vehicle hovers statically when a constant set ``C`` of rotors
(``|C| <= n - 4``, held at ``u_j* in U_j``) and an input ``u`` exist with

    F2 u = 0,   |F1 u| = m g,   u_j in U_j (j in C),   u_i in H_i (i not in C),
    rank F2^C = 3   and   F1^C k != 0 for some k in ker F2^C   (rank [F1; F2]^C >= 4),

``F^C`` being the columns of the controlled rotors.  The attitude is free: the body turns so that
``F1 u`` points up.  The margin ``t`` [N] is the largest common distance of the controlled inputs
from their ``H`` bounds over every hover attitude (computed exactly in :mod:`.hover_polytope`).
The definitions (strictly inside ``H``, the statuses) are ``docs/design.md`` §3 and §7; how the
verdict is computed, §4.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from hoverkit.arguments import choice, count
from hoverkit.errors import SolverError
from hoverkit.feasibility.static.certificates import (
    WitnessCheck,
    check_witness,
    farkas_certificate,
    farkas_scale,
    farkas_value,
)
from hoverkit.feasibility.static.hover_polytope import (
    WALK_BUDGET,
    MarginSolution,
    build_hover_problem,
    central_witness,
    compiled_bases,
    hover_exists,
    last_margin,
    max_margin_hover,
    min_force_at,
    walk_estimate,
)
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import (
    equal_to_round_off,
    null_space,
    numeric_rank,
    rank_decision,
    rank_of_singular_values,
    ranks_of_singular_values,
)
from hoverkit.numerics.solvers.problems import LPProblem
from hoverkit.numerics.solvers.solve import solve_lp
from hoverkit.numerics.solvers.warm import LPSolver
from hoverkit.numerics.tolerances import ROUND_OFF_RTOL, SOLVED_RTOL, STRICT_RTOL, WITNESS_PIN_ATOL
from hoverkit.results import Result
from hoverkit.vocabulary import LP_SOLVERS

REASONS = ("too_few_rotors", "moment_rank", "no_zero_moment_thrust", "thrust_bounds")
#: Every ``reason`` code of a static verdict, in words (reports print the words and the code).
REASON_TEXT = {
    "too_few_rotors": "fewer than 4 rotors can take part in control",
    "moment_rank": "the rotors cannot produce every moment (rank F2 < 3)",
    "no_zero_moment_thrust": "no zero-moment input produces any thrust",
    "thrust_bounds": "no hover fits within the thrust/hover bounds",
    "witness_check_failed": "the solver's witness failed its check",
    "analysis_error": "the analysis raised an error",
    "solver_failed": "a solver did not solve its problem",
    "search_limit": "constant sets of some sizes were not tried",
    "vertex_walk_incomplete": "the vertex walk could not try every candidate",
    "too_large": "too many vertices for the exact walk",
}
STATUSES = ("feasible", "infeasible", "undetermined", "solver_error")
#: Constant sets evaluated at most before the search gives up with ``undetermined``.
SET_BUDGET = 20_000
#: Failed constant sets listed in ``attempts`` at most (the counts per size are all kept).
ATTEMPTS_LISTED = 40


def ranks(force: np.ndarray, moment: np.ndarray) -> tuple[int, int]:
    """``(rank F2, rank [F1; F2])``; the second as ``rank F2 + rank(F1 ker F2)`` so that the
    different units of the rows do not bias the tolerance."""
    if not moment.size:
        return 0, numeric_rank(force)
    _, sv, vt = np.linalg.svd(moment)
    r2 = rank_of_singular_values(sv)
    kernel = vt[r2:].T
    if not kernel.size or not force.size:
        return r2, r2
    scale = float(np.linalg.norm(force))  # Frobenius: within sqrt(3) of s_max(F1)
    return r2, r2 + numeric_rank(force @ kernel, reference=scale)


def set_ranks(force: np.ndarray, moment: np.ndarray, columns: np.ndarray) -> list[tuple[int, int]]:
    """:func:`ranks` of the column subsets ``columns`` (sets x k indices) of ``force`` and
    ``moment``: the same rule on the same matrices, every subset in one stacked SVD per step
    instead of a Python round per set (the constant-set search asks it of a level at once)."""
    sub_f, sub_m = force[:, columns].transpose(1, 0, 2), moment[:, columns].transpose(1, 0, 2)
    k = columns.shape[1] if columns.ndim == 2 else 0
    if not k or not len(columns):
        return [ranks(f, m) for f, m in zip(sub_f, sub_m, strict=True)]
    _, sv, vt = np.linalg.svd(sub_m)
    r2 = ranks_of_singular_values(sv)
    rw = r2.copy()
    for rank in set(r2.tolist()) - {k}:
        pick = np.flatnonzero(r2 == rank)
        image = sub_f[pick] @ vt[pick, rank:].transpose(0, 2, 1)  # F1 ker F2, per set
        scale = [float(np.linalg.norm(sub_f[i])) for i in pick]  # as ranks() measures it
        rw[pick] = rank + ranks_of_singular_values(np.linalg.svd(image, compute_uv=False), scale)
    return list(zip(r2.tolist(), rw.tolist(), strict=True))


def strict_margin(vehicle: Vehicle, constant: tuple[int, ...] = ()) -> float:
    """The margin [N] a hover must exceed: ``STRICT_RTOL`` x the widest controlled ``H``."""
    widths = [r.hover[1] - r.hover[0] for r in vehicle.rotors if r.id not in constant]
    return STRICT_RTOL * max(widths, default=0.0)


@dataclass(frozen=True, kw_only=True)
class StaticHoverResult(Result):
    """Static hover verdict of one vehicle with its evidence.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`: ``"feasible"``, ``"infeasible"``, ``"undetermined"`` (the
        search stopped before a verdict: a ``max_constant`` cap or the set budget) or
        ``"solver_error"`` (a solver did not solve, or a witness failed its check); the last two
        are no verdict.
    u : dict or None
        Witness thrusts [N] per rotor id, at the max-margin hover.
    hover_direction : tuple or None
        Unit hover force direction ``F1 u / |F1 u|`` in the body frame (the preferential
        direction ``d*`` of Michieletto et al. Sec. IV); ``tilt_deg`` its angle from body z.
    constant_set : dict
        ``{id: u_j*}`` [N] of the rotors held constant (empty whenever possible).
    bound_margin_n : float or None
        The max margin [N] for that constant set (negative: how far outside ``H`` a hover would
        have to go, down to ``t_min``, minus the least room between ``H`` and ``U`` over the
        controlled rotors, where the first widened ``H`` reaches ``U``; ``None``: no hover
        within ``H`` widened by that much — none within ``U`` at all, or one that needs some
        rotor farther outside its ``H``, docs/design.md §4 step 7); ``bound_margin_fraction``
        relative to the narrowest controlled ``H`` width.
    thrust_to_weight : float or None
        ``max |F1 u|`` over zero-moment inputs within ``H`` (C empty) over ``m g``.
    moment_rank, wrench_rank : int
        ``rank F2`` and ``rank [F1; F2]`` of the (failed) vehicle.
    reason : str or None
        For an infeasible verdict: one of :data:`REASONS`; ``evidence`` says why (with
        ``rotors_at_bound`` when the best hover only touches ``H``).  For ``undetermined``:
        ``search_limit``, ``too_large`` or ``vertex_walk_incomplete``; for ``solver_error``:
        ``solver_failed`` or ``witness_check_failed``.  A hover lists under
        ``evidence["tied_constant_sets"]`` the other constant sets of its size with the same
        margin (to round-off): as good a hover, so the witness (and the control authority at
        it) is one choice of several, the lowest ids.
    attempts : tuple of dict
        The constant sets tried without a strict hover (C empty first, at most
        :data:`ATTEMPTS_LISTED`): ``constant_set``, ``reason`` and ``bound_margin_n`` [N] when
        the margin was solved to the end; when the search only had to learn that it is at most
        the strict margin, ``bound_margin_n`` is ``None`` and ``bound_margin_at_most_n`` the
        upper bound it found.  An infeasible verdict always has C empty's exact margin.
    """

    vehicle: str
    failed: tuple[int, ...]
    ids: tuple[int, ...]
    status: str
    reason: str | None
    u: dict[int, float] | None
    hover_direction: tuple[float, float, float] | None
    tilt_deg: float | None
    constant_set: dict[int, float]
    bound_margin_n: float | None
    bound_margin_fraction: float | None
    thrust_to_weight: float | None
    moment_rank: int
    wrench_rank: int
    weight_n: float
    evidence: dict[str, Any] = field(default_factory=dict)
    check: WitnessCheck | None = None
    attempts: tuple[dict[str, Any], ...] = ()
    nominal_tilt: bool = False
    solver: str = "highs"

    STATUSES: ClassVar[tuple[str, ...]] = STATUSES
    #: The ``static_hover`` object of the CLI's JSON (docs/design.md §8).
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "feasible",
        "status",
        "reason",
        "u",
        "hover_direction",
        "tilt_deg",
        "bound_margin_n",
        "bound_margin_fraction",
        "constant_set",
        "evidence",
        "check",
        "attempts",
        "nominal_tilt",
    )

    @property
    def feasible(self) -> bool:
        return self.status == "feasible"


def _snap_to_bounds(u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Round inputs within 1e-12 N of a thrust bound onto it (``1e-15`` -> ``0`` for a rotor
    switched off)."""
    u = np.where(np.abs(u - lower) < ROUND_OFF_RTOL, lower, u)
    return np.where(np.abs(u - upper) < ROUND_OFF_RTOL, upper, u)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _controlled_conditions(vehicle: Vehicle, sets: list[tuple[int, ...]]) -> list[str | None]:
    """The rank conditions of the SHCs for the controlled rotors of each constant set of one
    size; per set the failing reason or None.

    They are monotone: a superset of a failing constant set fails too (fewer columns)."""
    if not sets:
        return []
    ids = vehicle.ids
    if vehicle.n - len(sets[0]) < 4:
        return ["too_few_rotors"] * len(sets)
    columns = np.array([[k for k, i in enumerate(ids) if i not in c] for c in sets], dtype=np.intp)
    out: list[str | None] = []
    for r2, rw in set_ranks(vehicle.force_matrix, vehicle.moment_matrix, columns):
        out.append("moment_rank" if r2 < 3 else "no_zero_moment_thrust" if rw < 4 else None)
    return out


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
        :mod:`hoverkit.numerics.solvers`).
    max_constant : int, optional
        Largest constant set tried (default: ``n - 4``, every size Michieletto et al. Prop. 1
        allows).  When a smaller cap stops the search while a hover with every rotor in ``U``
        exists, the status is ``undetermined`` and ``evidence["constant_set_sizes_not_tried"]``
        names the sizes left out; so is a search that exceeds :data:`SET_BUDGET` sets.

    Returns
    -------
    StaticHoverResult
        ``feasible``: the smallest constant set that admits a hover with every controlled rotor
        strictly inside ``H`` (margin above :func:`strict_margin`), among those of that size the
        one with the largest margin (ties: lowest ids), with its checked witness.
        ``infeasible``: no constant set can work, with the reason and checked evidence.
        ``undetermined`` / ``solver_error``: no verdict, with the reason (never read as one).
    """
    _check_options(solver, max_constant)
    n = vehicle.n
    r2, rw = ranks(vehicle.force_matrix, vehicle.moment_matrix)
    base = _base(vehicle, solver, r2, rw)
    failing = _rank_verdict(vehicle, base, r2, rw)
    if failing is not None:
        return failing
    limit = n - 4 if max_constant is None else min(n - 4, max_constant)
    work = walk_estimate(n)
    if work > WALK_BUDGET:
        return _verdict(
            base,
            "undetermined",
            "too_large",
            {
                "estimated_vertices": work,
                "walk_budget": WALK_BUDGET,
                "note": f"{n} rotors: the exact vertex walk would score about {work:.1e} "
                f"vertices, more than the budget of {WALK_BUDGET:.0e}; no verdict",
            },
        )
    try:
        return _search(vehicle, base, solver, limit)
    except SolverError as exc:
        return _verdict(base, "solver_error", "solver_failed", {"message": str(exc)})


def _check_options(solver: str, max_constant: int | None) -> None:
    choice("solver", solver, LP_SOLVERS)
    if max_constant is not None:
        count("max_constant", max_constant, low=0)


def _rank_verdict(vehicle: Vehicle, base: dict, r2: int, rw: int) -> StaticHoverResult | None:
    """The infeasible verdict when a condition of Michieletto et al. Prop. 1 fails with every
    rotor controlled (``n >= 4``, ``rank F2 = 3``, ``rank [F1; F2] >= 4``), else None."""
    n = vehicle.n
    if n < 4:
        return _verdict(
            base,
            "infeasible",
            "too_few_rotors",
            {"rotors": n, "needed": 4, "note": "static hover needs n - |C| >= 4 (Prop. 1)"},
        )
    if r2 < 3:
        moment_rank = rank_decision(vehicle.moment_matrix)
        return _verdict(
            base,
            "infeasible",
            "moment_rank",
            {
                "moment_rank": r2,
                "singular_values": list(moment_rank.singular_values),
                "deciding_singular_value": moment_rank.deciding_value,
                "rank_threshold": moment_rank.threshold,
                "note": "rank F2 < 3: some moment cannot be produced",
            },
        )
    if rw < 4:
        kernel = null_space(vehicle.moment_matrix)
        gain = float(np.linalg.norm(vehicle.force_matrix @ kernel, 2)) if kernel.size else 0.0
        return _verdict(
            base,
            "infeasible",
            "no_zero_moment_thrust",
            {
                "wrench_rank": rw,
                "largest_force_per_unit_zero_moment_input": gain,
                "note": "every zero-moment input produces zero force",
            },
        )
    return None


def _base(vehicle: Vehicle, solver: str, moment_rank, wrench_rank) -> dict:
    """The fields every static-hover result of ``vehicle`` carries, whatever its status."""
    return dict(
        vehicle=vehicle.name,
        failed=tuple(sorted(vehicle.failed)),
        ids=vehicle.ids,
        moment_rank=moment_rank,
        wrench_rank=wrench_rank,
        weight_n=vehicle.weight,
        nominal_tilt=vehicle.tiltable,
        solver=solver,
        thrust_to_weight=None,
    )


def analysis_error(vehicle: Vehicle, solver: str, message: str) -> StaticHoverResult:
    """The ``solver_error`` result of an analysis that raised (``message`` says how), with
    the ranks when they can still be computed (they are cheap and need no solver)."""
    try:
        r2, rw = ranks(vehicle.force_matrix, vehicle.moment_matrix)
    except Exception:  # noqa: BLE001 - the case is already an error
        r2 = rw = None
    return _verdict(
        _base(vehicle, solver, r2, rw), "solver_error", "analysis_error", {"error": message}
    )


def _verdict(base: dict, status: str, reason: str, evidence: dict, **fields) -> StaticHoverResult:
    """A result without a hover (``infeasible``, ``undetermined`` or ``solver_error``)."""
    values = dict(
        u=None,
        hover_direction=None,
        tilt_deg=None,
        constant_set={},
        bound_margin_n=None,
        bound_margin_fraction=None,
        attempts=(),
    )
    values.update(fields)
    return StaticHoverResult(status=status, reason=reason, evidence=evidence, **values, **base)


def _search(vehicle: Vehicle, base: dict, solver: str, limit: int) -> StaticHoverResult:
    """The constant-set search of :func:`static_hover` (sizes ``0..limit``, smallest first)."""
    n = vehicle.n
    empty_problem = build_hover_problem(vehicle)
    bases = compiled_bases(empty_problem)  # F2 is the same for every constant set
    eps = strict_margin(vehicle)
    # a margin at most eps is all the search needs of C empty; the infeasible verdict below
    # solves it exactly
    empty = max_margin_hover(empty_problem, bases, stop_below=eps)
    weight = vehicle.weight
    if np.isfinite(empty.max_force_at_zero) and weight > 0:
        base["thrust_to_weight"] = empty.max_force_at_zero / weight
    if empty.margin > eps:
        return _feasible_result(vehicle, (empty.margin, (), empty, ()), base, [])
    incomplete = not empty.complete
    attempts = [_attempt((), "thrust_bounds", empty.margin, exact=empty.exact)]
    tried = {0: 1}
    in_u, in_u_complete = hover_exists(build_hover_problem(vehicle, bounds="thrust"), bases)
    incomplete |= not in_u_complete
    search = _ConstantSetSearch(vehicle, bases, attempts)
    best, not_tried = None, []
    if in_u:  # some hover with every rotor in U: holding rotors may help
        best, not_tried = search.run(limit)
    tried.update(search.tried)
    incomplete |= search.incomplete
    stopped_at = not_tried[0] if search.budget_hit else None
    if not not_tried and in_u and limit < n - 4:
        not_tried = list(range(limit + 1, n - 3))
    if best is not None:
        return _feasible_result(vehicle, best, base, attempts, tried)
    searched = {"constant_sets_tried": {str(k): v for k, v in sorted(tried.items())}}
    if not_tried or incomplete:
        why = (
            f"no hover found; constant sets of {', '.join(map(str, not_tried))} rotors were "
            + (
                "not all tried (the search budget ran out)"
                if stopped_at
                else "not tried (max_constant)"
            )
            if not_tried
            else "the vertex walk could not try every candidate (rotors without force gain)"
        )
        evidence = {"constant_set_sizes_not_tried": not_tried, "note": why, **searched}
        return _verdict(
            base,
            "undetermined",
            "search_limit" if not_tried else "vertex_walk_incomplete",
            evidence,
            attempts=tuple(attempts),
        )
    if not empty.exact:  # the verdict reports C empty's margin: solve it to the end
        empty = max_margin_hover(empty_problem, bases)
        attempts[0] = _attempt((), "thrust_bounds", empty.margin)
    evidence = _bounds_evidence(vehicle, empty_problem, empty, solver, eps)
    evidence.update(searched)
    if not in_u:
        evidence["note"] = "no hover even with every rotor anywhere within its thrust bounds U"
    margin = empty.margin if np.isfinite(empty.margin) else None
    if margin is not None and abs(margin) <= eps:
        margin = 0.0  # touching H (rounding aside): the evidence names the rotors at a bound
    return _verdict(
        base,
        "infeasible",
        "thrust_bounds",
        evidence,
        attempts=tuple(attempts),
        bound_margin_n=margin,
    )


class _ConstantSetSearch:
    """The smallest constant set ``C`` (then the largest margin, ties lowest ids) of one vehicle.

    Two monotone facts prune it (Michieletto et al. Sec. III): the rank conditions hold for the
    controlled rotors of ``C`` only if they hold for every subset of ``C`` (fewer columns can
    only lose rank), so a superset of a rank-failing set is skipped; and the margin can only
    grow with ``C`` (a rotor of ``C`` trades its hover bounds for its thrust bounds and its
    margin requirement for none), so a subset of a set without a strict hover has none either.
    Sizes 1 and 2 are searched upwards (cheap, and where most hovers are found); the larger
    sizes downwards from the cap, so that sets below a failing one are never solved.
    """

    BOTTOM_UP = 2

    def __init__(self, vehicle: Vehicle, bases: tuple, attempts: list) -> None:
        self.vehicle = vehicle
        self.bases = bases
        self.attempts = attempts
        self.rank_failing: list[frozenset[int]] = []
        self.tried: dict[int, int] = {}
        self.evaluated = 0
        self.walked = 0
        self.incomplete = False
        self.budget_hit = False
        self.conditions: dict[tuple[int, ...], str | None] = {}

    def prepare(self, sets: list[tuple[int, ...]]) -> None:
        """The rank conditions of the next few sets (of one size) :meth:`evaluate` is given, in
        one stacked call (:func:`_controlled_conditions`); a superset of a rank-failing set
        needs none."""
        fresh = [c for c in sets if not any(f <= frozenset(c) for f in self.rank_failing)]
        self.conditions = dict(zip(fresh, _controlled_conditions(self.vehicle, fresh), strict=True))

    def _count(self, size: int) -> None:
        self.tried[size] = self.tried.get(size, 0) + 1

    def evaluate(self, constant: tuple[int, ...]) -> tuple[str, float | None, Any]:
        """``("rank", None, None)``, ``("bounds", margin, None)`` (no strict hover) or
        ``("hover", margin, solution)``; raises ``_Budget`` past :data:`SET_BUDGET`."""
        self._count(len(constant))
        members = frozenset(constant)
        if any(f <= members for f in self.rank_failing):
            return "rank", None, None
        if self.evaluated >= SET_BUDGET or self.walked >= WALK_BUDGET:
            raise _Budget
        self.evaluated += 1
        failing = self.conditions[constant]  # prepared with its chunk
        if failing:
            self.rank_failing.append(members)
            if len(self.attempts) < ATTEMPTS_LISTED:
                self.attempts.append(_attempt(constant, failing, None))
            return "rank", None, None
        eps = strict_margin(self.vehicle, constant)
        sol = max_margin_hover(
            build_hover_problem(self.vehicle, constant), self.bases, stop_below=eps
        )
        self.incomplete |= not sol.complete
        self.walked += sol.vertices
        if sol.margin > eps:
            return "hover", sol.margin, sol
        if len(self.attempts) < ATTEMPTS_LISTED:
            self.attempts.append(_attempt(constant, "thrust_bounds", sol.margin, exact=sol.exact))
        return "bounds", sol.margin, None

    def run(self, limit: int) -> tuple[tuple | None, list[int]]:
        """``(best, sizes not searched)``; ``best = (margin, C, solution, tied)`` (see
        :func:`_best_of`) or ``None``."""
        ids = self.vehicle.ids
        try:
            for size in range(1, min(limit, self.BOTTOM_UP) + 1):
                best = self._level(itertools.combinations(ids, size), size)
                if best is not None:
                    return best, []
        except _Budget:
            self.budget_hit = True
            return None, list(range(size, limit + 1))
        found: dict[int, tuple] = {}
        failing_above: set[frozenset[int]] | None = None
        done_down_to = limit + 1
        try:
            for size in range(limit, self.BOTTOM_UP, -1):
                failing: set[frozenset[int]] = set()
                hovers = []
                for chunk in _chunks(itertools.combinations(ids, size)):
                    below = [  # below a set without a strict hover: none of them hovers
                        failing_above is not None
                        and any(frozenset(c) | {j} in failing_above for j in ids if j not in c)
                        for c in chunk
                    ]
                    self.prepare([c for c, b in zip(chunk, below, strict=True) if not b])
                    for constant, is_below in zip(chunk, below, strict=True):
                        members = frozenset(constant)
                        if is_below:
                            self._count(size)
                            failing.add(members)
                            continue
                        kind, margin, sol = self.evaluate(constant)
                        if kind == "hover":
                            hovers.append((margin, constant, sol))
                        elif kind == "bounds":
                            failing.add(members)
                if hovers:
                    found[size] = _best_of(hovers)
                done_down_to = size
                failing_above = failing
                if len(failing) == math.comb(len(ids), size):
                    break  # no set of this size hovers: none below can
        except _Budget:
            self.budget_hit = True
            return None, list(range(self.BOTTOM_UP + 1, done_down_to))
        return (found[min(found)] if found else None), []

    def _level(self, sets, size: int) -> tuple | None:
        hovers = []
        for chunk in _chunks(sets):
            self.prepare(chunk)
            for constant in chunk:
                kind, margin, sol = self.evaluate(constant)
                if kind == "hover":
                    hovers.append((margin, constant, sol))
        return _best_of(hovers) if hovers else None


#: constant sets whose rank conditions are computed in one stacked call
CHUNK = 64


def _chunks(sets) -> Any:
    """``sets`` (an iterator) in lists of at most :data:`CHUNK`, lazily: a level of millions of
    sets is never listed (the search budget stops it first)."""
    iterator = iter(sets)
    while chunk := list(itertools.islice(iterator, CHUNK)):
        yield chunk


class _Budget(Exception):
    """The constant-set search reached :data:`SET_BUDGET`."""


def _best_of(hovers: list) -> tuple:
    """``(margin, C, solution, tied)``: the largest margin, ties (to 1e-9 relative) to the
    lowest ids; ``tied`` the other constant sets of that margin."""
    top = max(m for m, _, _ in hovers)
    close = sorted((h for h in hovers if equal_to_round_off(h[0], top)), key=lambda h: h[1])
    return (*close[0], tuple(h[1] for h in close[1:]))


def _attempt(
    constant: tuple[int, ...], reason: str, margin: float | None, *, exact: bool = True
) -> dict[str, Any]:
    """One failed constant set of ``attempts``: its ``bound_margin_n`` [N] when solved to the
    end; when the search only needed to know that the margin is at most the strict margin, the
    upper bound it found as ``bound_margin_at_most_n`` (and ``bound_margin_n`` empty;
    docs/design.md §4, step 7)."""
    finite = margin is not None and np.isfinite(margin)
    entry = {
        "constant_set": list(constant),
        "reason": reason,
        "bound_margin_n": float(margin) if finite and exact else None,
    }
    if finite and not exact:
        entry["bound_margin_at_most_n"] = float(margin)
    return entry


def _bounds_evidence(
    vehicle: Vehicle, problem, empty: MarginSolution, solver: str, eps: float
) -> dict[str, Any]:
    """Why no hover fits the bounds: the rotors a hover would put at a bound when the best one
    only touches ``H``; a checked Farkas certificate when no zero-moment input lies within
    ``H``; else the exact largest and smallest zero-moment forces against ``m g``.

    The vertex walk behind ``empty`` already says whether ``P(0) = {F2 u = 0, u in H}`` is
    empty (``max_force_at_zero`` is ``-inf`` exactly then); only then is the emptiness LP of
    :func:`.certificates.farkas_certificate` solved, for its certificate, and that certificate
    spares :func:`forced_rotors` the LPs of every rotor it already rules out."""
    evidence: dict[str, Any] = {"weight_n": vehicle.weight}
    if np.isfinite(empty.margin):
        evidence["outside_hover_bounds_n"] = max(-empty.margin, 0.0)
    if empty.u is not None and abs(empty.margin) <= eps:
        lo, hi = np.array(vehicle.hover_lower), np.array(vehicle.hover_upper)
        room = np.minimum(empty.u - lo, hi - empty.u)
        at = np.nonzero(
            room <= eps + abs(empty.margin) + ROUND_OFF_RTOL * max(1.0, float(hi.max()))
        )[0]
        pinned = [i for i in at if _pinned_by_zero_moment(vehicle, i, eps, solver)]
        evidence["rotors_at_bound"] = {
            vehicle.ids[i]: float(lo[i] if empty.u[i] - lo[i] <= hi[i] - empty.u[i] else hi[i])
            for i in (pinned or at)
        }
    lo, hi = np.array(vehicle.hover_lower), np.array(vehicle.hover_upper)
    y = None
    if not np.isfinite(empty.max_force_at_zero):  # the walk found P(0) = {F2 u = 0, u in H} empty
        y = farkas_certificate(vehicle.moment_matrix, lo, hi, solver=solver)
    if y is not None:
        evidence["farkas_certificate"] = {
            "y": y.tolist(),
            "value": farkas_value(y, vehicle.moment_matrix, lo, hi),
            "meaning": "y^T F2 u > 0 for every u within H: no zero-moment input lies within H",
        }
        forced = forced_rotors(vehicle, solver=solver, certificate=y)
        if forced:
            evidence["forced_rotors"] = forced
    else:
        top = empty.max_force_at_zero
        evidence["max_zero_moment_force_n"] = top
        evidence["min_zero_moment_force_n"] = min_force_at(problem, 0.0)
        if top < vehicle.weight:
            evidence["thrust_needed_factor"] = vehicle.weight / top if top > 0 else None
    return evidence


def _pinned_by_zero_moment(vehicle: Vehicle, index: int, eps: float, solver: str) -> bool:
    """Whether zero moment with every rotor within ``H`` leaves rotor ``index`` no room: its
    range over ``{F2 u = 0, u in H}`` is narrower than ``eps`` [N] (Prop. 2's opposite rotor).
    A rotor the witness merely happens to put at a bound is not pinned."""
    c = np.zeros(vehicle.n)
    c[index] = 1.0
    lb, ub = np.array(vehicle.hover_lower), np.array(vehicle.hover_upper)
    ends = []
    for sense in (1.0, -1.0):
        lp = LPProblem(c=sense * c, lower=lb, upper=ub, E=vehicle.moment_matrix, e=np.zeros(3))
        sol = solve_lp(lp, solver=solver)
        if sol.status != "optimal":
            return False
        ends.append(float(sol.x[index]))
    return ends[1] - ends[0] <= eps


def build_rotor_range_lp(vehicle: Vehicle, rotor_id: int, sense: float) -> LPProblem:
    """LP ``min sense * u_k  s.t.  F2 u = 0, u_k in U_k, u_j in H_j (j != k)``."""
    k = vehicle.index(rotor_id)
    c = np.zeros(vehicle.n)
    c[k] = sense
    lb, ub = np.array(vehicle.hover_lower), np.array(vehicle.hover_upper)
    lb[k], ub[k] = vehicle.lower[k], vehicle.upper[k]
    return LPProblem(c=c, lower=lb, upper=ub, E=np.array(vehicle.moment_matrix), e=np.zeros(3))


def forced_rotors(
    vehicle: Vehicle, *, solver: str = "highs", certificate: np.ndarray | None = None
) -> dict[int, list[float]]:
    """Rotors that zero moment forces outside their hover bounds while every other rotor stays
    within its own: ``{id: [min, max]}`` [N] of what that rotor can then take (Michieletto et
    al. Prop. 2: the collinear hexarotor's rotor opposite the failed one is forced to 0).

    Two LPs per rotor (:func:`build_rotor_range_lp`), except for a rotor that ``certificate``
    (a Farkas ``y`` for ``{F2 u = 0, u in H}``) still proves infeasible with that rotor
    anywhere in ``U``: ``farkas_value`` over its box with ``U_k`` in place of ``H_k`` above
    the round-off guard.  Its LPs would be infeasible, and a rotor without a range is not
    listed either way."""
    out = {}
    scale = max(1.0, float(np.max(np.abs(vehicle.upper))))
    lo_h, hi_h = np.array(vehicle.hover_lower), np.array(vehicle.hover_upper)
    for rotor in vehicle.rotors:
        k = vehicle.index(rotor.id)
        if certificate is not None:
            lo_k, hi_k = lo_h.copy(), hi_h.copy()
            lo_k[k], hi_k[k] = vehicle.lower[k], vehicle.upper[k]
            proof = farkas_value(certificate, vehicle.moment_matrix, lo_k, hi_k)
            if proof > farkas_scale(lo_k, hi_k):
                continue  # no zero-moment input even with this rotor anywhere in U
        lo = solve_lp(build_rotor_range_lp(vehicle, rotor.id, 1.0), solver=solver)
        hi = solve_lp(build_rotor_range_lp(vehicle, rotor.id, -1.0), solver=solver)
        if lo.status != "optimal" or hi.status != "optimal":
            continue  # evidence only: a rotor without a solved range is not listed
        span = [float(lo.x[k]), float(hi.x[k])]
        span = [0.0 if abs(x) < SOLVED_RTOL * scale else x for x in span]
        if (
            span[1] < rotor.hover[0] - SOLVED_RTOL * scale
            or span[0] > rotor.hover[1] + SOLVED_RTOL * scale
        ):
            out[rotor.id] = span
    return out


def witness_is_pinned(
    vehicle: Vehicle, result: StaticHoverResult, *, solver: str = "highs"
) -> bool:
    """Whether ``result``'s witness is the only hover of its kind at its margin ``t*``: the
    control authority at it (its direction and held thrusts) is then no choice.

    Two conditions:

    - ``t*`` is below the largest margin any zero-moment input has (``max t`` over ``F2 u = 0``,
      ``lo + s t <= u <= hi - s t``: :func:`_last_margin`, by the vertex walk) by more than
      :data:`WITNESS_PIN_ATOL`: at that largest
      margin ``P(t*)`` is the last face of the shrinking box and its hovers can point in many
      directions, the witness one point of a segment;
    - every rotor held constant spans at most :data:`WITNESS_PIN_ATOL` over ``{u : F2 u = 0,
      F1 u = F1 u*, lo(t*) <= u <= hi(t*)}`` (two LPs per held rotor, through the solver
      layer): else it can slide.
      Where ``[F2; F1]`` has full column rank (:func:`~hoverkit.numerics.linalg.numeric_rank`)
      that set is the one point ``u*`` and no LP is needed.

    Below that largest margin the hovers at ``t*`` have the force of most (or least) norm, one
    point of the force polytope short of ties.  ``False`` too when an LP is not solved (no
    claim without an answer)."""
    if not result.feasible:
        return False
    problem = build_hover_problem(vehicle, tuple(result.constant_set))
    margin = result.bound_margin_n
    if problem.t_max <= margin + WITNESS_PIN_ATOL:  # the box itself ends at the margin
        return False
    n = vehicle.n
    if _last_margin(problem, solver) <= margin + WITNESS_PIN_ATOL:
        return False
    equal = np.vstack([vehicle.moment_matrix, vehicle.force_matrix])
    if not result.constant_set or numeric_rank(equal) == n:
        return True  # no rotor held, or [F2; F1] one-to-one: the witness's force fixes u
    lower, upper = problem.bounds_at(margin)
    u = np.array([result.u[i] for i in vehicle.ids])
    target = np.concatenate([np.zeros(3), vehicle.force_matrix @ u])
    held = LPProblem(c=np.zeros(n), lower=lower, upper=upper, E=equal, e=target)
    # HiGHS: one instance for every held rotor's two ends (only the cost changes)
    warm = LPSolver(held) if solver == "highs" else None
    for rotor_id in result.constant_set:
        k = vehicle.index(rotor_id)
        ends = []
        for sense in (1.0, -1.0):
            c = np.zeros(n)
            c[k] = sense
            if warm is not None:
                sol = warm.solve(c=c)
            else:
                sol = solve_lp(replace(held, c=c), solver=solver)
            if not sol.optimal:
                return False
            ends.append(sol.x[k])
        if abs(ends[1] - ends[0]) > WITNESS_PIN_ATOL:
            return False
    return True


#: Vertices (:func:`~.hover_polytope.walk_estimate`) up to which :func:`_last_margin` walks
#: (about 0.3 ms at ~60 ns a vertex: eight rotors walk 1 800); a larger walk costs more than
#: the LP
LAST_MARGIN_WALK_MAX = 5000


def _last_margin(problem, solver: str) -> float:
    """The largest margin any zero-moment input of ``problem`` (a
    :class:`~.hover_polytope.HoverProblem`) has: ``max t`` with ``P(t)`` not empty (``-inf``:
    empty on ``[t_min, t_max]``), by the vertex walk (:func:`~.hover_polytope.last_margin`)
    up to :data:`LAST_MARGIN_WALK_MAX` vertices; for more, or when the walk cannot be complete,
    by the LP ``max t`` over ``F2 u = 0``, ``lo + s t <= u <= hi - s t``, ``t <= t_max``
    (``-inf`` when it is not solved: no claim without an answer)."""
    if walk_estimate(problem.n) <= LAST_MARGIN_WALK_MAX:
        t_last, complete = last_margin(problem)
        if complete:
            return t_last
    n = problem.n
    c = np.zeros(n + 1)
    c[-1] = -1.0  # max t
    box, room = problem.box_rows()
    last = solve_lp(
        LPProblem(
            c=c,
            lower=np.full(n + 1, -np.inf),
            upper=np.concatenate([np.full(n, np.inf), [problem.t_max]]),
            E=np.hstack([problem.moment, np.zeros((3, 1))]),
            e=np.zeros(3),
            A_ub=box,
            b_ub=room,
        ),
        solver=solver,
    )
    return float(last.x[-1]) if last.optimal else -np.inf


def _feasible_result(vehicle: Vehicle, best, base: dict, attempts, tried=None) -> StaticHoverResult:
    margin, constant, sol, tied = best
    problem = build_hover_problem(vehicle, constant)
    u = central_witness(problem, sol.u, margin)  # one hover of several: the rule's (§4 step 5)
    u = _snap_to_bounds(u, np.array(vehicle.lower), np.array(vehicle.upper))
    check = check_witness(
        u, vehicle.force_matrix, vehicle.moment_matrix, problem.lower, problem.upper, vehicle.weight
    )
    direction = _unit(vehicle.force_matrix @ u)
    ctrl = problem.controlled
    width = float(np.min((problem.upper - problem.lower)[ctrl]))
    constant_set = {rid: float(u[vehicle.index(rid)]) for rid in constant}
    evidence = {}
    if tried:
        evidence["constant_sets_tried"] = {str(k): v for k, v in sorted(tried.items())}
    if tied:  # as good a hover, with other rotors held: the witness is one choice of several
        evidence["tied_constant_sets"] = [list(c) for c in tied]
    if not sol.complete:  # the hover is real (checked), its margin only a lower bound
        evidence["margin_is_lower_bound"] = True
        evidence["note"] = "the vertex walk could not try every candidate: the margin may be larger"
    if not check.passed:
        evidence["note"] = "the hover witness failed its own check; no verdict"
    return StaticHoverResult(
        status="feasible" if check.passed else "solver_error",
        reason=None if check.passed else "witness_check_failed",
        u=vehicle.by_id(u),
        hover_direction=tuple(float(x) for x in direction),
        tilt_deg=math.degrees(math.acos(max(-1.0, min(1.0, direction[2])))),
        constant_set=constant_set,
        bound_margin_n=float(margin),
        bound_margin_fraction=float(margin / width) if width > 0 else None,
        evidence=evidence,
        check=check,
        attempts=tuple(attempts),
        **base,
    )
