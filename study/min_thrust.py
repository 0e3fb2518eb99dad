"""The least rotor thrust with which a vehicle tolerates ``K`` failures and still flies.

The thrust is scaled, not guessed: every rotor's upper thrust bound is multiplied by one factor
``s`` in the vehicle file (:func:`hoverkit.study.design.scaled_thrust_document`; lower bounds
kept, a hover range from ``hover_margin`` follows the new width) and the answer is given as the
rated thrust-to-weight ``T/W = sum_i T_max,i / (m g)``, which is ``s`` times the base's.

A thrust-to-weight *passes* when every failure set of size ``<= K`` hovers statically
(Michieletto et al. Def. 2-5; through A' for tiltable units), meets the flight requirements if
any are given (:class:`~hoverkit.model.requirements.FlightRequirements`, graded at the case's
best hover, docs/design.md §3: a set that misses them at its largest-bound-margin witness is
searched for the hover that best meets them, and the answer's table gives that hover's thrusts)
and, if asked, keeps at least ``authority_pct`` % of the intact
vehicle's moment authority at that thrust.  Passing is not monotone in thrust in general: a
higher maximum raises the hover range's lower end (``hover_margin`` of a wider range), which can
break the hover of a light vehicle.  So the search scans ``T/W`` on a grid, takes the first
bracket ``(fail, pass)`` of consecutive grid points, and bisects inside it to ``tolerance``: the
answer is the least passing ``T/W`` of that bracket to within ``tolerance``.  An interval that
passes narrower than the grid step below the first passing grid point can be missed; the result
names the step, and lists grid points above the answer that fail (``failing_above``), so a
non-monotone case is seen.

Budgets: the tolerance is at least :data:`MIN_THRUST_TOLERANCE_FLOOR_RTOL` times the scan's
high end (the bisection never halves what round-off no longer shrinks), and at most
``max_evaluations`` checks are made (a check is one audit of every failure set at one
thrust-to-weight): spent during the scan, the answer is ``undetermined``; during the bisection
or the look above the answer, the answer found so far is kept and ``reason`` says what was
left.

**Geometry that no thrust can fix.**  Before scanning, each failure set is tested for an
obstruction that holds at every thrust scale (:func:`geometry_obstruction`): fewer than four
rotors, ``rank F2 < 3``, no force on ``ker F2``, or a rotor that zero moment forces to 0 N — its
coordinate vanishes on ``ker F2`` (``e_j`` in the row space of ``F2``), whatever the bounds —
so that it can only be held constant at 0 N and the rotors left to control fail the rank
conditions (Michieletto et al. Prop. 2: a hexarotor whose opposite rotors have exactly opposite
moment columns, canted about the arm only or not at all, loses its opposite rotor with each
failed one).  Then the answer is ``infeasible`` with "no thrust makes this geometry robust" and
the reason, not a scan.

**The answer's hover.**  At the answer every failure set is analysed on its own and reported
(``answer_cases``): its constant set, the rotors that sit at a thrust bound (held rotors may sit
on ``U``'s bounds; a hover whose held rotors run at 100 % leaves them nothing), the moment
authority and the binding requirement.

Each check analyses one failure set per orbit of the vehicle's rotor symmetries where that set
answers for its orbit (docs/design.md §4 step 8; scaling every upper bound by one factor keeps
the symmetries).  With rotation-invariant requirements (or none) the images pass as the first
set does; with per-axis accelerations or a tilt, each image is graded on the control authority
the symmetry carries onto it (:func:`hoverkit.study.row.graded_images`: the first's moment set
``det(Q) Q M``, its reaches along the image's body axes), as a sweep row grades them.  On the
16-rotor ring with the default requirements and one failure a check analyses 2 sets, not 17.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from hoverkit.alloc.allocation_result import at_bound
from hoverkit.arguments import count, in_range, positive_finite
from hoverkit.errors import OptionError
from hoverkit.feasibility.audit import (
    AuditCase,
    answers_its_orbit,
    case_best_hover,
    check_case,
    check_requirements,
    failed_label,
    failure_sets,
    graded_at_best_hover,
    intact_authority,
)
from hoverkit.formats.vehicle_file import parse_vehicle
from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.symmetry import failure_orbits, rotor_symmetries
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import equal_to_round_off, null_space, numeric_rank, rank_decision
from hoverkit.numerics.tolerances import (
    MIN_THRUST_TOLERANCE_FLOOR_RTOL,
    RANK_RTOL,
    ROUND_OFF_RTOL,
    WORST_TIE_RTOL,
)
from hoverkit.results import Result

from .design import base_document, scaled_thrust_document
from .row import graded_images, rated_thrust_to_weight
from .vocabulary import MAX_EVALUATIONS, SCAN_POINTS, TOLERANCE


@dataclass(frozen=True, kw_only=True)
class GeometryObstruction(Result):
    """Why no thrust makes a failure set hover (see :func:`geometry_obstruction`).

    Attributes
    ----------
    failed : tuple of int
        The failure set.
    reason : str
        ``too_few_rotors``, ``moment_rank``, ``no_zero_moment_thrust`` (of the rotors left, or
        of those left to control once the forced rotors are held), or ``forced_below_floor``
        (a forced rotor cannot even be held at 0 N: its least thrust is above 0).
    forced_rotors : tuple of int
        Rotors that zero moment forces to 0 N at every thrust.
    opposite_of : dict
        ``{forced id: failed id}`` where the forced rotor's moment column is exactly opposite
        (a negative multiple of) the failed rotor's.
    controlled : tuple of int
        The rotors left to control once the forced ones are held.
    moment_rank : int or None
        ``rank F2`` of :attr:`controlled`.
    dropped_singular_value : float or None
        The largest singular value of their ``F2`` at or below the rank threshold [m] (the
        one that makes the rank less than 3), and ``rank_threshold`` that threshold [m].
    text : str
        The reason in words.
    """

    failed: tuple[int, ...]
    reason: str
    forced_rotors: tuple[int, ...] = ()
    opposite_of: dict[int, int] | None = None
    controlled: tuple[int, ...] = ()
    moment_rank: int | None = None
    dropped_singular_value: float | None = None
    rank_threshold: float | None = None
    text: str = ""


@dataclass(frozen=True, kw_only=True)
class AnswerCase(Result):
    """One failure set at the answer's thrust-to-weight.

    ``rotors_at_bound`` is ``{id: "lower" | "upper"}`` for the rotors whose witness thrust sits
    at a thrust bound of ``U`` (``at_bound``: within ``SOLVED_RTOL (1 + range)``), their thrusts
    [N] in ``thrust_at_bound_n``; ``weakest_axis`` and ``weakest_axis_rad_s2`` the signed axis
    with the least margin to its required acceleration (else the least acceleration) and that
    acceleration [rad/s²]; ``binding`` the requirement with the least relative margin and
    ``binding_value`` / ``binding_required`` its value and the required (``binding_unit``).
    """

    failed: tuple[int, ...]
    hovers: bool
    constant_set: dict[int, float]
    rotors_at_bound: dict[int, str]
    thrust_at_bound_n: dict[int, float]
    bound_margin_n: float | None
    moment_authority_nm: float | None
    moment_authority_pct: float | None
    meets_requirements: bool | None
    weakest_axis: str | None = None
    weakest_axis_rad_s2: float | None = None
    binding: str | None = None
    binding_value: float | None = None
    binding_required: float | None = None
    binding_unit: str | None = None
    binding_relative_margin: float | None = None
    binding_phrase: str | None = None


@dataclass(frozen=True, kw_only=True)
class MinThrustResult(Result):
    """The least passing thrust-to-weight (see the module docstring).

    ``status``: ``feasible`` (``thrust_to_weight`` found, in ``bracket``, to ``tolerance``),
    ``infeasible`` (no grid point up to ``scan[1]`` passes, or ``obstruction`` proves that no
    thrust can), ``undetermined`` (a case could not be answered, or the step budget ran out
    before a passing point: ``reason`` says which).  ``max_thrust_n`` is the per-rotor upper
    bound at the answer for a vehicle whose rotors share one bound (else the largest).
    ``requirements`` are the flight requirements every case had to meet (``None``: static hover
    alone); ``answer_cases`` every failure set at the answer, with ``rotors_at_bound``;
    ``tolerance`` the resolution used (``tolerance_asked`` the one asked for, raised to the
    floor); ``evaluations`` the checks made, at most ``max_evaluations``.
    """

    STATUSES: ClassVar[tuple[str, ...]] = ("feasible", "infeasible", "undetermined")

    vehicle: str
    tolerate: int
    authority_pct: float | None
    requirements: FlightRequirements | None
    status: str
    thrust_to_weight: float | None
    max_thrust_n: float | None
    bracket: tuple[float, float] | None
    tolerance: float
    tolerance_asked: float
    scan: tuple[float, float]
    scan_step: float
    base_thrust_to_weight: float
    failing_above: tuple[float, ...] = ()
    evaluations: int = 0
    max_evaluations: int = MAX_EVALUATIONS
    answer_cases: tuple[AnswerCase, ...] = ()
    obstruction: GeometryObstruction | None = None
    reason: str = ""

    @property
    def rotors_at_bound(self) -> dict[str, dict[int, str]]:
        """``{failure set label: {id: "lower" | "upper"}}`` of the answer's cases that hold a
        rotor at a thrust bound (empty: none does)."""
        return {
            failed_label(c.failed): c.rotors_at_bound
            for c in self.answer_cases
            if c.rotors_at_bound
        }

    @property
    def binding_case(self) -> AnswerCase | None:
        """The answer's case with the least relative margin to its binding requirement."""
        graded = [c for c in self.answer_cases if c.binding_relative_margin is not None]
        if not graded:
            return None
        least = min(c.binding_relative_margin for c in graded)
        return next(  # the first of those tied with it (the orbit of a symmetric vehicle)
            c
            for c in graded
            if equal_to_round_off(c.binding_relative_margin, least, WORST_TIE_RTOL)
        )

    def to_dict(self) -> dict[str, Any]:
        """Every field, then ``rotors_at_bound`` and ``binding_case`` (its failure set)."""
        record = super().to_dict()
        record["requirements"] = None if self.requirements is None else self.requirements.to_dict()
        record["rotors_at_bound"] = {k: dict(v) for k, v in self.rotors_at_bound.items()}
        case = self.binding_case
        record["binding_case"] = None if case is None else list(case.failed)
        return record


class _Undetermined(Exception):
    """A case of the check could not be answered."""


class _BudgetSpent(Exception):
    """The step budget is spent."""


class ThrustCheck:
    """``check(t)``: whether the vehicle at rated thrust-to-weight ``t`` passes (one failure
    set per symmetry orbit where the first set answers for it, its images graded on the
    authority the symmetry carries; every set without ``by_symmetry``).  ``requirements``: the
    flight requirements every case must meet (``None``: static hover alone);
    ``max_evaluations`` the checks it may make (:class:`_BudgetSpent` after them);
    ``progress(done)`` is called after each."""

    def __init__(
        self,
        base: dict[str, Any],
        source: str,
        tolerate: int,
        authority_pct: float | None,
        *,
        requirements: FlightRequirements | None = None,
        by_symmetry: bool = True,
        max_evaluations: int | None = None,
        progress: Callable[[int], None] | None = None,
    ):
        self.base, self.source = base, source
        self.tolerate, self.authority_pct = tolerate, authority_pct
        self.requirements = check_requirements(requirements)
        # an image's grade is its first set's only for rotation-invariant requirements; else
        # each image is graded on the authority the symmetry carries (study.row.graded_images)
        self.by_symmetry = by_symmetry
        self.per_image = not (self.requirements is None or self.requirements.rotation_invariant)
        self.base_tw = rated_thrust_to_weight(parse_vehicle(base, source))
        self.evaluations = 0
        self.max_evaluations = max_evaluations
        self.progress = progress

    def vehicle(self, tw: float) -> Vehicle:
        """The vehicle with its upper thrust bounds scaled to rated thrust-to-weight ``tw``."""
        return parse_vehicle(scaled_thrust_document(self.base, tw / self.base_tw), self.source)

    @property
    def asked(self) -> bool:
        """Whether the control authority is needed (a share of it, or requirements)."""
        return self.authority_pct is not None or self.requirements is not None

    def _case(self, own: Vehicle, intact) -> AuditCase:
        return check_case(
            own,
            relaxed=False,
            force_sets=False,
            intact=intact,
            authority=self.asked,
            requirements=self.requirements,
            best=False,
        )

    def _at_best(self, own: Vehicle, case: AuditCase) -> AuditCase:
        """``case`` graded at its best hover when it hovers but misses the requirements at
        its witness (a case that meets them there meets them: the best hover's margin is at
        least the witness's), as every verdict is graded (docs/design.md §3)."""
        g = case.grade
        if (
            g is None
            or g.status != "ok"
            or g.meets_requirements
            or not case.hovers
            or case.best is not None
            or own.tiltable
            or case.authority is None
        ):
            return case
        found = case_best_hover(own, case, self.requirements)
        return graded_at_best_hover(replace(case, best=found))

    def _passes(self, case: AuditCase, failed: tuple[int, ...]) -> bool:
        if not case.answered or not case.graded:
            raise _Undetermined(f"failure set {failed}: {case.message or 'not graded'}")
        if not case.flies:
            return False
        if self.authority_pct is not None and failed:
            pct = case.authority.moment_authority_pct if case.authority else None
            if pct is None or pct < self.authority_pct:
                return False
        return True

    def __call__(self, tw: float) -> bool:
        if self.max_evaluations is not None and self.evaluations >= self.max_evaluations:
            raise _BudgetSpent
        self.evaluations += 1
        try:
            return self._check(tw)
        finally:
            if self.progress is not None:
                self.progress(self.evaluations)

    def _check(self, tw: float) -> bool:
        vehicle = self.vehicle(tw)
        intact = intact_authority(vehicle) if self.authority_pct is not None else None
        sets = list(failure_sets(vehicle, self.tolerate))
        symmetries = rotor_symmetries(vehicle) if self.by_symmetry else ()
        images_of = dict(failure_orbits(sets, symmetries)) if len(symmetries) > 1 else {}
        carried: set[tuple[int, ...]] = set()  # images their orbit's first set answered for
        for failed in sets:  # in failure_sets order, as the check of every set goes
            if failed in carried:
                continue  # it passes as the first set of its orbit did
            own = vehicle.without(failed)
            at_witness = self._case(own, intact)
            case = self._at_best(own, at_witness)
            if not self._passes(case, failed):
                return False
            images = images_of.get(failed, ())
            if not images or not answers_its_orbit(own, case, self.asked):
                continue  # its images, if any, are analysed on their own
            if not self.per_image:  # every image's grade is the first's
                carried.update(images)
                continue
            first = replace(at_witness, symmetric_images=images)  # images search their own
            for image in graded_images(
                vehicle, first, symmetries, self.requirements, intact=intact
            ):  # per-axis requirements: each image graded on its carried authority
                image = self._at_best(vehicle.without(image.failed), image)
                if not self._passes(image, image.failed):
                    return False
                carried.add(image.failed)
        return True

    def cases(self, tw: float) -> list[tuple[Vehicle, AuditCase]]:
        """Every failure set at ``tw``, each analysed on its own (the control authority
        always, relative to the intact vehicle's), with the vehicle it was analysed on."""
        vehicle = self.vehicle(tw)
        intact = intact_authority(vehicle)
        out = []
        for failed in failure_sets(vehicle, self.tolerate):
            own = vehicle.without(failed)
            case = check_case(
                own,
                relaxed=False,
                force_sets=False,
                intact=intact,
                requirements=self.requirements,
                best=False,
            )
            out.append((own, self._at_best(own, case)))
        return out


def geometry_obstruction(vehicle: Vehicle) -> GeometryObstruction | None:
    """Why ``vehicle`` (already without its failed rotors) hovers at no thrust scale, or
    ``None`` when nothing in its geometry forbids it.

    Scaling the upper thrust bounds changes neither ``F1``, ``F2`` nor the lower bounds, so
    these hold at every thrust (Michieletto et al. Prop. 1 and 2), with the rank rule of
    docs/design.md §5:

    - fewer than 4 rotors; ``rank F2 < 3``; ``rank F2 + rank(F1 ker F2) < 4``;
    - a rotor ``j`` whose coordinate vanishes on ``ker F2`` (its row of an orthonormal basis of
      ``ker F2`` has norm at most ``RANK_RTOL``: ``e_j`` lies in the row space of ``F2``) has
      ``u_j = 0`` in every zero-moment input.  If its least thrust is above 0 no hover exists;
      if it is 0 (not reversible), 0 N is never strictly inside its hover bounds (their lower
      end is at or above 0 at every scale), so it can only be held constant at 0 N, and every
      hover's controlled rotors are a subset of the others: if those fail the rank conditions
      (or are fewer than 4), so does every subset, and no constant set admits a hover.

    Tiltable units hover through A' (their axes move): ``None`` for them.
    """
    if vehicle.tiltable:
        return None
    failed = tuple(sorted(vehicle.failed))
    if vehicle.n < 4:
        return _obstruction(failed, "too_few_rotors", controlled=vehicle.ids)
    F1, F2 = vehicle.force_matrix, vehicle.moment_matrix
    plain = _rank_obstruction(failed, vehicle.ids, F1, F2, ())
    if plain is not None:
        return plain
    kernel = null_space(F2)
    forced = [
        k
        for k, rotor in enumerate(vehicle.rotors)
        if not rotor.reversible and rotor.thrust[0] >= 0 and np.linalg.norm(kernel[k]) <= RANK_RTOL
    ]
    if not forced:
        return None
    forced_ids = tuple(vehicle.ids[k] for k in forced)
    floors = [vehicle.ids[k] for k in forced if vehicle.rotors[k].thrust[0] > 0]
    if floors:
        return _obstruction(failed, "forced_below_floor", forced_rotors=forced_ids)
    keep = [k for k in range(vehicle.n) if k not in forced]
    controlled = tuple(vehicle.ids[k] for k in keep)
    if len(keep) < 4:
        return _obstruction(
            failed, "too_few_rotors", forced_rotors=forced_ids, controlled=controlled
        )
    return _rank_obstruction(failed, controlled, F1[:, keep], F2[:, keep], forced_ids)


def _rank_obstruction(failed, controlled, F1, F2, forced) -> GeometryObstruction | None:
    decision = rank_decision(F2)
    if decision.rank < 3:
        return _obstruction(
            failed,
            "moment_rank",
            forced_rotors=forced,
            controlled=tuple(controlled),
            moment_rank=decision.rank,
            dropped_singular_value=decision.largest_dropped,
            rank_threshold=decision.threshold,
        )
    kernel = null_space(F2)
    # with rank F2 = 3, rank F2 + rank(F1 ker F2) >= 4 asks for some force on ker F2
    reference = float(np.linalg.norm(F1, 2))
    if not kernel.size or numeric_rank(F1 @ kernel, reference=reference) < 1:
        return _obstruction(
            failed,
            "no_zero_moment_thrust",
            forced_rotors=forced,
            controlled=tuple(controlled),
            moment_rank=decision.rank,
        )
    return None


def _obstruction(failed, reason, **fields) -> GeometryObstruction:
    return GeometryObstruction(failed=failed, reason=reason, **fields)


def _opposite_columns(base: Vehicle, failed, forced) -> dict[int, int]:
    """``{forced id: failed id}`` where the forced rotor's moment column is a negative
    multiple of the failed rotor's (their unit columns agree to ``ROUND_OFF_RTOL``)."""
    F2 = base.moment_matrix
    out = {}
    for j in forced:
        cj = F2[:, base.index(j)]
        for k in failed:
            ck = F2[:, base.index(k)]
            nj, nk = np.linalg.norm(cj), np.linalg.norm(ck)
            if nj > 0 and nk > 0 and np.all(np.abs(cj / nj + ck / nk) <= ROUND_OFF_RTOL):
                out[j] = k
                break
    return out


def describe_obstruction(o: GeometryObstruction) -> str:
    """The obstruction in words: ``with rotor 1 failed, zero moment forces rotor 4 to 0 N at
    every thrust (its moment column is exactly opposite failed rotor 1's), and the rotors left
    to control, 2, 3, 5, 6, produce moments of rank 2 < 3``."""
    which = (
        "with no rotor failed"
        if not o.failed
        else f"with rotor{'s' if len(o.failed) > 1 else ''} {failed_label(o.failed)} failed"
    )
    parts = []
    if o.forced_rotors:
        forced = f"rotor{'s' if len(o.forced_rotors) > 1 else ''} {_ids(o.forced_rotors)}"
        opposite = o.opposite_of or {}
        why = [
            f"rotor {j}'s moment column is exactly opposite failed rotor {k}'s"
            for j, k in opposite.items()
        ]
        parts.append(
            f"zero moment forces {forced} to 0 N at every thrust"
            + (f" ({'; '.join(why)})" if why else "")
        )
    left = (
        f"the rotors left to control, {_ids(o.controlled)},"
        if o.forced_rotors
        else ("the rotors left")
    )
    if o.reason == "forced_below_floor":
        parts.append("below its least thrust, so it cannot even be held there")
    elif o.reason == "too_few_rotors":
        count = len(o.controlled)
        parts.append(f"{left} are {count}, fewer than the 4 a static hover needs")
    elif o.reason == "moment_rank":
        sigma = (
            ""
            if o.dropped_singular_value is None
            else f" (singular value {o.dropped_singular_value:.2g} m at or below the threshold "
            f"{o.rank_threshold:.2g} m)"
        )
        parts.append(f"{left} produce moments of rank {o.moment_rank} < 3{sigma}")
    elif o.reason == "no_zero_moment_thrust":
        parts.append(f"{left} produce no force at zero moment")
    return f"{which}, " + ", and ".join(parts)


def _ids(ids) -> str:
    return ", ".join(map(str, ids))


def min_thrust(
    path_or_name: str | Path,
    *,
    tolerate: int,
    authority_pct: float | None = None,
    requirements: FlightRequirements | None = None,
    scan: tuple[float, float] | None = None,
    scan_points: int = SCAN_POINTS,
    tolerance: float = TOLERANCE,
    max_evaluations: int = MAX_EVALUATIONS,
    progress: Callable[[int, int], None] | None = None,
) -> MinThrustResult:
    """The least rated thrust-to-weight that passes (see the module docstring).

    Parameters
    ----------
    path_or_name : str or Path
        A TOML vehicle file or a bundled name.
    tolerate : int
        ``K``: every failure set of up to ``K`` rotors must hover statically.
    authority_pct : float, optional
        And keep at least this share of the intact vehicle's moment authority [%, 0..100].
    requirements : FlightRequirements, optional
        And meet these flight requirements at its hover (``None``: static hover alone).
    scan : (float, float), optional
        The scanned thrust-to-weight range (default: 1 to twice the base's, at least 4).
    scan_points : int
        Grid points of the scan (>= 2).
    tolerance : float
        Resolution of the bisection in thrust-to-weight [-] (> 0; raised to
        ``MIN_THRUST_TOLERANCE_FLOOR_RTOL`` times the scan's high end).
    max_evaluations : int
        The step budget: checks the search may make (>= 1).
    progress : callable, optional
        ``progress(done, total)`` after each check (``total`` an estimate).
    """
    _check_options(tolerate, authority_pct, scan_points, tolerance, max_evaluations)
    requirements = check_requirements(requirements)
    base, path = base_document(path_or_name)
    lo, hi = scan if scan is not None else (None, None)
    check = ThrustCheck(base, str(path), tolerate, authority_pct, requirements=requirements)
    if scan is None:
        lo, hi = 1.0, max(4.0, 2 * check.base_tw)
    if not 0 < lo < hi:
        raise OptionError(f"--scan {lo:g},{hi:g} must be 0 < low < high (thrust-to-weight)")
    grid = np.linspace(lo, hi, scan_points)
    step = float(grid[1] - grid[0])
    used = max(tolerance, MIN_THRUST_TOLERANCE_FLOOR_RTOL * hi)
    expected = scan_points + max(0, math.ceil(math.log2(max(step / used, 1.0))))
    check.max_evaluations = max_evaluations
    if progress is not None:
        check.progress = lambda done: progress(done, max(done, min(expected, max_evaluations)))
    base_vehicle = check.vehicle(check.base_tw)
    common: dict[str, Any] = {
        "vehicle": base_vehicle.name,
        "tolerate": tolerate,
        "authority_pct": authority_pct,
        "requirements": requirements,
        "tolerance": used,
        "tolerance_asked": float(tolerance),
        "scan": (lo, hi),
        "scan_step": step,
        "base_thrust_to_weight": check.base_tw,
        "max_evaluations": max_evaluations,
    }

    def without_answer(status: str, reason: str, **fields) -> MinThrustResult:
        return MinThrustResult(
            **common,
            status=status,
            thrust_to_weight=None,
            max_thrust_n=None,
            bracket=None,
            evaluations=check.evaluations,
            reason=reason,
            **fields,
        )

    obstruction = _first_obstruction(base_vehicle, tolerate)
    if obstruction is not None:
        return without_answer(
            "infeasible",
            f"no thrust makes this geometry robust: {obstruction.text}",
            obstruction=obstruction,
        )
    notes = []
    try:
        k = _first_pass(check, grid)
    except _Undetermined as exc:
        return without_answer("undetermined", str(exc))
    except _BudgetSpent:
        return without_answer(
            "undetermined",
            f"the step budget of {max_evaluations} checks was spent before a grid point "
            "passed; raise --max-evaluations or narrow the scan",
        )
    if k is None:
        return without_answer("infeasible", _why_none_passes(check, grid))
    try:
        bracket = (float(grid[0]), float(grid[0]))
        if k:
            bracket = (float(grid[k - 1]), float(grid[k]))
            bracket = _bisect(check, *bracket, used)
    except _Undetermined as exc:
        return without_answer("undetermined", str(exc))
    except _BudgetSpent:
        notes.append(
            f"the step budget of {max_evaluations} checks ran out during the bisection: the "
            "bracket is wider than the tolerance"
        )
        bracket = check.bracket_so_far
    above = []
    try:
        for t in grid[k + 1 :]:
            if not check(float(t)):
                above.append(float(t))
    except _Undetermined as exc:
        notes.append(f"a grid point above the answer could not be checked: {exc}")
    except _BudgetSpent:
        notes.append(
            f"the step budget of {max_evaluations} checks ran out before every grid point "
            "above the answer was checked"
        )
    if not k:
        notes.append(f"the scan's low end {lo:g} passes; lower it to look below")
    if used > tolerance:
        notes.append(f"the tolerance {tolerance:g} was raised to the floor {used:.3g}")
    answer = bracket[1]
    cases = tuple(_answer_case(own, c) for own, c in check.cases(answer))
    return MinThrustResult(
        **common,
        status="feasible",
        thrust_to_weight=answer,
        max_thrust_n=max(r.thrust[1] for r in check.vehicle(answer).rotors),
        bracket=bracket,
        failing_above=tuple(above),
        evaluations=check.evaluations,
        answer_cases=cases,
        reason="; ".join(notes),
    )


#: ``design min-thrust`` without a passing point: the binding requirement "grows with thrust"
#: when it rises by more than this share from the scan's middle to its high end [-]
GROWTH_SHARE = 0.01


def _worst_binding(check: ThrustCheck, tw: float):
    """The least relative margin's check over the failure sets at ``tw`` and its set
    (``None`` without requirements or when some set does not hover)."""
    worst = None
    for _, case in check.cases(tw):
        check_ = None if case.grade is None else case.grade.binding_check
        if not case.hovers or check_ is None:
            return None
        if worst is None or check_.relative_margin < worst[0].relative_margin:
            worst = (check_, case.failed)
    return worst


def _why_none_passes(check: ThrustCheck, grid: np.ndarray) -> str:
    """The reason of an empty scan: widen it, unless the binding requirement at the scan's
    high end is no more than :data:`GROWTH_SHARE` above its value at the middle, which says
    that more thrust does not help at the hover graded (its moment set limited by what
    thrust does not move, e.g. the rotors' lower bounds and the weight they share)."""
    lo, hi = float(grid[0]), float(grid[-1])
    head = f"no thrust-to-weight in {lo:g}..{hi:g} passes (no geometric obstruction found)"
    mid = float(grid[len(grid) // 2])
    if check.requirements is None or mid >= hi:
        return head + "; widen the scan"
    at_mid, at_hi = _worst_binding(check, mid), _worst_binding(check, hi)
    if at_mid is None or at_hi is None or at_mid[0].name != at_hi[0].name:
        return head + "; widen the scan"
    a, b = at_mid[0], at_hi[0]
    where = "+".join(map(str, at_hi[1])) or "none"
    unit = _unit(b.unit)
    values = f"{a.value:.4g} {unit} at T/W {mid:.4g}, {b.value:.4g} {unit} at {hi:.4g}"
    if b.margin - a.margin <= GROWTH_SHARE * max(abs(a.value), abs(b.value)):
        return (
            f"{head}: the binding requirement ({b.name}, failed {where}) does not grow with "
            f"thrust at the hover graded ({values}, against "
            f"{b.required:g} {unit} required), so a wider scan will not help there"
        )
    return (
        f"{head}: the binding requirement ({b.name}, failed {where}) still grows with thrust "
        f"({values}, against {b.required:g} {unit} required); widen the scan"
    )


def _unit(unit: str) -> str:
    return {"rad/s^2": "rad/s²"}.get(unit, unit)


def _first_obstruction(vehicle: Vehicle, tolerate: int) -> GeometryObstruction | None:
    """The first failure set of up to ``tolerate`` rotors that no thrust makes hover."""
    for failed in failure_sets(vehicle, tolerate):
        found = geometry_obstruction(vehicle.without(failed))
        if found is not None:
            opposite = _opposite_columns(vehicle, failed, found.forced_rotors)
            found = GeometryObstruction(**{**_fields(found), "opposite_of": opposite or None})
            return GeometryObstruction(**{**_fields(found), "text": describe_obstruction(found)})
    return None


def _fields(o: GeometryObstruction) -> dict[str, Any]:
    return {name: getattr(o, name) for name in o.__dataclass_fields__}


def _answer_case(vehicle: Vehicle, case: AuditCase) -> AnswerCase:
    """What the answer's table says of one failure set (see :class:`AnswerCase`) analysed on
    ``vehicle``."""
    s = case.static
    at: dict[int, str] = {}
    thrusts: dict[int, float] = {}
    flown = s.u  # the hover graded: the best hover's thrusts where it beats the witness
    held = dict(s.constant_set)
    best = case.best
    if case.grade is not None and case.grade.hover == "best_hover" and best and best.u:
        flown, held = best.u, dict(best.constant_set)
    if case.hovers and flown:
        u = np.array([flown[i] for i in vehicle.ids])
        lower, upper = np.asarray(vehicle.lower), np.asarray(vehicle.upper)
        for k in np.nonzero(at_bound(u, lower, upper))[0]:
            i = vehicle.ids[k]
            at[i] = "lower" if u[k] - lower[k] <= upper[k] - u[k] else "upper"
            thrusts[i] = float(u[k])
    a, g = case.authority, case.grade
    check = None if g is None else g.binding_check
    return AnswerCase(
        failed=case.failed,
        hovers=case.hovers,
        constant_set=held,
        rotors_at_bound=at,
        thrust_at_bound_n=thrusts,
        bound_margin_n=s.bound_margin_n,
        moment_authority_nm=None if a is None else a.moment_authority_nm,
        moment_authority_pct=None if a is None else a.moment_authority_pct,
        weakest_axis=None if a is None else a.weakest_axis,
        weakest_axis_rad_s2=None if a is None else a.weakest_axis_rad_s2,
        meets_requirements=None if g is None else g.meets_requirements,
        binding=None if check is None else check.name,
        binding_value=None if check is None else check.value,
        binding_required=None if check is None else check.required,
        binding_unit=None if check is None else check.unit,
        binding_relative_margin=None if check is None else check.relative_margin,
        binding_phrase=None if check is None else check.phrase(),
    )


def _check_options(tolerate, authority_pct, scan_points, tolerance, max_evaluations) -> None:
    """:class:`OptionError` for a bad ``K``, authority share, grid, tolerance or budget."""
    count("--tolerate", tolerate, low=0)
    if authority_pct is not None:
        in_range("--authority", authority_pct, 0.0, 100.0, unit="%", hint="e.g. --authority 20")
    count("scan_points", scan_points, low=2)
    positive_finite("tolerance", tolerance)
    count("--max-evaluations", max_evaluations, low=1)


def _first_pass(check: ThrustCheck, grid: np.ndarray) -> int | None:
    """The index of the first grid point that passes (``None``: none does)."""
    for k, tw in enumerate(grid):
        if check(float(tw)):
            return k
    return None


def _bisect(check: ThrustCheck, fail: float, ok: float, tolerance: float) -> tuple[float, float]:
    """Shrink ``(fail, ok)`` (``check(fail)`` false, ``check(ok)`` true) to ``tolerance``;
    the bracket so far stays in ``check.bracket_so_far`` should the budget run out."""
    check.bracket_so_far = (fail, ok)
    while ok - fail > tolerance:
        mid = 0.5 * (fail + ok)
        if check(mid):
            ok = mid
        else:
            fail = mid
        check.bracket_so_far = (fail, ok)
    return fail, ok
